"""BLAS threads and the learning/planning hot paths: ``python scripts/bench.py threads [options]``.

Times, in fresh child processes that import ``learning`` and ``planning`` alone (no
``asvsim``, which pins BLAS through the environment):

* the SOGP update at capacity on a stream where every ping joins the BV set (and so
  forces a deletion): capacity 100, SE-ARD with 3 m lengthscales over the 170 m x 165 m
  lake, pings at uniform random places (the fraction that joined is reported). A joining
  ping either replaces an older entry (join, then the deletion's re-update) or is itself
  the lowest score and is projected instead; the medians of the two are reported apart
  (``replaced_median_us``, ``rejected_median_us``) beside the median over all pings;
* a 12 x 12, n = 10 informative plan (the model's covariance given, as in
  ``bench.py planning``).

Three children, so the same run shows before and after:

* ``threaded``: ``OPENBLAS_NUM_THREADS`` (and OMP/MKL) exported as the number of cores,
  which the packages respect: BLAS as it ran before they limited it themselves;
* ``standalone``: no thread variable exported: the packages limit BLAS at import;
* ``pinned``: the variables exported as 1 (what ``import asvsim`` and bench.py do).

Each child reports the thread count of every BLAS library it loaded. ``--rounds``
repeats the three in turn (the machine may be shared; medians over rounds are given).
Goals (issue 17): update median < 50 us, plan < 20 ms. The parent then measures the bare
``mj_step`` yardstick of the default boat (``_bench_reference``) and gives each median also in
``mj_step`` costs (median / the wall time of one bare step), a figure another machine can check.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
LAKE = (170.0, 165.0)   # east, north extent [m]
CAPACITY = 100


def _child_env(mode: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    value = {"threaded": str(os.cpu_count()), "pinned": "1"}.get(mode)
    if value is not None:
        env.update(dict.fromkeys(THREAD_VARIABLES, value))
    return env


def _sogp_updates(pings: int, seed: int) -> dict:
    """Median SOGP update [us] at capacity on random pings, and the fraction that joined.

    A ping joins when it is novel enough; at capacity one entry is then deleted, which
    may be the newcomer itself (``rejected_newcomers``): the cost is the same either way.
    """
    import numpy as np

    from learning import SparseOnlineGP, SquaredExponentialARD

    rng = np.random.default_rng(seed)
    X = rng.uniform((0.0, 0.0), LAKE, (pings + CAPACITY, 2))
    y = rng.normal(10.0, 3.0, len(X))
    sogp = SparseOnlineGP(SquaredExponentialARD(np.e ** 4, (3.0, 3.0)), np.exp(-2.0), capacity=CAPACITY)
    sogp.update_batch(X[:CAPACITY], y[:CAPACITY])
    times = {"replaced": [], "rejected": [], "other": []}
    for xi, yi in zip(X[CAPACITY:], y[CAPACITY:], strict=True):
        before = (sogp.replacements, sogp.rejected_newcomers)
        t0 = time.perf_counter()
        sogp.update(xi, yi)
        elapsed = time.perf_counter() - t0
        outcome = ("replaced" if sogp.replacements > before[0]
                   else "rejected" if sogp.rejected_newcomers > before[1] else "other")
        times[outcome].append(elapsed)
    every = [t for ts in times.values() for t in ts]
    joined = len(times["replaced"]) + len(times["rejected"])
    # The two ways a joining ping ends, apart: a replacement re-updates the whole state
    # (join, then the deletion); a newcomer with the lowest score is the cheaper projection.
    return {"update_median_us": 1e6 * statistics.median(every), "joined_fraction": joined / pings,
            "replacing_fraction": len(times["replaced"]) / pings,
            **{f"{outcome}_median_us": 1e6 * statistics.median(ts)
               for outcome, ts in times.items() if outcome != "other" and ts},
            "n_bv": sogp.n_bv}


def _plan(repeats: int, seed: int) -> dict:
    """Median seconds of a 12 x 12, n = 10 informative plan on bench_planning's model."""
    import numpy as np
    from bench_planning import _FixedCov, _model

    from planning import CandidateGrid, InformativePlanner

    rng = np.random.default_rng(seed)
    grid = CandidateGrid((0, 12, 0, 12), shape=(12, 12))
    gp = _model(12, rng)
    model = _FixedCov(gp.predict_cov(grid.points), gp.noise_var)
    planner = InformativePlanner(10, grid=grid)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        planner.plan(model, (0.0, 0.0))
        times.append(time.perf_counter() - t0)
    return {"plan_12x12_n10_median_ms": 1e3 * statistics.median(times)}


def _child(pings: int, repeats: int, seed: int) -> dict:
    """One child's figures (run with ``--child`` in a fresh process)."""
    from threadpoolctl import threadpool_info

    import learning
    import planning  # noqa: F401  (imported as a user would: its import limits BLAS too)
    from learning._threads import limit_blas_threads

    out = {"asvsim_imported": "asvsim" in sys.modules, "limit": limit_blas_threads(),
           "blas_threads": {Path(i["filepath"]).name: i["num_threads"]
                            for i in threadpool_info() if i["user_api"] == "blas"},
           "learning": Path(learning.__file__).parent.as_posix()}
    out.update(_sogp_updates(pings, seed))
    out.update(_plan(repeats, seed))
    return out


def _run_child(mode: str, args) -> dict:
    cmd = [sys.executable, __file__, "--child", "--pings", str(args.pings), "--repeats", str(args.repeats),
           "--seed", str(args.seed)]
    done = subprocess.run(cmd, env=_child_env(mode), capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="bench.py threads", description=__doc__.splitlines()[0])
    p.add_argument("--pings", type=int, default=2000, help="timed SOGP updates per child (2000)")
    p.add_argument("--repeats", type=int, default=15, help="timed plans per child (15)")
    p.add_argument("--rounds", type=int, default=2, help="rounds of the three children (2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    return p


def run(argv: list[str]) -> dict:
    args = _parser().parse_args(argv)
    modes = ("threaded", "standalone", "pinned")
    load_before = os.getloadavg()
    rounds = [{mode: _run_child(mode, args) for mode in modes} for _ in range(args.rounds)]
    keys = ("update_median_us", "replaced_median_us", "rejected_median_us", "plan_12x12_n10_median_ms")
    summary = {mode: {key: statistics.median(r[mode][key] for r in rounds)
                      for key in keys if all(key in r[mode] for r in rounds)} for mode in modes}
    from _bench_reference import yardsticks  # here: the children must not import asvsim

    reference = yardsticks()
    step_us = 1e6 * reference["timestep_s"] / reference["bare_mj_step_rtf"]["wall"]
    for figures in summary.values():
        for key in keys[:3]:
            if key in figures:
                figures[key.replace("_median_us", "_in_bare_mj_steps")] = figures[key] / step_us
        figures["plan_in_bare_mj_steps"] = 1e3 * figures["plan_12x12_n10_median_ms"] / step_us
    return {"summary_medians_over_rounds": summary, "reference": reference, "bare_mj_step_us": step_us,
            "rounds": rounds, "cpus": os.cpu_count(),
            "load_average": {"before": list(load_before), "after": list(os.getloadavg())},
            "goals": {"update_median_us": 50.0, "plan_12x12_n10_median_ms": 20.0}}


if __name__ == "__main__":
    _args = _parser().parse_args()
    if not _args.child:
        sys.exit("run it as: python scripts/bench.py threads")
    print(json.dumps(_child(_args.pings, _args.repeats, _args.seed)))
