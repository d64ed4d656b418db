"""Land and the shoreline as a geofence: reachable water, and routes that do not cross land.

Water is where ``Bathymetry.in_water`` holds (bilinear stencil all water), at the
truth grid's nodes. The boat may only be sent to water connected to its start
(8-neighbour connectivity), so a planner never picks a cell in a pond it cannot
reach. A straight leg that would cross land is replaced by the shortest
8-connected water path between its ends (Dijkstra on the node graph), then
shortened by string-pulling: from each kept point, jump to the farthest later
point still in straight-line sight over water.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import label
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from asvsim.world.bathymetry import Bathymetry


class Geofence:
    """Reachable water of ``bathymetry`` from ``start_xy`` [m]; routes legs around land."""

    def __init__(self, bathymetry: Bathymetry, start_xy):
        self.bathymetry = bathymetry
        gx, gy = np.meshgrid(bathymetry.x, bathymetry.y)
        wet = bathymetry.in_water(gx, gy)
        labels, _ = label(wet, structure=np.ones((3, 3), dtype=int))
        start = np.asarray(start_xy, dtype=float)
        node = self._nearest_wet_node(start, wet)
        self._reachable = labels == labels[node]
        self._node_xy = np.column_stack([gx.ravel(), gy.ravel()])
        self._graph = None
        # Straight-line sight is tested at a quarter of the finer grid spacing.
        self._step = 0.25 * min(bathymetry.dx, bathymetry.dy)

    def _nearest_wet_node(self, p: np.ndarray, wet: np.ndarray) -> tuple[int, int]:
        b = self.bathymetry
        d2 = (b.x[None, :] - p[0]) ** 2 + (b.y[:, None] - p[1]) ** 2
        d2 = np.where(wet, d2, np.inf)
        if not np.isfinite(d2).any():
            raise ValueError(f"{b.name}: no water node")
        return tuple(int(v) for v in np.unravel_index(int(np.argmin(d2)), d2.shape))

    @property
    def reachable(self) -> np.ndarray:
        """(ny, nx) bool, read-only: the truth grid's water nodes connected to the start."""
        view = self._reachable.view()
        view.setflags(write=False)
        return view

    def contains(self, x, y) -> np.ndarray:
        """True where (x, y) is water connected to the start (the planners' feasibility mask)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        b = self.bathymetry
        i = np.clip(np.rint((x - b.x[0]) / b.dx).astype(int), 0, b.x.size - 1)
        j = np.clip(np.rint((y - b.y[0]) / b.dy).astype(int), 0, b.y.size - 1)
        return b.in_water(x, y) & self._reachable[j, i]

    def clear(self, a, b) -> bool:
        """True if the straight segment a -> b stays over water all along."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(2, int(np.ceil(np.hypot(*(b - a)) / self._step)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts = a + t * (b - a)
        return bool(np.all(self.bathymetry.in_water(pts[:, 0], pts[:, 1])))

    def route(self, start_xy, waypoints) -> np.ndarray:
        """Polyline (k, 2) [m] visiting ``waypoints`` in order from ``start_xy`` without crossing land.

        Legs already clear are kept as they are; blocked legs get detours. The
        result ends at each waypoint in turn and does not repeat ``start_xy``.
        A waypoint outside the reachable water is a ValueError.
        """
        legs = self.route_legs(start_xy, waypoints)
        return np.vstack(legs) if legs else np.empty((0, 2))

    def route_legs(self, start_xy, waypoints) -> list[np.ndarray]:
        """``route`` leg by leg: for each waypoint, the points (k_i, 2) [m] flown to reach it
        from the previous one (or ``start_xy``), detour vertices first, the waypoint last."""
        legs: list[np.ndarray] = []
        here = np.asarray(start_xy, dtype=float)
        for wp in np.asarray(waypoints, dtype=float).reshape(-1, 2):
            if not bool(self.contains(wp[0], wp[1])):
                raise ValueError(f"waypoint {wp.tolist()} is not water reachable from the start")
            leg = [wp] if self.clear(here, wp) else self._detour(here, wp)
            legs.append(np.array(leg, dtype=float).reshape(-1, 2))
            here = wp
        return legs

    def _build_graph(self):
        b = self.bathymetry
        ny, nx = b.depth.shape
        idx = np.arange(nx * ny).reshape(ny, nx)
        rows, cols, weights = [], [], []
        for dj, di in ((0, 1), (1, 0), (1, 1), (1, -1)):
            i0, i1 = max(0, -di), nx - max(0, di)
            src = (slice(0, ny - dj), slice(i0, i1))
            dst = (slice(dj, ny), slice(i0 + di, i1 + di))
            both = self._reachable[src] & self._reachable[dst]
            rows.append(idx[src][both])
            cols.append(idx[dst][both])
            weights.append(np.full(int(both.sum()), np.hypot(dj * b.dy, di * b.dx)))
        r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
        self._graph = coo_matrix((np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                                 shape=(nx * ny, nx * ny)).tocsr()

    def _detour(self, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
        if self._graph is None:
            self._build_graph()
        nx = self.bathymetry.x.size
        ja, ia = self._nearest_wet_node(a, self._reachable)
        jb, ib = self._nearest_wet_node(b, self._reachable)
        src, dst = ja * nx + ia, jb * nx + ib
        _, pred = dijkstra(self._graph, indices=src, return_predecessors=True)
        chain = [dst]
        while chain[-1] != src:
            chain.append(int(pred[chain[-1]]))
        path = [a] + [self._node_xy[k] for k in reversed(chain)] + [b]
        kept, i = [], 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not self.clear(path[i], path[j]):
                j -= 1
            kept.append(path[j])
            i = j
        return kept
