"""Environment benchmark: ``python scripts/bench.py env [--survey-steps N] [--helm-steps N] [--world W]``.

Env steps per second, wall clock and process CPU (the machine may be shared), of random actions:
- ``asvsim/Survey-v0`` on the kinematic platform (discrete cells of ``--world``; a step is a
  whole leg, so samples per second are reported too) and on the MuJoCo boat (``--mujoco-steps``);
- ``asvsim/Helm-v0`` (one step = one 10 Hz control period of the physical loop), with the
  simulated-time real-time factor, beside the bare ``mj_step`` factor of the same boat measured
  in the same run (``_bench_reference``) and the load average.
Episodes are reset (not timed) when they end.
"""

from __future__ import annotations

import argparse
import os
import time

from _bench_reference import bare_mj_step

from asvsim.envs.helm import HelmEnv
from asvsim.envs.survey import SurveyEnv


def _rate(env, steps: int, seed: int = 0) -> dict:
    """Time ``steps`` random steps of ``env``; resets between episodes are excluded."""
    env.action_space.seed(seed)
    env.reset(seed=seed)
    wall = cpu = 0.0
    for _ in range(steps):
        action = env.action_space.sample()
        t0, c0 = time.perf_counter(), time.process_time()
        _, _, terminated, truncated, _ = env.step(action)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
        if terminated or truncated:
            env.reset()
    return {"steps": steps, "steps_per_s": {"wall": steps / wall, "cpu": steps / cpu}, "wall_s": wall}


def _survey(platform: str, steps: int, world: str) -> dict:
    env = SurveyEnv(world=world, platform=platform, samples=10 ** 6)
    out = _rate(env, steps)
    out["samples"] = env.mission.samples
    out["samples_per_s_wall"] = env.mission.samples / out["wall_s"]
    return out


def _helm(steps: int) -> dict:
    env = HelmEnv(time_limit_s=10 ** 5)
    out = _rate(env, steps)
    out["real_time_factor_wall"] = steps * env.dt / out["wall_s"]
    out["bare_mj_step_rtf"] = bare_mj_step(env.loop.sim.model)
    out["real_time_factor_wall_over_bare_mj_step"] = out["real_time_factor_wall"] / out["bare_mj_step_rtf"]["wall"]
    return out


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="bench.py env")
    ap.add_argument("--survey-steps", type=int, default=50)
    ap.add_argument("--mujoco-steps", type=int, default=5)
    ap.add_argument("--helm-steps", type=int, default=2000)
    ap.add_argument("--world", default="lake")
    args = ap.parse_args(argv)
    return {"survey_kinematic": _survey("kinematic", args.survey_steps, args.world),
            "survey_mujoco": _survey("mujoco", args.mujoco_steps, args.world),
            "helm": _helm(args.helm_steps), "load_average_1min": os.getloadavg()[0]}
