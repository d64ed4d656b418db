"""The Monte Carlo baseline: waypoints drawn uniformly over the feasible area."""

from __future__ import annotations

import numpy as np

from ._checks import positive_int
from .area import Area, MaskLike, check_point
from .tsp import open_tsp


class RandomPlanner:
    """``n_waypoints`` points uniform over the feasible area, drawn from ``rng``.

    rng: a ``numpy.random.Generator`` owned by this planner (e.g.
        ``asvsim.core.rng.stream(seed, "planning.random")``), so runs are reproducible.
    bounds/mask: the feasible area (see :mod:`planning.area`).
    order: if True, the points are visited in open-TSP order from the start, so
        the baseline differs from the informative planner only in *where* it
        samples, not in how it routes; if False, in the order drawn.
    max_draws: rejection-sampling budget per plan, as a multiple of n_waypoints;
        exceeding it means the feasible area is a vanishing part of the box.

    Uniform sampling is by rejection from the box, which is exact: accepted
    points are uniform over the feasible set whatever its shape. Never exhausted.
    """

    def __init__(self, n_waypoints: int, rng: np.random.Generator, *, bounds, mask: MaskLike = None,
                 order: bool = True, max_draws: int = 10_000):
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.n_waypoints = positive_int(n_waypoints, "n_waypoints")
        self.rng = rng
        self.area = Area(bounds, mask)
        self.order = bool(order)
        self.max_draws = positive_int(max_draws, "max_draws")

    @property
    def exhausted(self) -> bool:
        """Always False: a random planner can always draw more points."""
        return False

    def reset(self) -> None:
        """Nothing to re-arm: a random planner keeps no route between plans."""

    def sample(self) -> np.ndarray:
        """(n, 2) feasible points [m], uniform over the area, in the order drawn."""
        xmin, xmax, ymin, ymax = self.area.bounds
        accepted, drawn = [], 0
        budget = self.max_draws * self.n_waypoints
        while sum(len(a) for a in accepted) < self.n_waypoints:
            if drawn >= budget:
                raise ValueError(f"fewer than {self.n_waypoints} feasible points in {budget} uniform "
                                 f"draws over {self.area.bounds}: is the mask almost empty?")
            batch = 4 * self.n_waypoints
            pts = np.column_stack([self.rng.uniform(xmin, xmax, batch), self.rng.uniform(ymin, ymax, batch)])
            drawn += batch
            accepted.append(pts[self.area.contains(pts[:, 0], pts[:, 1])])
        return np.vstack(accepted)[: self.n_waypoints]

    def plan(self, model, start_xy) -> np.ndarray:
        """(n, 2) random feasible waypoints [m] from ``start_xy``; ``model`` is ignored."""
        start = check_point("start_xy", start_xy, self.area)
        pts = self.sample()
        return pts[open_tsp(start, pts)] if self.order else pts
