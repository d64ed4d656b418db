"""The mission on the MuJoCo boat: end to end, EKF-positioned sounder samples, parking, determinism."""

import csv
import json

import numpy as np
import pytest

from asvsim.mission import PlanningConfig, TrialConfig, run_trial
from asvsim.trial import FIGURE_FILES, TRIAL_FILES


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
    m = _table(out / "metrics.csv")
    assert m[-1, 3] < m[0, 3]                              # the map improves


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

    from asvsim.platforms import MujocoConfig, MujocoPlatform
    from asvsim.worlds import load_world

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
