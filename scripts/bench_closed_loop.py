"""Closed-loop benchmark: ``python scripts/bench.py closed-loop [--duration 600] [--skip-figures] [--courses]
[--model-source physics|identified] [--model-toml F]``.

Measures, in one run on one core:
- the real-time factor of the physical loop (physics, sensors, EKF, controller at 10 Hz)
  flying a long lawnmower under 0.3 m/s current and 5 m/s gusty wind for ``--duration``
  simulated seconds, beside the physics-only factor of the same run (its recorded commands
  replayed through a fresh ``VesselSim``, one ``advance`` per held command, which must retrace
  the loop's boat); wall clock and CPU time, which differ on a shared machine; both also over
  the bare ``mj_step`` factor of the same boat measured in the same run (``_bench_reference``),
  beside the load average;
- the cost of one ``WaypointController.command()`` for pursuit and LOS, replayed on the
  estimates recorded during that run;
- the NMPC's solve times at 10 Hz (median, 99th percentile, max; wall clock and CPU time,
  which differ on a shared machine) and the tracking figures
  of pursuit, LOS and NMPC on the issue's course (lawnmower, 80 m legs, 20 m apart).

``--courses`` measures instead the seven courses of issue 16's acceptance rule
(``asvsim.platforms.tuning.COURSE_SCENARIOS``: the lawnmower of 80 m legs x 3 rows under turned
current and wind): the tracking figures of LOS and NMPC per course, beside the bare ``mj_step``
factor and the load average of the same run.

The controllers' 3-DOF model: the boat's default (``asvsim.platforms.controller_model``: the
shipped identified model), or ``--model-source physics`` (the boat's physical model) or
``identified`` (the shipped identified one, named), or ``--model-toml F`` for the ``[model]`` of
a controller TOML (e.g. one ``asvsim identify`` wrote).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np
from _bench_reference import bare_mj_step, over, replay_physics

from asvsim.control.config import ControllerConfig, ModelConfig
from asvsim.control.waypoint import WaypointController
from asvsim.core.config import load_toml
from asvsim.platforms.control_eval import (
    CommandRecorder,
    fly,
    lawnmower_course,
    track_figures,
)
from asvsim.platforms.controller_model import shipped_model
from asvsim.platforms.tuning import BENCHMARK_SCENARIO as SCENARIO
from asvsim.platforms.tuning import COURSE_SCENARIOS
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

    dt = loop.sim.dt
    hold = round(1.0 / (loop.cfg.control_rate_hz * dt))
    n_steps = round(duration / dt)
    physics_wall, physics_cpu, sim = replay_physics(loop.cfg.vessel, SCENARIO.seed, commands, hold, n_steps)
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


def _figures(make_loop, scenario=SCENARIO, guidances=("pursuit", "los", "nmpc")) -> dict:
    course = lawnmower_course(80.0, 20.0, 3)
    out = {}
    for guidance in guidances:
        loop, model = make_loop(scenario)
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


def _courses(make_loop) -> dict:
    """LOS and NMPC figures on each of the seven courses, with the machine's yardstick and load."""
    courses = []
    for scenario in COURSE_SCENARIOS:
        figures = _figures(make_loop, scenario, ("los", "nmpc"))
        courses.append({"scenario": dataclasses.asdict(scenario), **figures})
    loop, _ = make_loop(COURSE_SCENARIOS[0])
    return {"courses": courses, "bare_mj_step_rtf": bare_mj_step(loop.sim.model),
            "load_average_1min": os.getloadavg()[0],
            "los_xte_mean": [c["los"]["xte_mean"] for c in courses],
            "nmpc_xte_mean": [c["nmpc"]["xte_mean"] for c in courses]}


def _controller_model(args) -> ModelConfig | None:
    """The ``ModelConfig`` the options select (None: the factory's default)."""
    if args.model_toml is not None:
        return load_toml(ControllerConfig, args.model_toml).model
    if args.model_source == "physics":
        return ModelConfig(source="physics")
    if args.model_source == "identified":
        return shipped_model("asv")
    return None


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="bench.py closed-loop")
    ap.add_argument("--duration", type=float, default=600.0, help="simulated seconds of the RTF run")
    ap.add_argument("--skip-figures", action="store_true", help="only the real-time factors and command cost")
    ap.add_argument("--courses", action="store_true", help="the seven courses of issue 16 (LOS and NMPC) only")
    ap.add_argument("--model-source", choices=("physics", "identified"), default=None,
                    help="the controllers' model: the boat's physical one, or its shipped identified one "
                         "(default: the boat's default, asvsim.platforms.controller_model)")
    ap.add_argument("--model-toml", default=None, help="controller TOML whose [model] the controllers use")
    args = ap.parse_args(argv)
    controller_model = _controller_model(args)
    make_loop = physical_loop_factory(controller_model=controller_model)
    if args.courses:
        result = _courses(make_loop)
        result["model_source"] = "boat" if controller_model is None else controller_model.source
        return result
    result, seen, model = _loop_rtf(args.duration, make_loop)
    result["load_average_1min"] = os.getloadavg()[0]
    result.update(_command_cost(seen, model))
    if not args.skip_figures:
        result["figures"] = _figures(make_loop)
    return result
