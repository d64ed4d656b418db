"""Platforms the mission loop drives: the ideal kinematic robot and the full MuJoCo boat.

A platform follows a route (an (k, 2) polyline of ENU metres) and yields a
:class:`Ping` each time its sounder fires; the mission decides what to do with
it. Both expose the same small interface:

* ``position``: (2,) the position the mission believes [m] (exact, or the EKF's);
* ``time``: simulated seconds; ``distance_m``: true distance travelled [m];
* ``travel(route)``: a generator of pings until the route is done (the mission
  may stop iterating early: the platform is then wherever it got to);
* ``hold(seconds)``: park for that long without sampling (re-planning);
* ``close()``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from .worlds import World


@dataclass(frozen=True)
class Ping:
    """One sounder ping: time [s], estimated and true position [m, ENU], measured and true depth [m].

    ``measured`` is NaN on a dropout (no return).
    """

    time: float
    est_x: float
    est_y: float
    true_x: float
    true_y: float
    measured: float
    true_depth: float


class KinematicPlatform:
    """The paper's simulation: an ideal point robot moving in straight lines at ``speed`` [m/s].

    It pings once per ``step_m`` of travel along the route (spacing carried over
    from one route to the next), at its exact position, measuring the exact
    truth of the frame in force (``world.truth(pings so far)``). Time advances
    by distance / speed; it plans instantly, so ``hold`` does nothing: the
    result is independent of the machine's speed.
    """

    def __init__(self, world: World, start_xy, step_m: float, speed_mps: float):
        if not (math.isfinite(step_m) and step_m > 0):
            raise ValueError(f"kinematic step_m must be > 0, got {step_m!r}")
        if not (math.isfinite(speed_mps) and speed_mps > 0):
            raise ValueError(f"speed_mps must be > 0, got {speed_mps!r}")
        self.world = world
        self.step_m = float(step_m)
        self.speed_mps = float(speed_mps)
        self._xy = np.array(start_xy, dtype=float)
        self._since_ping = 0.0
        self.distance_m = 0.0
        self.time = 0.0
        self.pings = 0

    @property
    def position(self) -> np.ndarray:
        return self._xy.copy()

    def travel(self, route) -> Iterator[Ping]:
        for target in np.asarray(route, dtype=float).reshape(-1, 2):
            while True:
                leg = target - self._xy
                remaining = float(np.hypot(leg[0], leg[1]))
                to_ping = self.step_m - self._since_ping
                if remaining < to_ping:
                    self._advance(target, remaining)
                    self._since_ping += remaining
                    break
                self._advance(self._xy + leg * (to_ping / remaining), to_ping)
                self._since_ping = 0.0
                yield self._ping()

    def _advance(self, xy: np.ndarray, dist: float) -> None:
        self._xy = np.asarray(xy, dtype=float)
        self.distance_m += dist
        self.time = self.distance_m / self.speed_mps

    def _ping(self) -> Ping:
        depth = float(self.world.truth(self.pings).depth_at(self._xy[0], self._xy[1]))
        self.pings += 1
        x, y = float(self._xy[0]), float(self._xy[1])
        return Ping(self.time, x, y, x, y, depth, depth)

    def hold(self, seconds: float) -> None:
        """The ideal robot plans instantly: no time passes."""

    def close(self) -> None:
        """Nothing to release."""
