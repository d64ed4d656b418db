"""Sweep statistics against direct computations, and the figures of a (fake) sweep."""

import math

import matplotlib.image as mpimg
import numpy as np
import pytest
from tests.experiments.test_sweep_run import run_fake

from asvsim.cli import main
from asvsim.errors import SweepError
from asvsim.experiments.analysis import (curve_stats, load_curve, load_results, mean_sd,
                                   samples_to_reach, value_at)
from asvsim.experiments.config import SweepConfig
from asvsim.experiments.plots import plot_sweep


def _curve(values):
    v = np.asarray(values, dtype=float)
    return {"sample": np.arange(1, v.size + 1, dtype=float), "nmse": v}


def test_curve_stats_matches_direct_mean_and_counts_where_curves_end():
    rng = np.random.default_rng(3)
    long = [rng.uniform(0, 1, 12) for _ in range(3)]
    short = rng.uniform(0, 1, 5)
    st = curve_stats([_curve(c) for c in long] + [_curve(short)], "nmse")
    assert st.ends == (12, 12, 12, 5)
    np.testing.assert_array_equal(st.samples, np.arange(1, 13))
    np.testing.assert_array_equal(st.count, [4] * 5 + [3] * 7)
    for k in range(12):
        vals = [c[k] for c in long] + ([short[k]] if k < 5 else [])
        assert st.mean[k] == pytest.approx(sum(vals) / len(vals))
        assert st.std[k] == pytest.approx(np.std(vals, ddof=1))
        assert (st.lo[k], st.hi[k]) == (min(vals), max(vals))
    alone = curve_stats([_curve(short)], "nmse")
    assert np.all(np.isnan(alone.std)) and np.array_equal(alone.mean, short)


def test_samples_to_reach_and_value_at_match_a_plain_loop():
    rng = np.random.default_rng(5)
    values = np.cumsum(rng.normal(-0.1, 0.3, 200)) + 10
    samples = np.arange(1, 201)
    for target in (9.5, 8.0, 5.0, -100.0):
        expected = next((s for s, v in zip(samples, values) if v <= target), math.nan)
        got = samples_to_reach(samples, values, target)
        assert got == expected or (math.isnan(got) and math.isnan(expected))
    assert value_at(samples, values, 50) == values[49]
    assert value_at(samples, values, 50.7) == values[49]
    assert value_at(samples, values, 10_000) == values[-1]
    assert math.isnan(value_at(samples, values, 0))


def test_mean_sd_ignores_nan_and_uses_sample_sd():
    m, s, n = mean_sd([1.0, 2.0, math.nan, 4.0])
    assert (m, n) == (pytest.approx(7 / 3), 3)
    assert s == pytest.approx(np.std([1, 2, 4], ddof=1))
    assert math.isnan(mean_sd([math.nan])[0])


@pytest.fixture(scope="module")
def fake_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    sweep = SweepConfig(planners=("informative", "lawnmower-low"), rho0=(0.2, 1.0),
                        seeds=(0, 1), trial={"samples": 60})
    run_fake(sweep, out)
    return out


def test_loaded_curves_are_the_trials_metrics(fake_sweep):
    rows = load_results(fake_sweep)
    assert len(rows) == 8
    for row in rows[:5]:
        curve = load_curve(fake_sweep / row["trial_id"])
        assert curve["nmse"][-1] == row["final_nmse"]
        assert int(curve["sample"][-1]) == row["samples"]


def test_plot_writes_readable_pngs_per_group_and_rho0(fake_sweep, tmp_path):
    paths = plot_sweep(fake_sweep, tmp_path)
    names = sorted(p.name for p in paths)
    assert names == ["curves_lake_kinematic_rho0.2.png", "curves_lake_kinematic_rho1.png",
                     "rho0_lake_kinematic.png"]
    for p in paths:
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 600
        # Not a blank canvas: lines and text put many distinct colours on it.
        assert len(np.unique(img.reshape(-1, img.shape[2]), axis=0)) > 50


def test_plot_maps_of_chosen_trials(fake_sweep, tmp_path):
    tid = load_results(fake_sweep)[0]["trial_id"]
    paths = plot_sweep(fake_sweep, tmp_path, maps=[tid])
    assert paths[-1].name == f"map_{tid}.png"
    img = mpimg.imread(paths[-1])
    assert img.shape[1] > 2 * img.shape[0]  # four panels side by side


def test_plot_rejects_unknown_trial_and_empty_dir(fake_sweep, tmp_path):
    with pytest.raises(SweepError, match="--maps: 'nope'"):
        plot_sweep(fake_sweep, tmp_path, maps=["nope"])
    with pytest.raises(SweepError, match="no results.csv"):
        plot_sweep(tmp_path, tmp_path)


def test_plot_refuses_a_non_empty_or_file_out_as_trial_does(fake_sweep, tmp_path, capsys):
    """Figures of another sweep in --out are neither overwritten nor mixed with these."""
    full = tmp_path / "figs"
    full.mkdir()
    (full / "rho0_lake_kinematic.png").write_bytes(b"another sweep's figure")
    a_file = tmp_path / "afile"
    a_file.write_text("x\n")
    for out, message in ((full, "output directory exists and is not empty (choose another --out or remove it)"),
                         (a_file, "is a file, not a directory (choose another --out)"),
                         (a_file / "sub", f"cannot create the output directory ({a_file} is a file)")):
        assert main(["plot", str(fake_sweep), "--out", str(out)]) == 2
        assert capsys.readouterr().err.strip() == f"asvsim plot: error: {out}: {message}"
    assert [p.name for p in full.iterdir()] == ["rho0_lake_kinematic.png"]
    assert (full / "rho0_lake_kinematic.png").read_bytes() == b"another sweep's figure"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "figs"]
