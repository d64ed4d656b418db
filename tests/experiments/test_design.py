"""Design scores (asvsim.experiments.design): an exact GP on a trial's samples, fixed hyperparameters."""

import math

import numpy as np
import pytest

from asvsim.core.config import dumps_toml
from asvsim.core.io import atomic_write_csv, atomic_write_text
from asvsim.errors import SweepError
from asvsim.experiments.design import (DesignScorer, design_claim1, design_claim2,
                                       design_samples, polyline_samples, sweep_variants)
from asvsim.world.catalogue import load_world
from learning import SquaredExponentialARD
from tests.experiments.test_sweep_compare import FakeSweep, family_of

EVAL_NODES = 300
HYPER = {"signal_var": 12.0, "lengthscales_m": [30.0, 25.0], "noise_var": 0.05}
COLUMNS = ["ping", "sample", "time_s", "x_true", "y_true", "x_est", "y_est", "depth_measured",
           "depth_true", "lat_deg", "lon_deg"]


@pytest.fixture(scope="module")
def lake():
    return load_world("lake", eval_max_nodes=EVAL_NODES)


def sweep_design(lines: int, n: int, lake) -> np.ndarray:
    """n positions [m] along ``lines`` east-west lines spread over the lake, boustrophedon."""
    xmin, xmax, ymin, ymax = lake.bathymetry.bounds
    ys = np.linspace(ymin + 10, ymax - 10, lines)
    per_line = math.ceil(n / lines)
    xs = np.linspace(xmin + 5, xmax - 5, per_line)
    pts = [np.column_stack([xs if i % 2 == 0 else xs[::-1], np.full(per_line, y)])
           for i, y in enumerate(ys)]
    return np.vstack(pts)[:n]


def write_samples(folder, xy, lake, land=()):
    """samples.csv of a kinematic trial at ``xy``; rows in ``land`` are pings that were not samples."""
    depth = lake.truth(0).depth_at(xy[:, 0], xy[:, 1])
    rows, sample = [], 0
    for i, ((x, y), d) in enumerate(zip(xy, depth, strict=True)):
        is_sample = i not in land
        sample += is_sample
        rows.append([i + 1, sample if is_sample else 0, float(i), x, y, x, y,
                     d if is_sample else math.nan, d if is_sample else math.nan, 0.0, 0.0])
    atomic_write_csv(folder / "samples.csv", COLUMNS, rows)
    atomic_write_text(folder / "config.toml", dumps_toml(
        {"world": "lake", "platform": "kinematic", "eval_max_nodes": EVAL_NODES}))


def add(sweep, planner, xy, lake, summary=None, hyper=HYPER):
    sweep.add("lake", planner, np.linspace(1.0, 0.1, len(xy)),
              summary={"hyperparameters": hyper, **(summary or {})})
    write_samples(sweep.folder / f"lake__{planner}__kinematic__rho0.6__seed0", xy, lake)


def test_score_is_the_exact_gp_written_out(lake):
    rng = np.random.default_rng(3)
    xmin, xmax, ymin, ymax = lake.bathymetry.bounds
    xy = rng.uniform((xmin, ymin), (xmax, ymax), (60, 2))
    depth = lake.truth(0).depth_at(xy[:, 0], xy[:, 1])
    sf2, ls, sn2 = 9.0, np.array([20.0, 35.0]), 0.1
    got = DesignScorer(lake, SquaredExponentialARD(sf2, ls), sn2).score(xy, depth, 40)

    def k(a, b):
        d = (a[:, None, :] - b[None, :, :]) / ls
        return sf2 * np.exp(-0.5 * np.sum(d * d, axis=2))
    X, y = xy[:40], depth[:40]
    P, truth = lake.eval_grid.points, lake.eval_grid.values(lake.truth(0))
    A = k(X, X) + sn2 * np.eye(40)
    Ks = k(P, X)
    mean = y.mean() + Ks @ np.linalg.solve(A, y - y.mean())
    var = sf2 - np.sum(Ks * np.linalg.solve(A, Ks.T).T, axis=1)
    assert got.n == 40
    assert got.nmse == pytest.approx(np.mean((mean - truth) ** 2) / np.var(truth), rel=1e-9)
    assert got.mean_var_ratio == pytest.approx(np.mean(var) / sf2, rel=1e-9)


def test_more_samples_of_a_design_never_raise_its_variance(lake):
    xy = sweep_design(6, 240, lake)
    depth = lake.truth(0).depth_at(xy[:, 0], xy[:, 1])
    scorer = DesignScorer(lake, SquaredExponentialARD(12.0, (30.0, 25.0)), 0.05)
    ratios = [scorer.score(xy, depth, n).mean_var_ratio for n in (20, 60, 120, 240)]
    assert all(a > b for a, b in zip(ratios, ratios[1:], strict=False))
    assert 0 < ratios[-1] < ratios[0] < 1
    with pytest.raises(ValueError, match="n must be in"):
        scorer.score(xy, depth, 241)


def test_design_samples_skip_pings_that_were_not_samples(tmp_path, lake):
    sweep = FakeSweep(tmp_path)
    xy = sweep_design(2, 10, lake)
    sweep.add("lake", "informative", np.ones(8))
    write_samples(tmp_path / "lake__informative__kinematic__rho0.6__seed0", xy, lake, land={2, 5})
    (trial,) = [t for runs in family_of(sweep)["lake"].values() for t in runs]
    got_xy, got_depth = design_samples(trial)
    keep = [i for i in range(10) if i not in {2, 5}]
    np.testing.assert_array_equal(got_xy, xy[keep])
    np.testing.assert_allclose(got_depth, lake.truth(0).depth_at(xy[keep, 0], xy[keep, 1]))


def test_claim2_by_design_is_one_for_the_same_design_and_worse_for_a_corner(tmp_path, lake):
    sweep = FakeSweep(tmp_path)
    xy = sweep_design(5, 200, lake)
    add(sweep, "lawnmower-low", xy, lake, {"sweep_end_sample": 150})
    add(sweep, "informative", xy, lake, hyper={"signal_var": 1.0, "lengthscales_m": [5.0, 5.0],
                                               "noise_var": 1.0})  # not used: the baseline's are
    row = design_claim2(family_of(sweep))
    assert row.values["lake"].lo == row.values["lake"].hi == pytest.approx(1.0, rel=1e-12)
    assert row.details["lake"]["sweep_end_sample"] == 150

    corner = FakeSweep(tmp_path / "corner")
    add(corner, "lawnmower-low", xy, lake, {"sweep_end_sample": 150})
    add(corner, "informative", xy[:30][np.arange(200) % 30], lake)  # circles its first 30 positions
    assert design_claim2(family_of(corner)).values["lake"].lo > 2.0


def test_claim2_by_design_is_unknown_when_the_sweep_did_not_end(tmp_path, lake):
    sweep = FakeSweep(tmp_path)
    xy = sweep_design(5, 120, lake)
    add(sweep, "lawnmower-low", xy, lake, {"sweep_end_sample": None})
    add(sweep, "informative", xy, lake)
    value = design_claim2(family_of(sweep)).values["lake"]
    assert value.lo == 0.0 and math.isinf(value.hi)


def test_claim1_by_design_reads_the_fine_sweeps_samples(tmp_path, lake):
    """A coarse whole-lake design at AT samples maps better than a fine sweep that has done
    only its first lines then: the fine sweep needs more than AT samples (ratio < 1); the
    same design as the fine sweep needs at most AT (ratio >= 1)."""
    at, budget = 100, 300
    fine = sweep_design(12, budget, lake)     # 25 samples a line: 4 of 12 lines at sample 100
    coarse = np.vstack([sweep_design(4, at, lake), fine[at:]])
    sweep = FakeSweep(tmp_path)
    add(sweep, "lawnmower-high", fine, lake)
    add(sweep, "informative", coarse, lake)
    row = design_claim1(family_of(sweep), at=at, step=25)
    n = row.details["lake"]["lawnmower_high_samples"]
    assert n is not None and n > at and n % 25 == 0
    assert row.values["lake"].lo == pytest.approx(at / n)

    same = FakeSweep(tmp_path / "same")
    add(same, "lawnmower-high", fine, lake)
    add(same, "informative", fine, lake)
    assert design_claim1(family_of(same), at=at, step=25).values["lake"].lo >= 1.0


def test_dynamic_worlds_are_refused_by_name():
    world = load_world("dynamic", eval_max_nodes=64)
    with pytest.raises(SweepError, match="'dynamic'.*static"):
        DesignScorer(world, SquaredExponentialARD(1.0, (10.0, 10.0)), 0.1)


def test_polyline_samples_carry_the_phase_across_corners():
    square = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]])
    got = polyline_samples(square, 2.0, 10)
    np.testing.assert_allclose(got, [[2.0, 0.0], [3.0, 1.0], [3.0, 3.0]])
    np.testing.assert_allclose(polyline_samples(square, 2.0, 2), [[2.0, 0.0], [3.0, 1.0]])


def test_sweep_variants_score_lawnmower_lows_own_sweep_as_one(tmp_path, lake):
    """A trial whose samples are the preset sweep itself: the variant with its spacing, margin
    and heading scores exactly 1; a sparser sweep cut at the same sample count differs."""
    from asvsim.world.geofence import Geofence
    from planning.lawnmower import LawnmowerPlanner

    start = np.zeros(2)
    fence = Geofence(lake.bathymetry, start)
    step = min(lake.bathymetry.dx, lake.bathymetry.dy)
    preset = LawnmowerPlanner.preset("low", lake.bathymetry.bounds, fence.contains, speed=step, margin=5.0)
    xy = polyline_samples(np.vstack([start, preset.plan(None, start)]), step, 400)
    sweep = FakeSweep(tmp_path)
    add(sweep, "lawnmower-low", xy, lake, {"sweep_end_sample": 400, "start": {"x_m": 0.0, "y_m": 0.0}})
    (low,) = family_of(sweep)["lake"]["lawnmower-low"]
    got = sweep_variants(low, factors=(1.0, 1.5), margins=(5.0,), headings=(0.0,))
    assert got["1/5/0"] == pytest.approx(1.0, rel=1e-12)
    assert got["1.5/5/0"] != pytest.approx(1.0, rel=1e-3)
    assert got["own"] > 0
