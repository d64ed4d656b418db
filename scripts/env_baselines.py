"""Reference policies of the Gymnasium environments, over seeds: ``python scripts/env_baselines.py``.

Survey-v0 (``--world``, ``--samples``, ``--platform``, ``--action``, ``--reward``; random starts
drawn from each seed): the informative planner, the lawnmower (``--level``) and a random policy;
per policy the mean and standard deviation over ``--seeds`` of the return and the final NMSE.
Helm-v0: the LOS reference policy and a random policy over ``--helm-seeds`` (random weather), and
the LOS policy against the closed-loop benchmark (``scripts/bench.py closed-loop``) on the
benchmark's course and weather: both cross-track errors and their relative difference
(``--skip-helm`` leaves Helm out). Prints one JSON object; every figure comes from
asvsim.envs.policies.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

# importing asvsim pins BLAS to one thread (before numpy is first imported)
from asvsim.envs.helm import HelmEnv
from asvsim.envs.policies import (
    InformativePolicy,
    LawnmowerPolicy,
    LosPolicy,
    RandomPolicy,
    los_against_benchmark,
    run_episode,
)
from asvsim.envs.survey import SurveyEnv
from asvsim.platforms.tuning import BENCHMARK_SCENARIO


def _stats(values) -> dict:
    values = [float(v) for v in values]
    return {"mean": statistics.fmean(values), "std": statistics.pstdev(values), "values": values}


def survey(args) -> dict:
    env = SurveyEnv(world=args.world, samples=args.samples, platform=args.platform, action=args.action,
                    reward=args.reward)
    policies = {"informative": InformativePolicy(env), f"lawnmower-{args.level}": LawnmowerPolicy(env, args.level),
                "random": RandomPolicy(env, seed=0)}
    out = {}
    for name, policy in policies.items():
        runs = [run_episode(env, policy, seed=s) for s in args.seeds]
        out[name] = {"return": _stats([r["return"] for r in runs]),
                     "final_nmse": _stats([r["info"]["nmse"] for r in runs]),
                     "steps": _stats([r["steps"] for r in runs])}
    return out


def helm(args) -> dict:
    env = HelmEnv()
    out = {}
    for name, policy in (("los", LosPolicy(env)), ("random", RandomPolicy(env, seed=0))):
        runs = [run_episode(env, policy, seed=s) for s in args.helm_seeds]
        out[name] = {"return": _stats([r["return"] for r in runs]),
                     "waypoints": _stats([r["info"]["waypoint"] for r in runs]),
                     "steps": _stats([r["steps"] for r in runs])}
    ours, bench = los_against_benchmark(env, BENCHMARK_SCENARIO)
    out["los_vs_benchmark"] = {"env_xte_mean": ours["xte_mean"], "benchmark_xte_mean": bench["xte_mean"],
                               "relative_difference": ours["xte_mean"] / bench["xte_mean"] - 1.0,
                               "env_reached": ours["reached"], "benchmark_reached": bench["reached"]}
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="env_baselines.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--world", default="lake")
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--platform", default="kinematic", choices=("kinematic", "mujoco"))
    ap.add_argument("--action", default="discrete", choices=("discrete", "box"))
    ap.add_argument("--reward", default="nmse", choices=("nmse", "variance"))
    ap.add_argument("--level", default="low", choices=("low", "high"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--helm-seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--skip-helm", action="store_true")
    args = ap.parse_args(argv)
    result = {"survey": survey(args), "settings": vars(args)}
    if not args.skip_helm:
        result["helm"] = helm(args)
    print(json.dumps(result, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
