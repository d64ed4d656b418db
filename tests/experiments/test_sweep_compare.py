"""The paper's comparison figures, checked against the fake trials' known curves."""

import dataclasses
import math

import numpy as np
import pytest
from tests.experiments.test_sweep_run import FakeTrialConfig, fake_curve, run_fake

from asvsim.experiments.executors import LocalExecutor
from asvsim.experiments.sweep import run_sweep
from asvsim.experiments.analysis import load_curve
from asvsim.experiments.compare import (final_by, first_pass_samples, fmt, nmse_at_lawnmower_low_end,
                                  ping_errors, platform_cost, samples_ratio_vs_lawnmower_high,
                                  samples_to_reach_by_planner)
from asvsim.experiments.config import SweepConfig

SEEDS = (0, 1, 2, 3)
SAMPLES = 80


@pytest.fixture(scope="module")
def sweepdir(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp")
    sweep = SweepConfig(planners=("informative", "lawnmower-high", "lawnmower-low", "random"),
                        seeds=SEEDS, trial={"samples": SAMPLES})
    run_fake(sweep, out)
    return out


def _cfg(planner, seed):
    return FakeTrialConfig(planner=planner, seed=seed, samples=SAMPLES)


def fake_pass_end(folder):
    """A fake lawnmower's sweep ends with its trial (the real one is found from its route)."""
    return int(load_curve(folder)["sample"][-1])


def test_ratio_to_lawnmower_high_is_first_crossing_over_path_length(sweepdir):
    got = samples_ratio_vs_lawnmower_high(sweepdir, pass_end=fake_pass_end)
    assert got["trials"] == len(SEEDS) and got["reached"] == len(SEEDS)
    ratios = []
    for seed in SEEDS:
        lh = fake_curve(_cfg("lawnmower-high", seed))
        inf = fake_curve(_cfg("informative", seed))
        first = next(i + 1 for i, v in enumerate(inf) if v <= lh[-1])
        ratios.append(first / lh.size)
        assert got["per_trial"][("lake", seed)]["informative_samples"] == first
    assert got["ratio"][0] == pytest.approx(np.mean(ratios))
    assert got["ratio"][1] == pytest.approx(np.std(ratios, ddof=1))


def test_ratio_looks_up_informative_in_another_sweep(sweepdir, tmp_path):
    # Informative trials of 5 samples, looked up instead of the sweep's own 80-sample ones,
    # cannot reach lawnmower-high's end-of-sweep NMSE: not reached, and their budget shows.
    short = SweepConfig(planners=("informative",), seeds=SEEDS, trial={"samples": 5})
    run_fake(short, tmp_path)
    got = samples_ratio_vs_lawnmower_high(sweepdir, informative_dir=tmp_path,
                                          pass_end=fake_pass_end)
    assert got["trials"] == len(SEEDS) and got["reached"] == 0
    assert math.isnan(got["ratio"][0]) and got["informative_budget"][0] == 5
    assert samples_ratio_vs_lawnmower_high(sweepdir, pass_end=fake_pass_end)["reached"] == 4
    # Informative trials of another rho0 are picked by informative_rho0 (and pair by seed).
    other = SweepConfig(planners=("informative",), rho0=(1.0,), seeds=SEEDS,
                        trial={"samples": SAMPLES})
    run_fake(other, tmp_path / "rho1")
    got = samples_ratio_vs_lawnmower_high(sweepdir, informative_dir=tmp_path / "rho1",
                                          informative_rho0=1.0, pass_end=fake_pass_end)
    lh = fake_curve(_cfg("lawnmower-high", 0))
    inf = fake_curve(FakeTrialConfig(planner="informative", seed=0, samples=SAMPLES, rho0=1.0))
    first = next(i + 1 for i, v in enumerate(inf) if v <= lh[-1])
    assert got["per_trial"][("lake", 0)]["informative_samples"] == first


def test_samples_to_reach_by_planner_counts_the_trials_that_get_there(sweepdir):
    got = samples_to_reach_by_planner(sweepdir, (0.5, 0.01))
    for planner in ("informative", "random"):
        curves = [fake_curve(_cfg(planner, s)) for s in SEEDS]
        hits = [next((i + 1 for i, v in enumerate(c) if v <= 0.5), math.nan) for c in curves]
        stat, reached, n = got[planner][0.5]
        assert (reached, n) == (sum(not math.isnan(h) for h in hits), len(SEEDS))
        assert stat[0] == pytest.approx(np.nanmean(hits))
        assert got[planner][0.01][1] == 0  # below every fake floor


def test_nmse_at_lawnmower_low_end_reads_each_curve_there(sweepdir):
    got = nmse_at_lawnmower_low_end(sweepdir, pass_end=fake_pass_end)
    end = fake_curve(_cfg("lawnmower-low", 0)).size
    assert got["samples"][0] == end
    for planner in ("informative", "random", "lawnmower-high", "lawnmower-low"):
        expected = [fake_curve(_cfg(planner, s))[end - 1] for s in SEEDS]
        assert got[planner][0] == pytest.approx(np.mean(expected))
    # The ordering the fake was built with is what comes out.
    assert got["informative"][0] < got["random"][0] < got["lawnmower-low"][0]


def test_platform_cost_compares_at_the_physical_trials_sample_count(sweepdir, tmp_path):
    # Stand-in "physical" trials: the fake on the mujoco platform with fewer samples.
    phys = SweepConfig(planners=("informative", "random"), platforms=("mujoco",), seeds=SEEDS,
                       trial={"samples": 50, "capacity": 25})
    run_fake(phys, tmp_path)
    got = platform_cost(tmp_path, sweepdir)
    for planner in ("informative", "random"):
        a = [4 * fake_curve(FakeTrialConfig(planner=planner, seed=s, samples=50, capacity=25,
                                            platform="mujoco"))[-1] for s in SEEDS]
        b = [4 * fake_curve(_cfg(planner, s))[49] for s in SEEDS]
        assert got[planner]["physical"][0] == pytest.approx(np.mean(a))
        assert got[planner]["kinematic"][0] == pytest.approx(np.mean(b))
        assert got[planner]["ratio"][0] == pytest.approx(np.mean(np.divide(a, b)))


def test_ping_errors_are_rms_over_each_trials_pings(tmp_path):
    folder = tmp_path / "sweep"
    run_fake(SweepConfig(planners=("informative",), platforms=("mujoco",), seeds=(0, 1),
                         trial={"samples": 10}), folder)
    # Replace each trial's pings by ones with known errors (a dropout row included).
    header = "ping,sample,time_s,x_true,y_true,x_est,y_est,depth_measured,depth_true\n"
    for seed, (dx, dd) in enumerate([(0.3, 0.1), (0.4, 0.2)]):
        rows = [f"1,1,1.0,0,0,{dx},0,5.0,{5.0 + dd}", f"2,2,2.0,1,1,1,{1 + dx},nan,4.0",
                f"3,3,3.0,2,2,{2 - dx},2,6.0,{6.0 - dd}"]
        trial = folder / f"lake__informative__mujoco__rho0.6__seed{seed}"
        (trial / "samples.csv").write_text(header + "\n".join(rows) + "\n")
    got = ping_errors(folder)["informative"]
    assert got["position_rms_m"][0] == pytest.approx(0.35)
    assert got["depth_rms_m"][0] == pytest.approx(0.15)


def test_final_by_planner_groups_and_formats(sweepdir):
    got = final_by(sweepdir, "planner")
    assert set(got) == {"informative", "lawnmower-high", "lawnmower-low", "random"}
    expected = np.mean([fake_curve(_cfg("random", s))[-1] for s in SEEDS])
    assert got["random"]["final_nmse"][0] == pytest.approx(expected)
    assert got["random"]["reestimations"][0] == 2
    assert fmt((0.12345, 0.01, 4)) == "0.123 ± 0.01 (n=4)"
    assert fmt((1.0, math.nan, 1)) == "1 (n=1)"
    assert fmt((0.05, 7e-18, 10)) == "0.05 ± 0 (n=10)"
    assert fmt((math.nan, math.nan, 0)) == "n/a"


def test_first_pass_samples_is_transit_plus_sweep_length_over_step(tmp_path):
    """Real lawnmower-low trials (kinematic): the sweep's end read off the record equals
    (start-to-first-waypoint + sweep length) / step, computed from the planner itself."""
    from asvsim.world.geofence import Geofence
    from asvsim.mission.config import TrialConfig
    from asvsim.mission.run import load_trial_world
    from asvsim.mission.loop import build_planner

    # Through a one-worker pool: its process runs single-threaded BLAS (see asvsim.experiments.executors).
    sweep = SweepConfig(planners=("lawnmower-low",), platforms=("kinematic",),
                        trial={"samples": 1100, "duration_s": 0.0})
    run_sweep(sweep, tmp_path / "long", LocalExecutor(1), progress=False)
    run_sweep(dataclasses.replace(sweep, trial={"samples": 100, "duration_s": 0.0}),
              tmp_path / "short", LocalExecutor(1), progress=False)
    cfg = TrialConfig(planner="lawnmower-low", platform="kinematic", samples=1100, duration_s=0.0)
    world = load_trial_world(cfg)
    start = world.default_start
    wps = build_planner(cfg, world, Geofence(world.bathymetry, start)).plan(None, start)
    length = np.linalg.norm(wps[0] - start) + np.sum(np.linalg.norm(np.diff(wps, axis=0), axis=1))
    expected = length / world.bathymetry.dx
    trial = "lake__lawnmower-low__kinematic__rho0.6__seed0"
    got = first_pass_samples(tmp_path / "long" / trial)
    assert abs(got - expected) <= 1.0
    assert got < 1100  # the trial went on into a second sweep
    with pytest.raises(ValueError, match="raise its sample budget"):
        first_pass_samples(tmp_path / "short" / trial)
