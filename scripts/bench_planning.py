"""Planning benchmark: ``python scripts/bench.py planning [--repeats R] [--full-naive] [--seed S]``.

Times, on one model (an exact GP conditioned on 40 random soundings, SE kernel
with lengthscale 2 cells, noise 0.05):

* the informative plan (MI + DP + open TSP, the model's covariance given) on
  12 x 12 with n = 10 (goal < 0.2 s) and on 30 x 30 with n = 10 (goal < 5 s);
* beside each, a naive evaluation of the same DP: Python loops over every
  (predecessor, cell) pair, each MI term from log-determinants of submatrices.
  On 12 x 12 it runs whole and its V tables are compared with the fast ones;
  on 30 x 30 it is timed on a sample of terms and extrapolated, unless
  ``--full-naive`` (minutes);
* the informative-path plan (issue 13) on the default lake's box (184.5 m x 165 m,
  pings every 1.5 m, an exact GP with the lake's lengthscales 31 m / 37 m on 40
  soundings): 12 x 12 with about 60 pings per route (4 legs of <= 1.5 cells; goal
  < 0.5 s), 30 x 30 likewise (6 legs of <= 2.5 cells; goal < 10 s), and 12 x 12 with
  the mission's default 8 legs of <= 2 cells; beside the paper planner's figures of
  the same run. The route's pings are reported (a transit can make them more).
* open_tsp on 12 points (exact Held-Karp) beside a pure-Python Held-Karp.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import statistics
import time

import numpy as np

from learning import ExactGP, SquaredExponentialARD
from planning import (
    CandidateGrid,
    InformativePathPlanner,
    InformativePlanner,
    informative_dp,
    measurement_cov,
    open_tsp,
    path_length,
)


def _timed(fn, repeats: int):
    """(median seconds, last result) over ``repeats`` calls."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _model(side: int, rng: np.random.Generator) -> ExactGP:
    X = rng.uniform(0, side, (40, 2))
    gp = ExactGP(SquaredExponentialARD(1.0, [2.0, 2.0]), 0.05)
    return gp.fit(X, rng.normal(size=40))


class _FixedCov:
    """The model's covariance computed once, so plan timings exclude the GP itself."""

    def __init__(self, cov: np.ndarray, noise_var: float):
        self.cov, self.noise_var = cov, noise_var

    def predict_cov(self, X):
        return self.cov


def _logdet(S: np.ndarray, idx: list[int]) -> float:
    return float(np.linalg.slogdet(S[np.ix_(idx, idx)])[1]) if idx else 0.0


def _rest_term(S: np.ndarray, x: int, logdet_all: float) -> float:
    """2 H(Z_x | Z_{X minus x}) up to the shared constant: log det S - log det S_{-x}."""
    others = [j for j in range(len(S)) if j != x]
    return logdet_all - _logdet(S, others)


def _pair_gain(S: np.ndarray, path: list[int], x: int, rest: float) -> float:
    """I(Z_x; Z_rest | Z_path) = H(x | path) - H(x | X minus x), from log-determinants."""
    return 0.5 * (_logdet(S, path + [x]) - _logdet(S, path) - rest)


def naive_dp(S: np.ndarray, n: int) -> np.ndarray:
    """The same recursion with loops and log-determinants; returns the (n, k) V tables."""
    k = len(S)
    logdet_all = _logdet(S, list(range(k)))
    rest = [_rest_term(S, x, logdet_all) for x in range(k)]
    values = [[_pair_gain(S, [], x, rest[x]) for x in range(k)]]
    paths = [[x] for x in range(k)]
    for _ in range(1, n):
        row, new_paths = [], []
        for x in range(k):
            best, best_s = -math.inf, -1
            for s in range(k):
                if x not in paths[s]:
                    v = values[-1][s] + _pair_gain(S, paths[s], x, rest[x])
                    if v > best:
                        best, best_s = v, s
            row.append(best)
            new_paths.append(paths[best_s] + [x])
        values.append(row)
        paths = new_paths
    return np.array(values)


def naive_dp_estimate(S: np.ndarray, n: int, rng: np.random.Generator, samples: int = 2000) -> float:
    """Seconds the naive DP would take: sampled term costs x the number of terms.

    It evaluates k rest terms and (n - 1) k^2 pair gains (paths of 1..n-1 cells).
    """
    k = len(S)
    logdet_all = _logdet(S, list(range(k)))
    cells = rng.choice(k, size=min(k, 8), replace=False)
    t0 = time.perf_counter()
    for x in cells:
        _rest_term(S, int(x), logdet_all)
    rest_cost = (time.perf_counter() - t0) / len(cells)
    pair_total = 0.0
    for length in range(1, n):
        t0 = time.perf_counter()
        for _ in range(samples // (n - 1)):
            path = [int(v) for v in rng.choice(k, size=length + 1, replace=False)]
            _pair_gain(S, path[:-1], path[-1], 0.0)
        pair_total += (time.perf_counter() - t0) / (samples // (n - 1)) * k * k
    return k * rest_cost + pair_total


def naive_held_karp(start, pts) -> float:
    """Open-path Held-Karp in plain Python dictionaries; returns the optimal length."""
    m = len(pts)
    d = lambda a, b: math.dist(a, b)
    cost = {(1 << j, j): d(start, pts[j]) for j in range(m)}
    for size in range(2, m + 1):
        for subset in itertools.combinations(range(m), size):
            bits = sum(1 << j for j in subset)
            for j in subset:
                prev = bits & ~(1 << j)
                cost[bits, j] = min(cost[prev, i] + d(pts[i], pts[j]) for i in subset if i != j)
    return min(cost[(1 << m) - 1, j] for j in range(m))


def _plan_case(side: int, n: int, repeats: int, full_naive: bool, rng: np.random.Generator) -> dict:
    grid = CandidateGrid((0, side, 0, side), shape=(side, side))
    gp = _model(side, rng)
    cov_time, cov = _timed(lambda: gp.predict_cov(grid.points), repeats)
    planner = InformativePlanner(n, grid=grid)
    model = _FixedCov(cov, gp.noise_var)
    plan_time, _ = _timed(lambda: planner.plan(model, (0.0, 0.0)), repeats)
    S = measurement_cov(cov, gp.noise_var)
    dp_time, fast = _timed(lambda: informative_dp(S, n), repeats)
    out = {"cells": grid.size, "n_waypoints": n, "plan_s": plan_time, "dp_s": dp_time,
           "model_predict_cov_s": cov_time}
    if full_naive or side <= 12:
        t0 = time.perf_counter()
        naive = naive_dp(S, n)
        out["naive_dp_s"] = time.perf_counter() - t0
        out["naive_extrapolated"] = False
        reachable = np.isfinite(fast.values)
        out["naive_same_reachable"] = bool(np.array_equal(reachable, np.isfinite(naive)))
        out["naive_max_abs_diff"] = float(np.max(np.abs(naive[reachable] - fast.values[reachable])))
    else:
        out["naive_dp_s"] = naive_dp_estimate(S, n, rng)
        out["naive_extrapolated"] = True
    out["speedup_dp"] = out["naive_dp_s"] / dp_time
    out["speedup_plan"] = out["naive_dp_s"] / plan_time
    return out


LAKE_BOX = (0.0, 184.5, 0.0, 165.0)     # the default lake's extent [m]
LAKE_PING_M = 1.5                       # its kinematic step (one grid cell) [m]


def _path_case(side: int, n_legs: int, max_leg: float, repeats: int, rng: np.random.Generator) -> dict:
    """informative-path on a side x side "edge" grid over the lake's box (plan time without
    the model's covariance, which is reported apart)."""
    grid = CandidateGrid(LAKE_BOX, shape=(side, side), layout="edge", margin=5.0)
    X = rng.uniform(LAKE_BOX[::2], LAKE_BOX[1::2], (40, 2))
    gp = ExactGP(SquaredExponentialARD(54.6, [31.0, 37.0]), 0.135).fit(X, rng.normal(size=40))
    cov_time, cov = _timed(lambda: gp.predict_cov(grid.points), repeats)
    t0 = time.perf_counter()
    planner = InformativePathPlanner(grid, LAKE_PING_M, n_legs=n_legs, max_leg=max_leg)
    build_time = time.perf_counter() - t0
    start = np.array([92.0, 82.0])
    plan_time, _ = _timed(lambda: planner.plan(_FixedCov(cov, gp.noise_var), start), repeats)
    return {"cells": grid.size, "n_legs": n_legs, "max_leg_cells": max_leg, "legs": len(planner.node_legs),
            "route_pings": planner.last_route.pings, "route_value": planner.last_route.value,
            "plan_s": plan_time, "build_s": build_time, "model_predict_cov_s": cov_time}


def run(argv: list[str]) -> dict:
    parser = argparse.ArgumentParser(prog="bench.py planning", description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed calls per figure (median)")
    parser.add_argument("--full-naive", action="store_true", help="run the 30 x 30 naive DP whole")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    result = {
        # Threaded BLAS on an oversubscribed machine slows factorisations > 128 a lot.
        "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
        "plan_12x12_n10": {**_plan_case(12, 10, args.repeats, args.full_naive, rng), "goal_s": 0.2},
        "plan_30x30_n10": {**_plan_case(30, 10, args.repeats, args.full_naive, rng), "goal_s": 5.0},
    }
    result["path_12x12_60pings"] = {**_path_case(12, 4, 1.5, args.repeats, rng), "goal_s": 0.5}
    result["path_30x30_60pings"] = {**_path_case(30, 6, 2.5, args.repeats, rng), "goal_s": 10.0}
    result["path_12x12_default"] = _path_case(12, 8, 2.0, args.repeats, rng)
    start, pts = rng.uniform(0, 100, 2), rng.uniform(0, 100, (12, 2))
    tsp_time, order = _timed(lambda: open_tsp(start, pts), args.repeats)
    t0 = time.perf_counter()
    naive_len = naive_held_karp(start, pts)
    naive_time = time.perf_counter() - t0
    result["open_tsp_12"] = {"open_tsp_s": tsp_time, "naive_held_karp_s": naive_time,
                             "speedup": naive_time / tsp_time,
                             "length_m": path_length(start, pts, order), "naive_length_m": naive_len}
    return result
