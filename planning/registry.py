"""Planners by name, so the mission loop (and its config) can swap them with one string."""

from __future__ import annotations

from collections.abc import Callable

from .grid import CandidateGrid
from .informative import InformativePlanner
from .informative_path import InformativePathPlanner
from .lawnmower import LawnmowerPlanner
from .monte_carlo import RandomPlanner
from .protocol import Planner


def _grid(name: str, grid, bounds, mask, shape, layout: str, margin: float) -> CandidateGrid:
    """The given ``grid``, or one built from bounds/mask/shape/layout/margin (not both)."""
    if grid is None:
        if bounds is None:
            raise ValueError(f"{name} planner needs bounds (or a grid)")
        return CandidateGrid(bounds, shape=shape, mask=mask, layout=layout, margin=margin)
    if bounds is not None or mask is not None:
        raise ValueError(f"{name} planner takes a grid or bounds/mask, not both")
    return grid


def _informative(*, bounds=None, mask=None, shape=(12, 12), grid=None, layout="centres", margin=0.0,
                 n_waypoints=10, **kw) -> InformativePlanner:
    grid = _grid("informative", grid, bounds, mask, shape, layout, margin)
    return InformativePlanner(n_waypoints, grid=grid, **kw)


def _informative_path(*, ping_spacing, bounds=None, mask=None, shape=(12, 12), grid=None, layout="edge",
                      margin=0.0, **kw) -> InformativePathPlanner:
    grid = _grid("informative-path", grid, bounds, mask, shape, layout, margin)
    return InformativePathPlanner(grid, ping_spacing, **kw)


def _lawnmower(level: str) -> Callable[..., LawnmowerPlanner]:
    def build(*, bounds, mask=None, **kw) -> LawnmowerPlanner:
        return LawnmowerPlanner.preset(level, bounds, mask, **kw)
    return build


def _random(*, rng, bounds, mask=None, n_waypoints=10, **kw) -> RandomPlanner:
    return RandomPlanner(n_waypoints, rng, bounds=bounds, mask=mask, **kw)


PLANNERS: dict[str, Callable[..., Planner]] = {
    "informative": _informative,
    "informative-path": _informative_path,
    "lawnmower-high": _lawnmower("high"),
    "lawnmower-low": _lawnmower("low"),
    "random": _random,
}


def make_planner(name: str, **kw) -> Planner:
    """Build the planner called ``name`` from keyword arguments.

    Every planner takes ``bounds`` (xmin, xmax, ymin, ymax) [m] and ``mask``
    (array, callable or None). Further keywords by name:

    * "informative": ``n_waypoints`` (10), ``shape`` (12, 12), ``layout`` ("centres", the
      paper's; "edge" reaches the shore) and ``margin`` [m], or a ready ``grid``;
      ``noise_var``, ``default_noise_ratio``;
    * "informative-path": ``ping_spacing`` [m] (required), ``shape``, ``layout`` ("edge"),
      ``margin`` [m] or a ready ``grid``; ``n_legs`` (8), ``max_leg`` [grid spacings] (2),
      ``noise_var``, ``default_noise_ratio``, ``resolution`` [m];
    * "lawnmower-high" / "lawnmower-low": ``heading`` [rad], ``speed`` [m/s],
      ``ping_rate`` [Hz], ``resolution``, ``margin`` [m];
    * "random": ``rng`` (required Generator), ``n_waypoints`` (10), ``order``.
    """
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; choose one of {sorted(PLANNERS)}")
    return PLANNERS[name](**kw)
