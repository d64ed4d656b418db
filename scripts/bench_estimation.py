"""Benchmark: EKF predict/update cost, and the physical loop's real-time factor beside physics alone.

``python scripts/bench.py estimation [--duration S] [--seed N] [--no-figures]``

1. A timed run of the standard navigation scenario (asvsim.platforms.nav_scenario; 600 s, current 0.3 m/s,
   wind 5 m/s with gusts, waypoint controller): wall and CPU time of the whole loop (physics +
   sensors + EKF + controller), the controller's calls timed inside it; then physics alone:
   a fresh boat stepped through the run's own command sequence (it retraces the same
   trajectory, checked), so both figures describe the same run.
2. The same run again, recording every EKF input, replayed through a copy of the filter as it
   was at t = 0 to time each operation alone (CPU time): an IMU sample (buffering plus its
   share of the batch propagation), one batch propagation, a GNSS update, a heading update,
   an estimate.
3. Unless --no-figures: the navigation figures of the recorded run (nav_eval.navigation_figures).

Every real-time factor is also given over the bare ``mj_step`` factor of the same boat, measured
in the same run (``_bench_reference``), beside the load average.
"""

from __future__ import annotations

import argparse
import copy
import logging
import os
import time

import numpy as np
from _bench_reference import bare_mj_step, over, replay_physics

from asvsim.platforms.nav_scenario import (
    NavScenario,
    navigation_figures,
    run_navigation,
)

clock = time.perf_counter
cpu = time.process_time  # the machine may be shared: CPU time is the steadier figure


def _timed_run(scenario: NavScenario, seed: int) -> dict:
    """Time the closed loop, then physics alone replaying the same commands on a fresh boat."""
    spent = {"control_wall": 0.0, "control_cpu": 0.0}
    commands = []

    def prepare(loop, controller):
        class TimedController:
            def command(self, estimate, t):
                t0, c0 = clock(), cpu()
                out = controller.command(estimate, t)
                spent["control_wall"] += clock() - t0
                spent["control_cpu"] += cpu() - c0
                commands.append(out)
                return out

        spent["start"], spent["start_cpu"] = clock(), cpu()  # building the boat is not the loop
        return TimedController()

    loop, _, _ = run_navigation(scenario, seed=seed, record=False, prepare=prepare)
    wall, busy = clock() - spent["start"], cpu() - spent["start_cpu"]
    dt = loop.sim.dt
    hold = round(1.0 / (loop.cfg.control_rate_hz * dt))
    n_steps = round(scenario.duration_s / dt)
    physics_wall, physics_cpu, sim = replay_physics(scenario.loop_config().vessel, seed, commands, hold, n_steps)
    assert np.allclose(sim.state.position, loop.truth.position), "replay must retrace the loop's boat"
    d = scenario.duration_s
    rtf = {"closed_loop": {"wall": d / wall, "cpu": d / busy},
           "physics_sensors_ekf": {"wall": d / (wall - spent["control_wall"]),
                                   "cpu": d / (busy - spent["control_cpu"])},
           "physics_only": {"wall": d / physics_wall, "cpu": d / physics_cpu}}
    bare = bare_mj_step(sim.model, n_steps)
    return {
        "sim_s": d, "wall_s": wall, "cpu_s": busy,
        **{f"rtf_{k}": v for k, v in rtf.items()},
        "rtf_bare_mj_step": bare,
        **{f"rtf_{k}_over_bare_mj_step": over(v, bare) for k, v in rtf.items()},
        "rtf_physics_sensors_ekf_over_physics_only": over(rtf["physics_sensors_ekf"], rtf["physics_only"]),
        "cpu_ms_per_sim_s": {"total": 1e3 * busy / d, "physics_replayed": 1e3 * physics_cpu / d,
                             "controller": 1e3 * spent["control_cpu"] / d,
                             "sensors_ekf_loop": 1e3 * (busy - physics_cpu - spent["control_cpu"]) / d},
        "load_average_1min": os.getloadavg()[0],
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
    """CPU time of each EKF operation alone, replaying ``events`` on ``ekf`` (the t = 0 filter).

    Runs of consecutive IMU samples are timed as one interval; before a call that propagates
    the buffered samples (a heading update, an estimate, a GNSS fix newer than the propagated
    state), that propagation is timed on its own.
    """
    totals = dict.fromkeys(("add_imu", "flush", "add_heading", "add_gnss", "estimate"), 0.0)
    counts = dict.fromkeys(totals, 0)
    i = 0
    while i < len(events):
        name, args, kwargs = events[i]
        if name == "add_imu":
            j = i
            while j < len(events) and events[j][0] == "add_imu":
                j += 1
            c0 = cpu()
            for _, a, k in events[i:j]:
                ekf.add_imu(*a, **k)
            totals["add_imu"] += cpu() - c0
            counts["add_imu"] += j - i
            i = j
            continue
        if ekf._buffer and (name != "add_gnss" or ekf.time < args[0].time):
            c0 = cpu()
            ekf._flush()
            totals["flush"] += cpu() - c0
            counts["flush"] += 1
        c0 = cpu()
        getattr(ekf, name)(*args, **kwargs)
        totals[name] += cpu() - c0
        counts[name] += 1
        i += 1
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
    logging.getLogger("asvsim.navigation.ekf").setLevel(logging.ERROR)  # the glitch is meant to be gated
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
