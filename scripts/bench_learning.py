"""Benchmark of the learning package: ``python scripts/bench.py learning [options]``.

A synthetic survey like the paper's lake trial (pings at 1 Hz along a lawnmower
track, lines 20 m apart, at 1.5 m/s over a 170 m x 165 m lake, depth up to ~19 m,
noise 0.3 m; hyperparameters sf2 = e^4, l = (31, 37) m, sn2 = e^-2) is fed to the
SOGP (capacity 100) ping by ping. The default 2000 pings cover the lake about
once and a half: along a track the BV set fills slowly (close pings are mostly
projected), and it is full for the last ~1000. Reported, each beside the exact GP
on the same pings:
- median SOGP update time once the BV set is full (goal < 100 us) vs an exact
  refit on all pings (what one more ping costs the exact GP); on the track most
  pings are projected, so the same is also timed on a stream of pings at random
  places on the lake, where most pings join and force a deletion (the worst case);
- prediction (mean, var) on a 50 x 50 grid, and predict_cov on the 12 x 12 planning grid;
- an L-BFGS LOO-CV fit on the 100 BV points (goal < 100 ms), and one LOO-CV
  evaluation (value and gradient) on the BV points vs on all pings (a whole fit
  on all pings takes as many evaluations again, tens of seconds).
BLAS runs single-threaded (scripts/bench.py pins it) unless OPENBLAS_NUM_THREADS
is set beforehand: small matrices gain nothing from threads, and on a shared
machine oversubscribed BLAS threads make them many times slower.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from learning import ExactGP, SparseOnlineGP, SquaredExponentialARD, fit_hyperparameters, loo_log_likelihood

LAKE = (170.0, 165.0)  # east, north extent [m]


def _depth(X: np.ndarray) -> np.ndarray:
    """A smooth lake-like depth field [m, positive down]: three shallows left, a deep right."""
    x, y = X[:, 0] / LAKE[0], X[:, 1] / LAKE[1]
    deep = 14.0 * np.exp(-((x - 0.75) ** 2 + (y - 0.5) ** 2) / 0.05)
    shallows = sum(4.0 * np.exp(-((x - 0.2) ** 2 + (y - cy) ** 2) / 0.01) for cy in (0.2, 0.5, 0.8))
    return 5.0 + deep - shallows + 1.5 * np.sin(6 * x) * np.cos(5 * y)


def _track(n: int, speed: float = 1.5, spacing: float = 20.0) -> np.ndarray:
    """n ping positions, one per second, along a lawnmower over the lake (repeated if needed)."""
    lines = np.arange(spacing / 2, LAKE[1], spacing)
    waypoints = []
    for i, yl in enumerate(lines):
        xs = (0.0, LAKE[0]) if i % 2 == 0 else (LAKE[0], 0.0)
        waypoints += [(xs[0], yl), (xs[1], yl)]
    W = np.array(waypoints)
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    t = np.mod(np.arange(n) * speed, s[-1])
    return np.column_stack((np.interp(t, s, W[:, 0]), np.interp(t, s, W[:, 1])))


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _time_random_stream(kernel, noise_var, capacity, n, rng) -> tuple[np.ndarray, float]:
    """Update times [s] at capacity for n pings at uniform random places, and the fraction that joined."""
    X = rng.uniform((0.0, 0.0), LAKE, (n + 3 * capacity, 2))
    y = _depth(X) + rng.normal(0.0, 0.3, len(X))
    sogp = SparseOnlineGP(kernel, noise_var, capacity=capacity)
    sogp.update_batch(X[: 3 * capacity], y[: 3 * capacity])
    times, joined = [], 0
    for xi, yi in zip(X[3 * capacity :], y[3 * capacity :]):
        before = (sogp.n_bv, sogp.replacements)
        t0 = time.perf_counter()
        sogp.update(xi, yi)
        times.append(time.perf_counter() - t0)
        joined += before != (sogp.n_bv, sogp.replacements)
    return np.array(times), joined / n


def run(argv: list[str]) -> dict:
    parser = argparse.ArgumentParser(prog="bench.py learning", description=__doc__.splitlines()[0])
    parser.add_argument("--pings", type=int, default=2000, help="number of depth pings (default 2000)")
    parser.add_argument("--capacity", type=int, default=100, help="SOGP BV capacity (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    parser.add_argument("--repeats", type=int, default=7, help="repeats of each timed call (default 7)")
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    X = _track(args.pings)
    y = _depth(X) + rng.normal(0.0, 0.3, args.pings)
    kernel = SquaredExponentialARD(np.e**4, (31.0, 37.0))
    noise_var = np.exp(-2.0)

    sogp = SparseOnlineGP(kernel, noise_var, capacity=args.capacity)
    update_times, changed = [], []  # timed once the BV set has first filled
    for xi, yi in zip(X, y):
        full = sogp.n_bv == args.capacity or update_times
        before = (sogp.n_bv, sogp.replacements)
        t0 = time.perf_counter()
        sogp.update(xi, yi)
        if full:
            update_times.append(time.perf_counter() - t0)
            changed.append(before != (sogp.n_bv, sogp.replacements))
    if len(update_times) < 10:
        raise SystemExit(f"the BV set was full for only {len(update_times)} updates: use more --pings")
    update_times, changed = np.array(update_times), np.array(changed)
    random_times, random_joins = _time_random_stream(kernel, noise_var, args.capacity, args.pings, rng)
    exact = ExactGP(kernel, noise_var)
    exact_fit = _median_time(lambda: exact.fit(X, y), args.repeats)

    gx, gy = np.meshgrid(np.linspace(0, LAKE[0], 50), np.linspace(0, LAKE[1], 50))
    grid = np.column_stack((gx.ravel(), gy.ravel()))
    px, py = np.meshgrid(np.linspace(0, LAKE[0], 12), np.linspace(0, LAKE[1], 12))
    plan = np.column_stack((px.ravel(), py.ravel()))
    truth = _depth(grid)

    B, yB = sogp.bv_inputs, sogp.bv_targets
    _, _, info_bv = fit_hyperparameters(B, yB, kernel, noise_var)  # also warms scipy.optimize up
    loo_bv = _median_time(lambda: fit_hyperparameters(B, yB, kernel, noise_var), args.repeats)

    us, ms = 1e6, 1e3
    return {
        "config": {"pings": args.pings, "capacity": args.capacity, "seed": args.seed,
                   "repeats": args.repeats, "kernel": repr(kernel), "noise_var": noise_var,
                   "blas_threads_env": os.environ.get("OPENBLAS_NUM_THREADS", "default")},
        "sogp": {
            "n_bv": sogp.n_bv, "replacements": sogp.replacements,
            "updates_timed_at_capacity": int(update_times.size),
            "update_median_us": float(np.median(update_times)) * us,
            "update_p90_us": float(np.percentile(update_times, 90)) * us,
            "update_joining_median_us": float(np.median(update_times[changed])) * us if changed.any() else None,
            "updates_joining": int(changed.sum()),
            "update_random_stream_median_us": float(np.median(random_times)) * us,
            "update_random_stream_p90_us": float(np.percentile(random_times, 90)) * us,
            "update_random_stream_joining_fraction": random_joins,
            "predict_50x50_ms": _median_time(lambda: sogp.predict(grid), args.repeats) * ms,
            "predict_cov_12x12_ms": _median_time(lambda: sogp.predict_cov(plan), args.repeats) * ms,
            "loo_fit_on_bv_ms": loo_bv * ms, "loo_fit_on_bv_evals": info_bv["n_eval"],
            "loo_eval_on_bv_ms": _median_time(lambda: loo_log_likelihood(B, yB, kernel, noise_var),
                                              args.repeats) * ms,
            "map_rmse_m": float(np.sqrt(np.mean((sogp.predict(grid)[0] - truth) ** 2))),
        },
        "exact": {
            "n_train": args.pings,
            "refit_all_pings_ms": exact_fit * ms,
            "predict_50x50_ms": _median_time(lambda: exact.predict(grid), args.repeats) * ms,
            "predict_cov_12x12_ms": _median_time(lambda: exact.predict_cov(plan), args.repeats) * ms,
            "loo_eval_on_all_pings_ms": _median_time(lambda: loo_log_likelihood(X, y, kernel, noise_var),
                                                     max(1, args.repeats // 3)) * ms,
            "map_rmse_m": float(np.sqrt(np.mean((exact.predict(grid)[0] - truth) ** 2))),
        },
        "goals": {"update_median_us_below": 100.0, "loo_fit_on_bv_ms_below": 100.0},
    }
