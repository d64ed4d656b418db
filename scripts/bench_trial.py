"""Benchmark: wall time and real-time factor of the default trials.

``python scripts/bench.py trial [--duration S] [--samples N] [--seed S]``

* the default 1200 s trial on the MuJoCo boat (informative planner, lake,
  a fixed re-planning time charged as simulated time), and
* a 2000-sample trial on the kinematic platform.

For each: the mission loop's wall time and real-time factor (sim time / wall,
from summary.json), and the whole run_trial call (world, loop, files, figures)
in wall and in process CPU time (the machine may be shared). Beside them, measured in
the same run on the trial's own boat: the bare ``mj_step`` factor and the physics-alone
factor (``VesselSim``), and each real-time factor as a fraction of both, so that
figures from different machines compare as ratios; and the load average.
Goal (issue 17): the MuJoCo trial at >= 400x real time and >= 0.4x physics alone;
the kinematic trial at >= 3000x.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from _bench_reference import yardsticks  # imports asvsim, which pins BLAS to one thread

from asvsim.mission.config import TrialConfig
from asvsim.mission.run import run_trial


def _measure(cfg: TrialConfig, folder: Path) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    summary = run_trial(cfg, folder, progress=False, figures=True)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {
        "sim_time_s": summary["sim_time_s"], "samples": summary["samples"],
        "loop_wall_s": summary["wall_time_s"], "real_time_factor": summary["real_time_factor"],
        "run_trial_wall_s": total, "run_trial_cpu_s": cpu,
        # On a shared machine wall time includes waiting for the CPU; this does not.
        # (The loop's own CPU time is not recorded: this one includes world, files, figures.)
        "real_time_factor_cpu": summary["sim_time_s"] / cpu,
        "final_mse": summary["final_mse"], "final_nmse": summary["final_nmse"],
        "reestimations": summary["reestimations"], "replans": summary["replans"],
        "replan_wall_s": summary["replan_wall_s"],
    }


def run(argv: list[str]) -> dict:
    p = argparse.ArgumentParser(prog="bench.py trial")
    p.add_argument("--duration", type=float, default=1200.0, help="MuJoCo trial length [s]")
    p.add_argument("--samples", type=int, default=2000, help="kinematic trial length [samples]")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-trial-") as tmp:
        boat = _measure(TrialConfig(duration_s=args.duration, seed=args.seed), Path(tmp) / "mujoco")
        kin = _measure(TrialConfig(platform="kinematic", samples=args.samples, duration_s=0.0, seed=args.seed),
                       Path(tmp) / "kinematic")
    ref = yardsticks(TrialConfig().mujoco.loop.vessel)
    for row in (boat, kin):   # the kinematic trial has no boat: the default boat is the machine's yardstick
        for name in ("bare_mj_step", "physics_alone"):
            yardstick = ref[f"{name}_rtf"]
            row[f"over_{name}"] = {"loop_wall": row["real_time_factor"] / yardstick["wall"],
                                   "run_trial_cpu": row["real_time_factor_cpu"] / yardstick["cpu"]}
    return {"mujoco": boat, "kinematic": kin, "reference": ref,
            "goals": {"mujoco_rtf": 400.0, "mujoco_over_physics_alone": 0.4, "kinematic_rtf": 3000.0},
            "mujoco_meets_goal": boat["real_time_factor"] >= 400.0
            and boat["over_physics_alone"]["loop_wall"] >= 0.4}
