"""Replay snapshots (replay.npz): exact predictions, cadence, bounded size, and no effect on the trial."""

import math

import numpy as np
import pytest

from asvsim.mission.config import TrialConfig
from asvsim.mission.run import run_trial
from asvsim.mission.snapshots import MapSnapshots, grid_stride
from learning import SparseOnlineGP, SquaredExponentialARD


def _model(n=30, seed=0):
    rng = np.random.default_rng(seed)
    gp = SparseOnlineGP(SquaredExponentialARD(4.0, np.array([6.0, 8.0]), mean_var=1.0), 0.05, capacity=12,
                        prior_mean=3.0)
    for _ in range(n):
        x = rng.uniform(0, 40, 2)
        gp.update(x, float(np.sin(x[0] / 7) + x[1] / 20))
    return gp


def _grid():
    x, y = np.linspace(0, 40, 9), np.linspace(0, 30, 7)
    mask = np.ones((7, 9), bool)
    mask[0, :3] = False                                   # some land
    return x, y, mask


@pytest.mark.parametrize("nx, ny, cap", [(124, 111, 4096), (9, 7, 4096), (100, 100, 2500), (101, 3, 10)])
def test_grid_stride_is_the_smallest_that_fits(nx, ny, cap):
    fits = [s for s in range(1, max(nx, ny) + 1) if math.ceil(nx / s) * math.ceil(ny / s) <= cap]
    assert grid_stride(nx, ny, cap) == min(fits)


def test_a_snapshot_is_the_models_prediction_on_the_grid():
    x, y, mask = _grid()
    gp = _model()
    snaps = MapSnapshots(x, y, mask, capacity=12, every=5)
    for n in range(1, 11):
        snaps.after_sample(n, gp)
    a = snaps.arrays(replan_samples=[0, 7])
    assert a["samples"].tolist() == [5, 10]
    gx, gy = np.meshgrid(x, y)
    mean, var = gp.predict(np.column_stack([gx.ravel(), gy.ravel()]))
    np.testing.assert_allclose(a["mean"][1][mask], mean.reshape(7, 9)[mask], rtol=1e-6)   # float32
    np.testing.assert_allclose(a["var"][1][mask], var.reshape(7, 9)[mask], rtol=1e-5)
    assert np.isnan(a["mean"][1][~mask]).all() and np.isnan(a["var"][1][~mask]).all()
    assert a["n_bv"].tolist() == [gp.n_bv] * 2
    np.testing.assert_array_equal(a["bv_inputs"][0, :gp.n_bv], gp.bv_inputs)
    assert np.isnan(a["bv_inputs"][0, gp.n_bv:]).all()
    assert a["replan_samples"].tolist() == [0, 7]


def test_thinning_doubles_the_cadence_and_bounds_the_count():
    x, y, mask = _grid()
    gp = _model(5)
    snaps = MapSnapshots(x, y, mask, capacity=12, every=1, max_snapshots=4)
    for n in range(1, 21):
        snaps.after_sample(n, gp)
        assert len(snaps.samples) <= 4
    # The cadence doubles whenever a fifth would be kept: 1 -> 2 at the 5th, -> 4 at the 10th, -> 8 at the 20th.
    assert snaps.every == 8 and snaps.samples == [8, 16]
    snaps.take(20, gp)                                      # the final one, off the cadence
    assert snaps.samples == [8, 16, 20]
    snaps.take(20, gp)                                      # once per sample count
    assert snaps.samples == [8, 16, 20]


def test_replay_npz_within_its_budget_and_the_trial_unchanged(tmp_path):
    cfg = TrialConfig(platform="kinematic", samples=45, capacity=15, eval_max_nodes=500, seed=2)
    with_snaps = run_trial(cfg, tmp_path / "a", progress=False, figures=False, replay=True)
    without = run_trial(cfg, tmp_path / "b", progress=False, figures=False)
    assert not (tmp_path / "b" / "replay.npz").exists()
    for name in ("metrics.csv", "samples.csv", "model.npz"):      # snapshots only read the model
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert with_snaps["final_mse"] == without["final_mse"]
    with np.load(tmp_path / "a" / "replay.npz") as z:
        assert z["samples"].tolist() == [20, 40, 45]
        k, ny, nx = z["mean"].shape
        assert z["mean"].dtype == np.float32 and z["bv_inputs"].shape == (k, 15, 2)
        budget = k * (8 * nx * ny + 16 * 15) + 8 * (nx + ny) + 4096     # the module's per-snapshot bound
        assert (tmp_path / "a" / "replay.npz").stat().st_size <= budget
        with np.load(tmp_path / "a" / "model.npz") as final:
            np.testing.assert_allclose(z["mean"][-1], final["mean"], rtol=1e-6)   # the last one is the final map
        assert z["replan_samples"][0] == 0 and len(z["replan_samples"]) == with_snaps["replans"]
