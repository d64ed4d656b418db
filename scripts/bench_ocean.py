"""The ocean worlds' statistics and costs: ``python scripts/bench.py ocean [options]``.

For ``ocean`` and ``ocean:SEED`` over ``--seeds`` (default 0..9), reported per world:
- land fraction, grey mean and std over the water, the start;
- an SE-ARD GP fitted by LOO-CV (L-BFGS) to ``--fit-points`` random water pixels
  (mean removed, start sf2 = their variance, l = 10 px, sn2 = 1): its log
  hyperparameters, to compare with the paper's fitted log l = (3.4, 3.2),
  log sf2 = 6.8, log sn2 = -4.6;
and once, for ``ocean``: the time of ``load_world("ocean")`` (median of
``--repeats``), the full-grid world (``eval_max_nodes`` = nx ny: stride, water
nodes, bytes of its node array), and the per-sample cost of scoring an SOGP with
a full BV set (capacity 100) on that full grid with ``MapScorer`` (steady state:
one BV changed per sample; and a re-estimation, which rebuilds K and G).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from asvsim.mission.scoring import MapScorer
from asvsim.world.catalogue import load_world
from learning import SparseOnlineGP, SquaredExponentialARD, fit_hyperparameters


def _fit(depth: np.ndarray, n: int, seed: int) -> dict:
    j, i = np.nonzero(np.isfinite(depth))
    pick = np.random.default_rng(seed).choice(j.size, n, replace=False)
    X = np.column_stack([i[pick], j[pick]]).astype(float)   # 1 px = 1 m, origin at pixel (0, 0)
    y = depth[j[pick], i[pick]]
    y = y - y.mean()
    kernel, noise_var, _ = fit_hyperparameters(X, y, SquaredExponentialARD(y.var(), [10.0, 10.0]), 1.0)
    return {"log_lx": float(np.log(kernel.lengthscales[0])), "log_ly": float(np.log(kernel.lengthscales[1])),
            "log_sf2": float(np.log(kernel.signal_var)), "log_sn2": float(np.log(noise_var))}


def _world_row(spec: str, fit_points: int) -> dict:
    w = load_world(spec)
    d = w.bathymetry.depth
    water = d[np.isfinite(d)]
    return {"world": spec, "land_fraction": float(np.isnan(d).mean()), "mean": float(water.mean()),
            "std": float(water.std()), "start": w.default_start.tolist(), **_fit(d, fit_points, 0)}


def _scoring_cost(world, repeats: int) -> dict:
    """Seconds per MapScorer.score on the full grid: steady state and after a kernel change."""
    rng = np.random.default_rng(0)
    pts = world.eval_grid.points
    truth = world.eval_grid.values(world.bathymetry)
    pick = rng.choice(len(pts), 400, replace=False)
    gp = world.gp_defaults
    sogp = SparseOnlineGP(SquaredExponentialARD(900.0, (30.0, 25.0)), gp.noise_var, capacity=100)
    sogp.update_batch(pts[pick], truth[pick])
    scorer = MapScorer(pts)
    scorer.set_truth(truth)
    t0 = time.perf_counter()
    scorer.score(sogp)
    rebuild = time.perf_counter() - t0
    steady = []
    for k in rng.choice(len(pts), repeats, replace=False):
        sogp.update(pts[k], truth[k])
        t0 = time.perf_counter()
        scorer.score(sogp)
        steady.append(time.perf_counter() - t0)
    return {"n_bv": sogp.n_bv, "score_rebuild_s": rebuild, "score_steady_median_s": float(np.median(steady)),
            "scorer_K_bytes": int(len(pts) * sogp.n_bv * 8)}


def run(argv: list[str]) -> dict:
    parser = argparse.ArgumentParser(prog="bench.py ocean", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="*", default=list(range(10)), help="ocean:SEED worlds (0..9)")
    parser.add_argument("--fit-points", type=int, default=400, help="water pixels per LOO-CV fit (400)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats of each timed call (5)")
    args = parser.parse_args(argv)

    specs = ["ocean"] + [f"ocean:{s}" for s in args.seeds]
    rows = [_world_row(spec, args.fit_points) for spec in specs]
    load_times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        load_world("ocean")
        load_times.append(time.perf_counter() - t0)
    b = load_world("ocean").bathymetry
    t0 = time.perf_counter()
    full = load_world("ocean", eval_max_nodes=b.depth.size)
    full_load = time.perf_counter() - t0
    return {
        "worlds": rows,
        "load_world_ocean_median_s": float(np.median(load_times)),
        "full_grid": {"load_s": full_load, "stride": full.eval_grid.stride,
                      "water_nodes": int(full.eval_grid.points.shape[0]),
                      "points_bytes": int(full.eval_grid.points.nbytes),
                      **_scoring_cost(full, 50)},
    }
