"""The mission-facing waypoint controller: guidance + autopilots + allocation, or the NMPC.

``WaypointController(config, model)`` follows a list of waypoints (ENU, m) with a hit
radius and parks (station keeping) when told to or when the list is done. It reads the
EKF's ``NavEstimate`` (time, position (2,), yaw, velocity_world (2,), nu (3,) = [u, v, r])
and returns thruster commands (left, right) in [-1, 1], as ``PhysicalLoop`` expects.

Guidance (``config.guidance``):
- "pursuit": the paper's: heading command points the bow at the current waypoint.
- "los": ILOS along the leg from the previous waypoint (the first leg starts where the
  boat was when the waypoints were set), with crab-angle compensation. Past the end of a
  leg without a hit it falls back to pursuit, so a missed waypoint is turned back for.
- "nmpc": ``asvsim.control.nmpc.NmpcTracker`` drives the thrusters directly along the same legs.

Safe behaviours (documented, tested): before any waypoints are set the controller parks
where the boat is; after the last waypoint is reached it parks at that waypoint; an
estimate with non-finite fields gives zero thrust (nothing sensible can be steered).
Bad input raises ValueError at the call that brings it: an empty or malformed waypoint
list, a waypoint outside the geofence, a non-positive hit radius.
"""

from __future__ import annotations

import math
import numbers
from typing import Callable

import numpy as np

from asvsim.control.allocation import allocate
from asvsim.control.autopilot import HeadingAutopilot, SpeedController
from asvsim.control.config import ControllerConfig
from asvsim.control.model import ManeuveringModel
from asvsim.control.guidance import CrabEstimator, IntegralLos, WaypointFence, leg_coordinates, pursuit_heading
from asvsim.control.station_keeping import StationKeeper

#: Largest controller step [s] integrated at once; a longer gap (pause, first call) is not integrated.
MAX_DT = 1.0


class WaypointController:
    """Waypoint following with a hit radius, and station keeping; see the module doc.

    config: the ControllerConfig (guidance law, speed, hit radius, gains).
    model: the boat's ManeuveringModel (``ManeuveringModel.from_vessel_params(sim.params)``).
    geofence: optional callable ``in_water(x, y)`` or polygon (n, 2); waypoints outside are refused.
    """

    def __init__(self, config: ControllerConfig, model: ManeuveringModel,
                 geofence: Callable | np.ndarray | None = None) -> None:
        if not isinstance(config, ControllerConfig):
            raise TypeError(f"config must be a ControllerConfig, got {type(config).__name__}")
        if not isinstance(model, ManeuveringModel):
            raise TypeError(f"model must be a ManeuveringModel, got {type(model).__name__}")
        self.config = config
        self.model = model
        self.geofence = None if geofence is None else WaypointFence(geofence)
        self.heading = HeadingAutopilot(config.heading, model)
        self.speed = SpeedController(config.speed_loop, model)
        self.los = IntegralLos(config.los.lookahead, config.los.integral_gain)
        self.crab = CrabEstimator(config.los.crab_filter_s)
        self.keeper = StationKeeper(config.park)
        self.nmpc = None
        if config.guidance == "nmpc":
            from asvsim.control.nmpc import NmpcTracker  # casadi is only imported when the NMPC is chosen
            self.nmpc = NmpcTracker(config, model)
        self.hit_radius = config.hit_radius
        self._waypoints = np.zeros((0, 2))
        self._index = 0
        self._leg_start = None
        self._park_target = None
        self._parking = True
        self._t_prev = None
        self._nmpc_active = False

    # ----------------------------------------------------------------- mission interface
    def set_waypoints(self, points, hit_radius: float | None = None) -> None:
        """Follow ``points`` (n, 2) ENU [m] in order; ``hit_radius`` [m] overrides the config's."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim == 1 and pts.size == 2:
            pts = pts.reshape(1, 2)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"waypoints must be an (n, 2) array of ENU points [m], got shape {pts.shape}")
        if pts.shape[0] == 0:
            raise ValueError("waypoints: the list is empty (call park() to hold position instead)")
        if not np.all(np.isfinite(pts)):
            i = int(np.argmin(np.all(np.isfinite(pts), axis=1)))
            raise ValueError(f"waypoint {i} is not finite: {pts[i].tolist()}")
        if hit_radius is not None:
            if isinstance(hit_radius, bool) or not (isinstance(hit_radius, numbers.Real)
                                                    and math.isfinite(hit_radius) and hit_radius > 0):
                raise ValueError(f"hit_radius must be a finite number > 0 [m], got {hit_radius!r}")
            self.hit_radius = float(hit_radius)
        if self.geofence is not None:
            self.geofence.check(pts)
        self._waypoints = pts.copy()
        self._waypoints.setflags(write=False)
        self._index = 0
        self._leg_start = None  # taken from the first estimate after this call
        self._parking = False
        self._park_target = None
        self.los.reset()

    def park(self, xy=None) -> None:
        """Hold station at ``xy`` (2,) ENU [m], or where the boat is at the next command if None."""
        if xy is not None:
            target = np.asarray(xy, dtype=float).reshape(-1)
            if target.shape != (2,) or not np.all(np.isfinite(target)):
                raise ValueError(f"park: xy must be two finite ENU coordinates [m], got {xy!r}")
            if self.geofence is not None:
                self.geofence.check(target.reshape(1, 2))
            self._park_target = (float(target[0]), float(target[1]))
        else:
            self._park_target = None
        self._parking = True
        self.keeper.reset()

    @property
    def waypoints(self) -> np.ndarray:
        """(n, 2) the waypoints being followed (read-only)."""
        return self._waypoints

    @property
    def reached(self) -> int:
        """How many waypoints of the current list have been hit: also the index of the one being
        steered for (== number of waypoints when finished)."""
        return self._index

    @property
    def finished(self) -> bool:
        """True once every waypoint of the current list has been hit (the boat then parks)."""
        return len(self._waypoints) > 0 and self._index >= len(self._waypoints)

    @property
    def parking(self) -> bool:
        """True while station keeping (told to park, no waypoints yet, or finished)."""
        return self._parking

    @property
    def park_target(self) -> tuple[float, float] | None:
        return self._park_target

    def leg(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """The active leg (start, end) ENU [m], or None while parking."""
        if self._parking or self._leg_start is None or self.finished:
            return None
        return self._leg_start, tuple(self._waypoints[self._index])

    # ----------------------------------------------------------------- the control step
    def command(self, estimate, t: float) -> tuple[float, float]:
        """Thruster commands (left, right) in [-1, 1] for the estimate at time t [s]."""
        x, y = float(estimate.position[0]), float(estimate.position[1])
        yaw = float(estimate.yaw)
        u, r = float(estimate.nu[0]), float(estimate.nu[2])
        vx, vy = float(estimate.velocity_world[0]), float(estimate.velocity_world[1])
        if not all(map(math.isfinite, (x, y, yaw, u, r, vx, vy, t))):
            return 0.0, 0.0
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        if not 0.0 <= dt <= MAX_DT:
            dt = 0.0
        self._t_prev = t
        self._advance_waypoints(x, y)
        if self._parking and self._park_target is None:
            self._park_target = (x, y)
        if self.nmpc is not None:
            if not self._parking:
                self._nmpc_active = True
                left, right = self.nmpc.thrusts(estimate, self._path_ahead(), self.config.speed, dt)
                return self.model.command(left), self.model.command(right)
            if self._nmpc_active:
                # Handing over from the NMPC to the autopilots: start them from the boat's state,
                # and let the NMPC start cold when it takes over again.
                self._nmpc_active = False
                self.heading.reset(yaw, r)
                self.speed.reset(u)
                self.nmpc.cold_start()
        psi_cmd, u_cmd = self._guidance(x, y, yaw, vx, vy, dt)
        moment = self.heading.moment(psi_cmd, yaw, r, u, dt)
        force = self.speed.force(u_cmd, u, dt)
        m = self.model
        left, right = allocate(force, moment, m.lever, m.max_forward, m.max_reverse)
        return m.command(left), m.command(right)

    def _advance_waypoints(self, x: float, y: float) -> None:
        """Count hits (possibly several in one step) and switch to parking when done."""
        if self._parking:
            return
        if self._leg_start is None:
            self._leg_start = (x, y)
        pts = self._waypoints
        while self._index < len(pts) and math.hypot(pts[self._index, 0] - x, pts[self._index, 1] - y) <= self.hit_radius:
            self._leg_start = (float(pts[self._index, 0]), float(pts[self._index, 1]))
            self._index += 1
            self.los.reset()
        if self._index >= len(pts):
            self.park(pts[-1])

    def _guidance(self, x, y, yaw, vx, vy, dt) -> tuple[float, float]:
        """(heading command [rad], surge-speed command [m/s]) for the active mode."""
        beta = self.crab.update(yaw, vx, vy, dt)
        if self._parking:
            return self.keeper.reference(x, y, yaw, self._park_target)
        target = tuple(self._waypoints[self._index])
        if self.config.guidance == "pursuit":
            return pursuit_heading(x, y, target), self.config.speed
        along, cross, alpha, length = leg_coordinates(x, y, self._leg_start, target)
        if along > length or length < 1e-9:
            # Overshot the leg's end without a hit: turn back for the waypoint itself.
            course = pursuit_heading(x, y, target)
        else:
            course = self.los.course(cross, alpha, dt)
        if self.config.los.crab_compensation:
            course -= beta
        return course, self.config.speed

    def _path_ahead(self) -> np.ndarray:
        """(k, 2) the remaining path for the NMPC: leg start, then the waypoints not yet hit."""
        return np.vstack([np.asarray(self._leg_start).reshape(1, 2), self._waypoints[self._index:]])
