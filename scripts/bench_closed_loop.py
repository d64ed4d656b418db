"""Closed-loop benchmark: ``python scripts/bench.py closed-loop [--duration 600] [--skip-figures] [--model-toml F]``.

Measures, in one run on one core:
- the real-time factor of the physical loop (physics, sensors, EKF, controller at 10 Hz)
  flying a long lawnmower under 0.3 m/s current and 5 m/s gusty wind for ``--duration``
  simulated seconds, beside the physics-only factor of the same run (its recorded commands
  replayed through a fresh ``VesselSim``, which must retrace the loop's boat); wall clock
  and CPU time, which differ on a shared machine; both also over the bare ``mj_step`` factor of
  the same boat measured in the same run (``_bench_reference``), beside the load average;
- the cost of one ``WaypointController.command()`` for pursuit and LOS, replayed on the
  estimates recorded during that run;
- the NMPC's solve times at 10 Hz (median, 99th percentile, max; wall clock and CPU time,
  which differ on a shared machine) and the tracking figures
  of pursuit, LOS and NMPC on the issue's course (lawnmower, 80 m legs, 20 m apart).

``--model-toml F`` gives the controllers the ``[model]`` of a controller TOML (e.g. the one
``asvsim identify`` writes) instead of the boat's physical 3-DOF model.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from _bench_reference import bare_mj_step, over

from asvsim.control.config import ControllerConfig
from asvsim.control.waypoint import WaypointController
from asvsim.core.config import load_toml
from asvsim.physics.vessel import VesselSim
from asvsim.platforms.control_eval import (
    CommandRecorder,
    fly,
    lawnmower_course,
    track_figures,
)
from asvsim.platforms.tuning import BENCHMARK_SCENARIO as SCENARIO
from asvsim.platforms.tuning import physical_loop_factory


def _loop_rtf(duration: float, make_loop) -> tuple[dict, list, object]:
    """Time the closed loop, then physics alone replaying the same run's commands on a fresh boat."""
    loop, model = make_loop(SCENARIO)
    ctl = WaypointController(ControllerConfig(guidance="los"), model)
    ctl.set_waypoints(lawnmower_course(100.0, 20.0, 10))
    rec = CommandRecorder(ctl, keep_estimates=True)
    commands = []

    class Recording:
        def command(self, estimate, t):
            commands.append(rec.command(estimate, t))
            return commands[-1]

    started, started_cpu = time.perf_counter(), time.process_time()
    loop.run_for(duration, Recording())
    loop_wall, loop_cpu = time.perf_counter() - started, time.process_time() - started_cpu

    sim = VesselSim(loop.cfg.vessel, seed=SCENARIO.seed)
    hold = round(1.0 / (loop.cfg.control_rate_hz * sim.dt))
    started, started_cpu = time.perf_counter(), time.process_time()
    for k in range(round(duration / sim.dt)):
        sim.step(*commands[k // hold])
    physics_wall, physics_cpu = time.perf_counter() - started, time.process_time() - started_cpu
    assert np.allclose(sim.state.position, loop.truth.position), "replay must retrace the loop's boat"
    loop_rtf = {"wall": duration / loop_wall, "cpu": duration / loop_cpu}
    physics_rtf = {"wall": duration / physics_wall, "cpu": duration / physics_cpu}
    bare = bare_mj_step(sim.model, round(duration / sim.dt))
    return ({"loop_rtf": loop_rtf, "physics_rtf": physics_rtf, "bare_mj_step_rtf": bare,
             "loop_rtf_over_bare_mj_step": over(loop_rtf, bare),
             "physics_rtf_over_bare_mj_step": over(physics_rtf, bare),
             "loop_s": {"wall": loop_wall, "cpu": loop_cpu},
             "physics_s": {"wall": physics_wall, "cpu": physics_cpu}, "duration_s": duration,
             "waypoints_reached": ctl.reached}, rec.seen, model)


def _command_cost(seen: list, model) -> dict:
    out = {}
    for guidance in ("pursuit", "los"):
        ctl = WaypointController(ControllerConfig(guidance=guidance), model)
        ctl.set_waypoints(lawnmower_course(100.0, 20.0, 10))
        started = time.perf_counter()
        for estimate, t in seen:
            ctl.command(estimate, t)
        out[f"{guidance}_command_us"] = (time.perf_counter() - started) / len(seen) * 1e6
    return out


def _figures(make_loop) -> dict:
    course = lawnmower_course(80.0, 20.0, 3)
    out = {}
    for guidance in ("pursuit", "los", "nmpc"):
        loop, model = make_loop(SCENARIO)
        config = ControllerConfig(guidance=guidance)
        ctl = WaypointController(config, model)
        fig = track_figures(fly(loop, ctl, course, max_time=400.0), config.speed, config.hit_radius)
        if ctl.nmpc is not None:
            for kind, times in (("wall", ctl.nmpc.solve_times), ("cpu", ctl.nmpc.solve_cpu_times)):
                ms = np.array(times) * 1e3
                fig.update({f"solve_{kind}_ms_median": float(np.median(ms)),
                            f"solve_{kind}_ms_p99": float(np.percentile(ms, 99)),
                            f"solve_{kind}_ms_max": float(ms.max())})
            fig.update(solves=len(ctl.nmpc.solve_times), solve_failures=ctl.nmpc.failures,
                       horizon_s=config.nmpc.horizon_s, intervals=config.nmpc.intervals)
        out[guidance] = fig
    return out


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="bench.py closed-loop")
    ap.add_argument("--duration", type=float, default=600.0, help="simulated seconds of the RTF run")
    ap.add_argument("--skip-figures", action="store_true", help="only the real-time factors and command cost")
    ap.add_argument("--model-toml", default=None, help="controller TOML whose [model] the controllers use")
    args = ap.parse_args(argv)
    controller_model = None if args.model_toml is None else load_toml(ControllerConfig, args.model_toml).model
    make_loop = physical_loop_factory(controller_model=controller_model)
    result, seen, model = _loop_rtf(args.duration, make_loop)
    result["load_average_1min"] = os.getloadavg()[0]
    result.update(_command_cost(seen, model))
    if not args.skip_figures:
        result["figures"] = _figures(make_loop)
    return result
