"""Straight route legs between candidates: where they ping, which support node each ping
informs, and whether they stay over water.

A leg from a to b [m, local ENU] pings every ``ping_spacing`` metres of travel, at
distances ping_spacing, 2 ping_spacing, ... <= |b - a| from a (the ping at a belongs
to the leg before). Each ping is attributed to its nearest *support node* (the
candidate points), so a leg is a weighted set of nodes: node q with c_q pings. The
objective (planning.route_dp) sees a node pinged c times as one measurement with
noise variance noise_var / c, which is exact for c pings at q itself; the
approximation is the move of each ping to its node, at most half a candidate
spacing (docs/planning.md, "The objective").

A leg is feasible when every point along it, every ``resolution`` metres and at both
ends, lies in the area (the water mask): planning never imports the testbed's
geofence, so a leg across land is simply not offered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import finite
from .area import Area


@dataclass(frozen=True)
class Legs:
    """A batch of E legs.

    src: (E,) index of the leg's first node (-1: the route's start, not a node).
    dst: (E,) index of its last node.
    nodes: (E, m) support nodes it pings (padded with node 0 where ``counts`` is 0).
    counts: (E, m) pings attributed to each of those nodes (float; 0 = padding).
    pings: (E,) pings along the leg (the row sums of ``counts``).
    length: (E,) leg length [m].
    """

    src: np.ndarray
    dst: np.ndarray
    nodes: np.ndarray
    counts: np.ndarray
    pings: np.ndarray
    length: np.ndarray

    def __len__(self) -> int:
        return len(self.dst)

    def subset(self, keep: np.ndarray) -> Legs:
        """The legs where the (E,) bool ``keep`` is True, in the same order."""
        return Legs(src=self.src[keep], dst=self.dst[keep], nodes=self.nodes[keep], counts=self.counts[keep],
                    pings=self.pings[keep], length=self.length[keep])


class LegBuilder:
    """Builds :class:`Legs` over the support nodes ``points`` (k, 2) [m] inside ``area``.

    ping_spacing: metres travelled between two pings (> 0): speed / ping rate on the
        boat, the platform's step on the kinematic one.
    resolution: step [m] of the feasibility test along a leg (> 0).
    """

    def __init__(self, points, area: Area, ping_spacing: float, resolution: float):
        self.points = np.asarray(points, dtype=float)
        self.area = area
        self.ping_spacing = finite(ping_spacing, "ping_spacing", gt=0, unit="m")
        self.resolution = finite(resolution, "resolution", gt=0, unit="m")
        # Imported here, so that importing planning stays light.
        from scipy.spatial import cKDTree
        self._tree = cKDTree(self.points)

    def ping_counts(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For the legs a -> b ((E, 2) each [m]): the pings per leg (E,) and their positions (P, 2)
        [m], leg by leg, at ping_spacing, 2 ping_spacing, ... from each leg's start."""
        length = np.hypot(*(b - a).T)
        # 1e-9 relative: a leg exactly j spacings long still pings at its end.
        n = np.floor(length / self.ping_spacing * (1 + 1e-9)).astype(int)
        leg = np.repeat(np.arange(len(n)), n)
        j = np.arange(len(leg)) - np.repeat(np.cumsum(n) - n, n) + 1      # 1..n within each leg
        frac = j * self.ping_spacing / np.where(length > 0, length, 1.0)[leg]
        return n, a[leg] + frac[:, None] * (b - a)[leg]

    def feasible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(E,) whether the straight legs a -> b ((E, 2) each) stay inside the area, tested at
        both ends and at least every ``resolution`` m (the longest leg sets the count)."""
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        longest = float(np.max(np.hypot(*(b - a).T)))
        t = np.linspace(0.0, 1.0, max(1, int(np.ceil(longest / self.resolution))) + 1)
        pts = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
        return np.all(self.area.contains(pts[..., 0], pts[..., 1]), axis=1)

    def build(self, starts: np.ndarray, src: np.ndarray, dst: np.ndarray) -> Legs:
        """The legs from ``starts`` (E, 2) [m] (whose node indices are ``src``, -1 for a free
        start) to the nodes ``dst`` (E,), with their pings attributed to support nodes."""
        starts = np.asarray(starts, dtype=float).reshape(-1, 2)
        dst = np.asarray(dst, dtype=int)
        n, pings = self.ping_counts(starts, self.points[dst])
        node = self._tree.query(pings)[1] if len(pings) else np.empty(0, dtype=int)
        leg = np.repeat(np.arange(len(dst)), n)
        # Distinct (leg, node) pairs with their ping counts, in leg order then node order.
        pairs, count = np.unique(leg * len(self.points) + node, return_counts=True)
        pair_leg, pair_node = np.divmod(pairs, len(self.points))
        per_leg = np.bincount(pair_leg, minlength=len(dst))
        slot = np.arange(len(pairs)) - np.repeat(np.cumsum(per_leg) - per_leg, per_leg)
        nodes = np.zeros((len(dst), max(1, int(per_leg.max(initial=0)))), dtype=int)
        counts = np.zeros(nodes.shape)
        nodes[pair_leg, slot] = pair_node
        counts[pair_leg, slot] = count
        length = np.hypot(*(self.points[dst] - starts).T) if len(dst) else np.empty(0)
        return Legs(src=np.asarray(src, dtype=int), dst=np.asarray(dst, dtype=int), nodes=nodes,
                    counts=counts, pings=counts.sum(axis=1), length=length)

    def from_point(self, start: np.ndarray, max_length: float = np.inf, check: bool = True) -> Legs:
        """Legs from the free point ``start`` [m] to every node within ``max_length`` [m]:
        the feasible ones, or all of them if not ``check``."""
        dist = np.hypot(*(self.points - start).T)
        dst = np.nonzero((dist <= max_length) & (dist > 0))[0]
        starts = np.tile(start, (len(dst), 1))
        keep = self.feasible(starts, self.points[dst]) if check else np.ones(len(dst), dtype=bool)
        return self.build(starts[keep], np.full(int(keep.sum()), -1), dst[keep])

    def between_nodes(self, max_length: float) -> Legs:
        """Feasible legs between distinct nodes at most ``max_length`` [m] apart, ordered by
        (dst, src)."""
        pairs = self._tree.query_pairs(max_length, output_type="ndarray")
        both = np.vstack([pairs, pairs[:, ::-1]]) if len(pairs) else np.empty((0, 2), dtype=int)
        both = both[np.lexsort((both[:, 0], both[:, 1]))]
        both = both[self.feasible(self.points[both[:, 0]], self.points[both[:, 1]])]
        return self.build(self.points[both[:, 0]], both[:, 0], both[:, 1])
