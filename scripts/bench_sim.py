"""Benchmark: real-time factor of the boat physics, and the bare mj_step ceiling.

``python scripts/bench.py sim [--model asv] [--seconds 600] [--timestep 0.01]``

Simulates ``--seconds`` of a turning boat with hydrodynamics, gusty wind
(5 m/s + OU gusts 1 m/s) and a current (0.3 m/s uniform + a gyre) at the
default timestep, in one process on one core, then times the bare ``mj_step``
of the same compiled model for the same number of steps (``_bench_reference``). Wall-clock and CPU
figures are both given: on a shared machine the wall clock includes waiting
for a core, so the CPU figure is what one idle core would do.
"""

from __future__ import annotations

import argparse
import os
import time

from _bench_reference import bare_mj_step, over

from asvsim.physics.config import CurrentConfig, VesselConfig, WindConfig
from asvsim.physics.vessel import VesselSim


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="bench.py sim")
    ap.add_argument("--model", default="asv")
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--timestep", type=float, default=VesselConfig.timestep)
    args = ap.parse_args(argv)
    cfg = VesselConfig(model=args.model, timestep=args.timestep,
                       wind=WindConfig(mean_speed=5.0, toward_deg=30.0, gust_std=1.0),
                       current=CurrentConfig(speed=0.3, toward_deg=120.0, gyre_speed=0.2,
                                             gyre_radius=40.0))
    sim = VesselSim(cfg, seed=0)
    n = round(args.seconds / sim.dt)
    sim.advance(0.8, 0.6, sim.dt)   # warm-up of one step (imports, caches)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    sim.advance(0.8, 0.6, (n - 1) * sim.dt)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    simulated = (n - 1) * sim.dt

    rtf = {"wall": simulated / wall, "cpu": simulated / cpu}
    bare = bare_mj_step(sim.model, n - 1)
    s = sim.state
    return {
        "model": args.model,
        "timestep_s": sim.dt,
        "simulated_s": simulated,
        "steps": n - 1,
        "wall_s": wall,
        "cpu_s": cpu,
        "real_time_factor": rtf["wall"],
        "real_time_factor_cpu": rtf["cpu"],
        "us_per_step": 1e6 * wall / (n - 1),
        "bare_real_time_factor": bare["wall"],
        "bare_real_time_factor_cpu": bare["cpu"],
        "over_bare_mj_step": over(rtf, bare),
        # a shared machine slows the wall clock, not the CPU time: report the load too
        "load_average_1min": os.getloadavg()[0],
        "cpus": os.cpu_count(),
        "final_speed_mps": float((s.velocity_world[:2] ** 2).sum() ** 0.5),
    }
