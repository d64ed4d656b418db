"""Sweep throughput: trials per minute with 1 and with 2 local workers, and their ratio.

``python scripts/bench.py sweep [--trials N] [--samples S] [--planner P] [--workers 1,2]``

Each measurement runs the same N short kinematic trials (seeds 0..N-1 on the default lake)
into a fresh temporary sweep directory, so nothing is reused between them. Wall time
includes the process pool's start-up (spawned workers import asvsim afresh), since a
user pays that too. On a machine shared with other jobs the ratio is a lower bound.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from asvsim.experiments.executors import LocalExecutor
from asvsim.experiments.sweep import run_sweep
from asvsim.experiments.config import SweepConfig


def run(argv: list[str]) -> dict:
    parser = argparse.ArgumentParser(prog="bench.py sweep")
    parser.add_argument("--trials", type=int, default=12, help="trials per measurement")
    parser.add_argument("--samples", type=int, default=3000, help="samples per trial")
    parser.add_argument("--planner", default="informative")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    args = parser.parse_args(argv)
    sweep = SweepConfig(worlds=("lake",), planners=(args.planner,), platforms=("kinematic",),
                        seeds=tuple(range(args.trials)), trial={"samples": args.samples})
    result = {"trials": args.trials, "samples_per_trial": args.samples,
              "planner": args.planner, "cpu_count": os.cpu_count(),
              "load_average_1min_before": os.getloadavg()[0]}
    rates = {}
    for workers in (int(w) for w in args.workers.split(",")):
        with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
            t0 = time.perf_counter()
            outcome = run_sweep(sweep, tmp, LocalExecutor(workers), progress=False)
            wall = time.perf_counter() - t0
        if outcome.failed:
            raise RuntimeError(f"{outcome.failed} benchmark trial(s) failed")
        rates[workers] = 60.0 * args.trials / wall
        result[f"wall_s_{workers}_workers"] = round(wall, 2)
        result[f"trials_per_min_{workers}_workers"] = round(rates[workers], 3)
    result["load_average_1min_after"] = os.getloadavg()[0]
    if 1 in rates and 2 in rates:
        result["scaling_2_over_1"] = round(rates[2] / rates[1], 3)
    return result
