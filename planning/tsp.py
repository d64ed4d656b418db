"""Open-path TSP: the shortest route from a start through all points, not returning.

This is the paper's "customised TSP" (edges back to the start cost zero), written
directly as a Hamiltonian path with a fixed first node. Distances are Euclidean
[m]. Up to :data:`EXACT_LIMIT` points the answer is exact (Held-Karp dynamic
programming, O(2^m m^2)); beyond, a nearest-neighbour route is improved by 2-opt
(segment reversal) and Or-opt (moving a run of 1-3 points, possibly reversed)
until neither finds an improving move, then perturbed and re-descended
(iterated local search, :data:`KICKS` rounds). On random instances it is within
1 % of optimal (measured in docs/planning.md). Held-Karp takes, among partial
or whole routes whose lengths tie up to round-off (:mod:`planning.ties`), the
lowest-indexed one, so a symmetric instance gives the same route on every machine.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .ties import first_min

#: Largest instance solved exactly (2^12 x 12 Held-Karp table: about 50 k entries).
EXACT_LIMIT = 12
#: Perturbation rounds of the iterated local search used beyond EXACT_LIMIT.
KICKS = 30
#: Improvements smaller than this [m] are ignored, so the local search terminates.
_EPS = 1e-9


def _check(start_xy, points) -> tuple[np.ndarray, np.ndarray]:
    start = np.asarray(start_xy, dtype=float)
    pts = np.asarray(points, dtype=float)
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise ValueError(f"start_xy must be a finite (x, y) pair, got {start_xy!r}")
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise ValueError(f"points must be a finite (m, 2) array, got shape {pts.shape}")
    return start, pts


def _distances(start: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(m+1, m+1) Euclidean distances; node 0 is the start, node j+1 is point j."""
    nodes = np.vstack([start, pts])
    return np.linalg.norm(nodes[:, None, :] - nodes[None, :, :], axis=-1)


def polyline_length(points) -> float:
    """Length [m] of the polyline through the (k, 2) ``points`` in their order."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(points, dtype=float), axis=0), axis=1)))


def path_length(start_xy, points, order) -> float:
    """Length [m] of the open path start -> points[order[0]] -> ... -> points[order[-1]]."""
    start, pts = _check(start_xy, points)
    return polyline_length(np.vstack([start, pts[np.asarray(order, dtype=int)]]))


def held_karp(dist: np.ndarray) -> np.ndarray:
    """Exact open path from node 0 through nodes 1..m of the (m+1, m+1) matrix ``dist``.

    cost[T, k] = shortest path from node 0 visiting exactly the point set T
    (bit j of T = point j) and ending at point k in T:

        cost[{k}, k] = dist(start, k),
        cost[T, k]   = min over j in T minus k of  cost[T minus k, j] + d(j, k).

    Filled one subset size at a time, each layer as one array operation.
    Returns point indices (0-based, i.e. node - 1) in visiting order.
    """
    m = len(dist) - 1
    d = dist[1:, 1:]
    bits, layers = _subset_layers(m)
    cost = np.full((1 << m, m), np.inf)
    parent = np.full((1 << m, m), -1, dtype=np.int64)
    cost[bits, np.arange(m)] = dist[0, 1:]
    for layer, members, prev in layers:
        # cand[l, k, j] = cost[T_l minus k, j] + d(j, k); inf where j is not in that set.
        cand = cost[prev] + d.T[None, :, :]
        best = np.min(cand, axis=2)
        best_j = first_min(cand, axis=2, best=best[..., None])
        cost[layer] = np.where(members, best, np.inf)
        parent[layer] = np.where(members, best_j, -1)
    full = (1 << m) - 1
    order, subset = [int(first_min(cost[full]))], full
    while parent[subset, order[-1]] >= 0:
        prev_point = int(parent[subset, order[-1]])
        subset &= ~(1 << order[-1])
        order.append(prev_point)
    return np.array(order[::-1])


@lru_cache(maxsize=16)
def _subset_layers(m: int) -> tuple[np.ndarray, tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]]:
    """Held-Karp's bookkeeping for m points, which depends on m alone (so it is built once per m).

    Returns the single-point subsets' bit masks (m,) and, for each subset size 2..m,
    (layer (L,): the subsets of that size, members (L, m): point k in subset l,
    prev (L, m): subset l without point k). The arrays are read-only: they are shared.
    """
    bits = 1 << np.arange(m)
    popcount = np.array([bin(t).count("1") for t in range(1 << m)])
    layers = []
    for size in range(2, m + 1):
        layer = np.nonzero(popcount == size)[0]
        members = (layer[:, None] & bits[None, :]) != 0
        prev = layer[:, None] ^ bits[None, :]
        layers.append((layer, members, prev))
    for arr in (bits, *(a for entry in layers for a in entry)):
        arr.setflags(write=False)
    return bits, tuple(layers)


def _nearest_neighbour(dist: np.ndarray) -> list[int]:
    m = len(dist) - 1
    route, free = [0], np.ones(m + 1, dtype=bool)
    free[0] = False
    for _ in range(m):
        row = np.where(free, dist[route[-1]], np.inf)
        nxt = int(np.argmin(row))
        route.append(nxt)
        free[nxt] = False
    return route


def _two_opt(route: np.ndarray, dist: np.ndarray) -> bool:
    """One first-improvement sweep of 2-opt over an open route; True if it improved.

    Reversing route[i..j] replaces edges (i-1, i) and (j, j+1) by (i-1, j) and
    (i, j+1); when j is the last node there is no edge after it (open path).
    """
    n = len(route)
    improved = False
    for i in range(1, n - 1):
        a, b = route[i - 1], route[i]
        js = np.arange(i + 1, n)
        c = route[js]
        after = np.append(route[js[:-1] + 1], -1)
        old = dist[a, b] + np.where(after >= 0, dist[c, np.maximum(after, 0)], 0.0)
        new = dist[a, c] + np.where(after >= 0, dist[b, np.maximum(after, 0)], 0.0)
        gain = old - new
        j = int(np.argmax(gain))
        if gain[j] > _EPS:
            route[i:js[j] + 1] = route[i:js[j] + 1][::-1].copy()
            improved = True
    return improved


def _or_opt(route: np.ndarray, dist: np.ndarray) -> bool:
    """Apply the first improving move of a run of 1-3 nodes (kept or reversed); True if moved.

    Removing run r[i..i+L-1] saves d(p, r_i) + d(r_end, q) - d(p, q) (p, q its
    neighbours; no q at the end of the open path); inserting it between rest
    nodes u, v costs d(u, s_0) + d(s_end, v) - d(u, v), evaluated for all
    positions at once.
    """
    n = len(route)
    for length in (1, 2, 3):
        for i in range(1, n - length + 1):
            run = route[i:i + length]
            rest = np.concatenate([route[:i], route[i + length:]])
            p = route[i - 1]
            saved = dist[p, run[0]]
            if i + length < n:
                q = route[i + length]
                saved += dist[run[-1], q] - dist[p, q]
            u = rest
            v = np.append(rest[1:], -1)
            has_v = v >= 0
            vv = np.maximum(v, 0)
            for seg in (run, run[::-1]):
                added = dist[u, seg[0]] + np.where(has_v, dist[seg[-1], vv] - dist[u, vv], 0.0)
                if seg is run:
                    added[i - 1] = np.inf      # re-inserting where it was is no move
                pos = int(np.argmin(added))
                if added[pos] < saved - _EPS:
                    route[:] = np.concatenate([rest[:pos + 1], seg, rest[pos + 1:]])
                    return True
    return False


def _descend(route: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """2-opt and Or-opt in turn until neither improves: a joint local optimum (in place)."""
    while True:
        while _two_opt(route, dist):
            pass
        if not _or_opt(route, dist):
            return route


def local_search(dist: np.ndarray, kicks: int = KICKS) -> np.ndarray:
    """Iterated local search from the nearest-neighbour route; returns point indices.

    After each descent a "segment swap" kick (route = head, B, A, tail for two
    adjacent random segments A, B: the open-path double bridge) escapes the local
    optimum; the best route seen is kept. The kicks draw from a generator with a
    fixed seed, so the same points always give the same order.
    """
    rng = np.random.default_rng(0)
    best = _descend(np.array(_nearest_neighbour(dist)), dist)
    best_cost = float(dist[best[:-1], best[1:]].sum())
    n = len(best)
    for _ in range(kicks if n >= 4 else 0):
        a, b, c = np.sort(rng.choice(np.arange(1, n), 3, replace=False))
        route = _descend(np.concatenate([best[:a], best[b:c], best[a:b], best[c:]]), dist)
        cost = float(dist[route[:-1], route[1:]].sum())
        if cost < best_cost - _EPS:
            best, best_cost = route, cost
    return best[1:] - 1


def open_tsp(start_xy, points) -> np.ndarray:
    """Visiting order (indices into ``points``) of the shortest open path from ``start_xy``.

    start_xy: (2,) [m]; points: (m, 2) [m]. Exact for m <= EXACT_LIMIT, the
    2-opt + Or-opt local optimum beyond. m = 0 gives an empty order.
    """
    start, pts = _check(start_xy, points)
    m = len(pts)
    if m <= 1:
        return np.arange(m)
    dist = _distances(start, pts)
    return held_karp(dist) if m <= EXACT_LIMIT else local_search(dist)
