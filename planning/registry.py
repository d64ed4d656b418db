"""Planners by name, so the mission loop (and its config) can swap them with one string."""

from __future__ import annotations

from typing import Callable

from .grid import CandidateGrid
from .informative import InformativePlanner
from .lawnmower import LawnmowerPlanner
from .monte_carlo import RandomPlanner
from .protocol import Planner


def _informative(*, bounds=None, mask=None, shape=(12, 12), grid=None, n_waypoints=10,
                 **kw) -> InformativePlanner:
    if grid is None:
        if bounds is None:
            raise ValueError("informative planner needs bounds (or a grid)")
        grid = CandidateGrid(bounds, shape=shape, mask=mask)
    elif bounds is not None or mask is not None:
        raise ValueError("informative planner takes a grid or bounds/mask, not both")
    return InformativePlanner(n_waypoints, grid=grid, **kw)


def _lawnmower(level: str) -> Callable[..., LawnmowerPlanner]:
    def build(*, bounds, mask=None, **kw) -> LawnmowerPlanner:
        return LawnmowerPlanner.preset(level, bounds, mask, **kw)
    return build


def _random(*, rng, bounds, mask=None, n_waypoints=10, **kw) -> RandomPlanner:
    return RandomPlanner(n_waypoints, rng, bounds=bounds, mask=mask, **kw)


PLANNERS: dict[str, Callable[..., Planner]] = {
    "informative": _informative,
    "lawnmower-high": _lawnmower("high"),
    "lawnmower-low": _lawnmower("low"),
    "random": _random,
}


def make_planner(name: str, **kw) -> Planner:
    """Build the planner called ``name`` from keyword arguments.

    Every planner takes ``bounds`` (xmin, xmax, ymin, ymax) [m] and ``mask``
    (array, callable or None). Further keywords by name:

    * "informative": ``n_waypoints`` (10), ``shape`` (12, 12) or a ready ``grid``,
      ``noise_var``, ``default_noise_ratio``;
    * "lawnmower-high" / "lawnmower-low": ``heading`` [rad], ``speed`` [m/s],
      ``ping_rate`` [Hz], ``resolution``, ``margin`` [m];
    * "random": ``rng`` (required Generator), ``n_waypoints`` (10), ``order``.
    """
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; choose one of {sorted(PLANNERS)}")
    return PLANNERS[name](**kw)
