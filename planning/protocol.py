"""The interfaces planners and models meet at (structural typing: no base classes needed).

Exhaustion semantics, shared by every planner:

* ``plan(model, start_xy)`` returns an (n, 2) float array of waypoints [m, ENU]
  in visiting order, starting from ``start_xy``.
* ``exhausted`` is True once a planner has nothing further to offer. Adaptive
  planners (informative, random) never exhaust: the mission decides when to
  stop (sample budget). The lawnmower plans its whole sweep on the first call
  and is exhausted from then on; a call on an exhausted planner returns an
  empty (0, 2) array, and ``reset()`` re-arms it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class CovarianceModel(Protocol):
    """Anything with a latent posterior covariance over query points, such as the SOGP.

    An optional attribute ``noise_var`` (measurement noise variance) is used by
    the informative planner when present.
    """

    def predict_cov(self, X: np.ndarray) -> np.ndarray:
        """(m, m) posterior covariance of f at the (m, 2) points ``X`` [m]."""
        ...


@runtime_checkable
class Planner(Protocol):
    """A waypoint planner the mission loop can swap by name (see :func:`make_planner`)."""

    @property
    def exhausted(self) -> bool:
        """True when further calls to :meth:`plan` would return no waypoints."""
        ...

    def plan(self, model, start_xy) -> np.ndarray:
        """(n, 2) ordered waypoints [m]; ``model`` may be ignored by non-adaptive planners."""
        ...

    def reset(self) -> None:
        """Re-arm an exhausted planner (the lawnmower starts its sweep over); a no-op for the others."""
        ...
