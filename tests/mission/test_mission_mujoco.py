"""The mission on the MuJoCo boat: end to end, EKF-positioned sounder samples, parking, determinism."""

import csv
import json

import numpy as np
import pytest

from asvsim.mission.config import PlanningConfig, TrialConfig
from asvsim.mission.run import run_trial
from asvsim.mission.trial import FIGURE_FILES, TRIAL_FILES


def _table(path):
    with open(path, newline="") as fh:
        return np.array(list(csv.reader(fh))[1:], dtype=float)


@pytest.mark.slow
def test_a_few_minutes_on_the_boat_end_to_end(tmp_path):
    out = tmp_path / "boat"
    cfg = TrialConfig(duration_s=180.0, seed=1)
    summary = run_trial(cfg, out, progress=False, figures=True)
    for name in TRIAL_FILES + FIGURE_FILES:
        assert (out / name).is_file(), name
    assert summary["sim_time_s"] == pytest.approx(180.0, abs=0.2)
    # About one ping a second while moving; the boat cruises near 1.5 m/s.
    assert 150 <= summary["pings"] <= 181
    assert 0.6 * 1.5 * 150 < summary["distance_m"] < 1.2 * 1.5 * 180
    s = _table(out / "samples.csv")
    est_err = np.hypot(s[:, 5] - s[:, 3], s[:, 6] - s[:, 4])
    assert np.median(est_err) < 0.5                        # the EKF (RTK) position the SOGP learns from
    wet = np.isfinite(s[:, 7])
    assert wet.sum() == summary["samples"]                 # dropouts are pings, not samples
    assert np.median(np.abs(s[wet, 7] - s[wet, 8])) < 0.5  # sounder vs truth under the transducer
    # The map is learnt where the boat has been. In 180 s it sees about a quarter of the lake,
    # so the whole-map NMSE mostly scores the prior mean's guess for the unvisited rest
    # (measured 1.7 here, 0.66 for a zero-mean prior because the unvisited west is shallow):
    # not a measure of learning. Near the track it is: at the evaluation nodes within 5 m
    # of the estimated path, MSE / var(truth there) was 0.04 (0.23 m^2 of 5.8 m^2); a
    # learner that ignores its data scores >= 1 there (a flat map at best equals the variance).
    with np.load(out / "model.npz") as z:
        gx, gy = np.meshgrid(z["x"], z["y"])
        wet = np.isfinite(z["truth"])
        nodes = np.column_stack([gx[wet], gy[wet]])
        dist = np.min(np.hypot(nodes[:, None, 0] - z["path_est"][None, :, 0],
                               nodes[:, None, 1] - z["path_est"][None, :, 1]), axis=1)
        near = dist < 5.0
        t, mean = z["truth"][wet][near], z["mean"][wet][near]
    assert near.sum() > 50
    assert np.mean((mean - t) ** 2) < 0.1 * np.var(t)


def test_boat_lawnmower_never_maps_worse_than_its_prior(tmp_path):
    # The review's case: lawnmower-low on the boat (default 1200 s) peaked at 10,000 m^2 and
    # ended at NMSE 1.85. The untrained map is flat at the first sounding's depth b0.
    summary = run_trial(TrialConfig(planner="lawnmower-low"), tmp_path / "mow", progress=False, figures=False)
    m = _table(tmp_path / "mow" / "metrics.csv")
    s = _table(tmp_path / "mow" / "samples.csv")
    with np.load(tmp_path / "mow" / "model.npz") as z:
        truth = z["truth"][np.isfinite(z["truth"])]
    b0 = s[s[:, 1] == 1, 7][0]
    prior = np.mean((truth - b0) ** 2)
    # One sample moves the map only near it: row 1 is the prior's score to within a few per cent.
    assert np.all(m[:, 3] <= 1.05 * prior)
    assert summary["final_nmse"] < 0.05                   # measured 0.016


@pytest.mark.slow
def test_boat_runs_are_reproducible_with_a_fixed_replanning_charge(tmp_path):
    cfg = TrialConfig(duration_s=40.0, seed=3, planning=PlanningConfig(replan_charge="fixed", replan_fixed_s=2.0))
    a = run_trial(cfg, tmp_path / "a", progress=False, figures=False)
    b = run_trial(cfg, tmp_path / "b", progress=False, figures=False)
    for name in ("config.toml", "metrics.csv", "samples.csv", "model.npz"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert a["replan_charged_s"] == pytest.approx(2.0 * a["replans"], abs=0.01 * a["replans"])
    # Parking for the re-planning: the first ping comes only after the 2 s charge.
    s = _table(tmp_path / "a" / "samples.csv")
    assert s[0, 2] >= 2.0
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["sim_time_s"] == b["sim_time_s"]


def test_an_unreachable_waypoint_is_skipped_not_waited_for():
    from dataclasses import replace

    from asvsim.platforms.config import MujocoConfig
    from asvsim.platforms.carriers import MujocoPlatform
    from asvsim.world.catalogue import load_world

    world = load_world("lake")
    cfg = MujocoConfig(leg_timeout_factor=1.0, leg_timeout_margin_s=5.0)
    # A hit radius far below the boat's tracking accuracy: the first waypoint is never "hit".
    cfg = replace(cfg, controller=replace(cfg.controller, hit_radius=1e-4))
    start = np.asarray(world.default_start, dtype=float)
    platform = MujocoPlatform(cfg, world, start, seed=0, speed_mps=1.5, ping_hz=1.0)
    target = start + np.array([10.0, 0.0])
    list(platform.travel(target.reshape(1, 2)))
    assert platform.skipped_waypoints == 1
    # Deadline: 1 x (10 m / 1.5 m/s) + 5 s after the start, then one control chunk at most.
    assert platform.time <= 10.0 / 1.5 + 5.0 + platform.step_s + 1e-9
    assert np.hypot(*(platform.position - target)) < 3.0  # it did go there
