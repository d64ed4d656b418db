"""Benchmark: EKF predict/update cost, and the physical loop's real-time factor beside physics alone.

``python scripts/bench.py estimation [--duration S] [--seed N] [--no-figures]``

1. A timed run of the standard navigation scenario (asvsim.nav_eval; 600 s, current 0.3 m/s,
   wind 5 m/s with gusts, waypoint controller): wall time of the whole loop (physics + sensors +
   EKF + controller), with the physics steps (``sim.step``) and the controller's calls timed
   inside the same run, so the shares come from one run.
2. The same run again, recording every EKF input, replayed through a copy of the filter as it
   was at t = 0 to time each operation alone: an IMU sample (buffering plus its share of the
   batch propagation), one batch propagation, a GNSS update, a heading update, an estimate.
3. Unless --no-figures: the navigation figures of the recorded run (nav_eval.navigation_figures).
"""

from __future__ import annotations

import argparse
import copy
import logging
import time

from asvsim.nav_eval import NavScenario, navigation_figures, run_navigation

clock = time.perf_counter


def _timed_run(scenario: NavScenario, seed: int) -> dict:
    spent = {"physics": 0.0, "control": 0.0}

    def prepare(loop, controller):
        step = loop.sim.step

        def timed_step(left, right):
            t0 = clock()
            step(left, right)
            spent["physics"] += clock() - t0

        loop.sim.step = timed_step  # the instance attribute shadows the method for this run

        class TimedController:
            def command(self, estimate, t):
                t0 = clock()
                out = controller.command(estimate, t)
                spent["control"] += clock() - t0
                return out

        return TimedController()

    t0 = clock()
    run_navigation(scenario, seed=seed, record=False, prepare=prepare)
    wall = clock() - t0  # includes building the loop (about 0.1 s)
    d = scenario.duration_s
    return {
        "sim_s": d, "wall_s": wall,
        "rtf_closed_loop": d / wall,
        "rtf_physics_sensors_ekf": d / (wall - spent["control"]),
        "rtf_physics_only": d / spent["physics"],
        "ms_per_sim_s": {"total": 1e3 * wall / d, "physics": 1e3 * spent["physics"] / d,
                         "controller": 1e3 * spent["control"] / d,
                         "sensors_ekf_loop": 1e3 * (wall - spent["physics"] - spent["control"]) / d},
    }


def _capture(ekf, events: list) -> None:
    """Make ``ekf`` append each input call (name, args, kwargs) to ``events``."""
    for name in ("add_imu", "add_heading", "add_gnss", "estimate"):
        original = getattr(ekf, name)

        def call(*args, _name=name, _original=original, **kwargs):
            events.append((_name, args, kwargs))
            return _original(*args, **kwargs)

        setattr(ekf, name, call)


def _replay(ekf, events: list) -> dict:
    """Time each EKF operation alone, replaying ``events`` on ``ekf`` (the t = 0 filter)."""
    totals = dict.fromkeys(("add_imu", "flush", "add_heading", "add_gnss", "estimate"), 0.0)
    counts = dict.fromkeys(totals, 0)
    for name, args, kwargs in events:
        if name != "add_imu" and ekf._buffer:
            t0 = clock()
            ekf._flush()  # the batch propagation the next call would do, timed on its own
            totals["flush"] += clock() - t0
            counts["flush"] += 1
        t0 = clock()
        getattr(ekf, name)(*args, **kwargs)
        totals[name] += clock() - t0
        counts[name] += 1
    us = {k: 1e6 * totals[k] / max(1, counts[k]) for k in totals}
    return {
        "predict_us_per_imu_sample": 1e6 * (totals["add_imu"] + totals["flush"]) / max(1, counts["add_imu"]),
        "buffer_us_per_imu_sample": us["add_imu"],
        "batch_propagation_us": us["flush"],
        "gnss_update_us": us["add_gnss"], "heading_update_us": us["add_heading"],
        "estimate_us": us["estimate"], "calls": counts,
    }


def run(argv: list[str]) -> dict:
    parser = argparse.ArgumentParser(prog="bench.py estimation", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds (default 600)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-figures", action="store_true", help="skip the navigation figures")
    args = parser.parse_args(argv)
    logging.getLogger("asvsim.estimation").setLevel(logging.ERROR)  # the glitch is meant to be gated
    scenario = NavScenario(duration_s=args.duration)
    out = {"scenario": {"duration_s": scenario.duration_s, "outage": list(scenario.outage),
                        "glitch": list(scenario.glitch), "seed": args.seed},
           "loop": _timed_run(scenario, args.seed)}
    events: list = []
    start = {}

    def prepare(loop, controller):
        start["ekf"] = copy.deepcopy(loop.ekf)
        _capture(loop.ekf, events)
        return controller

    loop, recorder, controller = run_navigation(scenario, seed=args.seed, prepare=prepare)
    out["ekf"] = _replay(start["ekf"], events)
    out["waypoints_reached"] = controller.reached
    out["rejections"] = dict(loop.ekf.rejections)
    if not args.no_figures and scenario.duration_s >= scenario.glitch[0] + 5.0:
        out["figures"] = navigation_figures(recorder.arrays(), scenario)
    return out
