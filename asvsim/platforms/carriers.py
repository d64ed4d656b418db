"""Platforms the mission loop drives: the ideal kinematic robot and the full MuJoCo boat.

A platform follows a route (an (k, 2) polyline of ENU metres) and yields a
:class:`~asvsim.sensors.sounder.Ping` each time its sounder fires; the mission
decides what to do with it. Both expose the same small interface:

* ``position``: (2,) the position the mission believes [m] (exact, or the EKF's);
* ``time``: simulated seconds; ``distance_m``: true distance travelled [m];
* ``travel(route)``: a generator of pings until the route is done (the mission
  may stop iterating early: the platform is then wherever it got to);
* ``hold(seconds)``: park for that long without sampling (re-planning);
  returns the simulated seconds that actually passed;
* ``close()``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from asvsim.control.waypoint import WaypointController
from asvsim.errors import WorldError
from asvsim.platforms.config import MujocoConfig
from asvsim.platforms.controller_model import controller_model
from asvsim.platforms.loop import PhysicalLoop
from asvsim.sensors.sounder import Ping
from asvsim.world.catalogue import World

log = logging.getLogger(__name__)


class KinematicPlatform:
    """The paper's simulation: an ideal point robot moving in straight lines at ``speed`` [m/s].

    It pings once per ``step_m`` of travel along the route (spacing carried over
    from one route to the next), at its exact position, measuring the exact
    truth of the frame in force (``world.truth(samples so far)``; a ping that
    grazes land reads NaN and, like a dropout, is no sample). Time advances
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
        self.samples = 0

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
        depth = float(self.world.truth(self.samples).depth_at(self._xy[0], self._xy[1]))
        self.samples += math.isfinite(depth)
        x, y = float(self._xy[0]), float(self._xy[1])
        return Ping(time=self.time, x_true=x, y_true=y, x_est=x, y_est=y, depth_measured=depth,
                    depth_true=depth, status="ok" if math.isfinite(depth) else "no_bottom")

    def hold(self, seconds: float) -> float:
        """The ideal robot plans instantly: no time passes."""
        return 0.0

    def close(self) -> None:
        """Nothing to release."""




class MujocoPlatform:
    """The MuJoCo boat with its sensors, EKF and waypoint controller (asvsim.platforms.loop, asvsim.control.waypoint).

    ``position`` is the EKF's; pings carry the EKF's transducer position and the
    sounder's measured depth (NaN on a dropout). ``hold`` parks the boat
    (station keeping at the estimated position) and discards the pings: while
    re-planning it does not sample. ``distance_m`` is the true path length,
    summed over chords ``step_s`` apart. ``observer``: None, or a callable given the
    VesselSim after every ``step_s`` chunk (travel and hold alike), to watch the boat
    (asvsim.mission.record); it must only read the simulation.
    """

    def __init__(self, mujoco: MujocoConfig, world: World, start_xy, seed: int, speed_mps: float,
                 ping_hz: float):
        if world.dynamic:
            raise WorldError(f"world {world.name!r} is dynamic: it runs on the kinematic platform only "
                             "(the boat's sounder sees one static bathymetry)")
        loop_cfg = mujoco.loop
        sounder = replace(loop_cfg.sensors.sounder, rate_hz=float(ping_hz))
        loop_cfg = replace(loop_cfg, vessel=replace(loop_cfg.vessel, initial_xy=tuple(map(float, start_xy))),
                           sensors=replace(loop_cfg.sensors, sounder=sounder))
        self.loop = PhysicalLoop(loop_cfg, seed=seed, bathymetry=world.bathymetry, datum=world.datum)
        # Waypoints must be water: the mission's routes (asvsim.world.geofence) consist of reachable
        # waypoints and detour nodes, all of them where ``in_water`` holds.
        self.controller = WaypointController(replace(mujoco.controller, speed=float(speed_mps)),
                                             controller_model(mujoco.controller.model, loop_cfg.vessel.model,
                                                              self.loop.sim.params),
                                             geofence=world.bathymetry.in_water)
        self.step_s = mujoco.step_s
        self._timeout_factor = mujoco.leg_timeout_factor
        self._timeout_margin_s = mujoco.leg_timeout_margin_s
        self.skipped_waypoints = 0
        self.distance_m = 0.0
        self._last_xy = np.array(self.loop.truth.position[:2], dtype=float)
        self.observer = None

    @property
    def position(self) -> np.ndarray:
        return np.array(self.loop.estimate.position[:2], dtype=float)

    @property
    def time(self) -> float:
        return self.loop.time

    def _run(self, seconds: float) -> None:
        self.loop.run_for(seconds, self.controller)
        xy = np.array(self.loop.truth.position[:2], dtype=float)
        self.distance_m += float(np.hypot(*(xy - self._last_xy)))
        self._last_xy = xy
        if self.observer is not None:
            self.observer(self.loop.sim)

    def travel(self, route) -> Iterator[Ping]:
        route = np.asarray(route, dtype=float).reshape(-1, 2)
        if len(route) == 0:
            return
        while len(route):
            self.controller.set_waypoints(route)
            leg_index, deadline = 0, self._leg_deadline(route[0])
            while not self.controller.finished and self.loop.time <= deadline:
                self._run(self.step_s)
                yield from self.loop.pop_pings()
                if self.controller.reached != leg_index and not self.controller.finished:
                    leg_index = self.controller.reached
                    deadline = self._leg_deadline(route[leg_index])
            if self.controller.finished:
                return
            log.warning("t=%.1f s: waypoint (%.1f, %.1f) not reached in time; skipped",
                        self.loop.time, *route[leg_index])
            self.skipped_waypoints += 1
            route = route[leg_index + 1:]

    def _leg_deadline(self, target: np.ndarray) -> float:
        """Simulated time [s] by which ``target`` must be hit from the current estimate."""
        dist = float(np.hypot(*(target - self.position)))
        speed = self.controller.config.speed
        return self.loop.time + self._timeout_factor * dist / speed + self._timeout_margin_s

    def hold(self, seconds: float) -> float:
        """Park for ``seconds`` of simulated time; pings meanwhile are not samples."""
        # Park where the boat is (no geofence check: an estimate hugging the shore may fall in a
        # cell that is not fully water, and the boat is there anyway).
        self.controller.park()
        start = self.loop.time
        remaining = float(seconds)
        while remaining > 1e-12:
            chunk = min(self.step_s, remaining)
            self._run(chunk)
            remaining -= chunk
        self.loop.pop_pings()
        return self.loop.time - start

    def close(self) -> None:
        """Nothing to release (MuJoCo's buffers go with the object)."""
