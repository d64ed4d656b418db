"""Guidance laws: pursuit, integral line-of-sight (ILOS) with crab compensation, and the geofence.

World frame ENU, angles in radians, yaw/course 0 = east, counter-clockwise positive.
For a leg from a = (xa, ya) to b with path angle alpha = atan2(yb - ya, xb - xa), the
along-track distance s and the cross-track error e (positive LEFT of the leg) are

    s =  (x - xa) cos(alpha) + (y - ya) sin(alpha)
    e = -(x - xa) sin(alpha) + (y - ya) cos(alpha)

and ILOS (Fossen 2021, sec. 12.4.3) commands the course

    chi_d = alpha - atan((e + sigma * e_i) / Delta),
    e_i'  = Delta * e / (Delta^2 + (e + sigma * e_i)^2),

whose denominator bounds the integrator's growth far from the path (anti-windup).
A boat's heading psi differs from its course chi by the crab angle beta = chi - psi
(current, wind); heading the bow to chi_d - beta makes good the course chi_d.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from asvsim.core.frames import into_axes_xy, wrap_angle


def leg_coordinates(x: float, y: float, a: tuple[float, float], b: tuple[float, float]
                    ) -> tuple[float, float, float, float]:
    """(along-track s [m], cross-track e [m, + left], path angle alpha [rad], leg length [m])."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy)
    alpha = math.atan2(dy, dx)
    along, cross = into_axes_xy(alpha, x - a[0], y - a[1])
    return along, cross, alpha, length


def pursuit_heading(x: float, y: float, target: tuple[float, float]) -> float:
    """Heading [rad] that points the bow from (x, y) at the target (the paper's guidance)."""
    return math.atan2(target[1] - y, target[0] - x)


class IntegralLos:
    """ILOS course guidance along one leg; call :meth:`reset` when the leg changes.

    lookahead: Delta [m] (> 0); integral_gain: sigma [-] (>= 0; 0 gives plain LOS).
    """

    def __init__(self, lookahead: float, integral_gain: float) -> None:
        self.lookahead = float(lookahead)
        self.integral_gain = float(integral_gain)
        self.integral = 0.0

    def reset(self) -> None:
        """Forget the integral (a new leg has its own steady correction)."""
        self.integral = 0.0

    def course(self, cross_track: float, path_angle: float, dt: float) -> float:
        """Desired course [rad] from the cross-track error [m]; integrates over dt [s]."""
        delta = self.lookahead
        shifted = cross_track + self.integral_gain * self.integral
        self.integral += dt * delta * cross_track / (delta * delta + shifted * shifted)
        return wrap_angle(path_angle - math.atan(shifted / delta))


class CrabEstimator:
    """Low-pass estimate of the crab angle beta = course over ground - heading [rad].

    Only updated while the ground speed exceeds min_speed [m/s]: at low speed the course
    is dominated by noise and says nothing about the drift.
    """

    def __init__(self, time_constant: float, min_speed: float = 0.5) -> None:
        self.time_constant = float(time_constant)
        self.min_speed = float(min_speed)
        self.beta = 0.0

    def update(self, yaw: float, vx: float, vy: float, dt: float) -> float:
        """Fold in one estimate (heading [rad], ground velocity ENU [m/s]); return beta [rad]."""
        if math.hypot(vx, vy) > self.min_speed and dt > 0.0:
            measured = wrap_angle(math.atan2(vy, vx) - yaw)
            gain = dt / (self.time_constant + dt)
            self.beta = wrap_angle(self.beta + gain * wrap_angle(measured - self.beta))
        return self.beta


def _point_in_polygon(px: np.ndarray, py: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd ray casting: True where (px, py) lies inside the closed polygon (n, 2)."""
    inside = np.zeros(px.shape, dtype=bool)
    x0, y0 = poly[-1]
    for x1, y1 in poly:
        crosses = (y1 > py) != (y0 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = x1 + (py - y1) * (x0 - x1) / (y0 - y1)
        inside ^= crosses & (px < x_at)
        x0, y0 = x1, y1
    return inside


class WaypointFence:
    """Where waypoints may lie: a callable ``in_water(x, y) -> bool array`` or a polygon (n, 2) ENU [m].

    ``Bathymetry.in_water`` is such a callable; a polygon is the allowed area's boundary.
    """

    def __init__(self, area: Callable | np.ndarray) -> None:
        if callable(area):
            self._inside = area
        else:
            poly = np.asarray(area, dtype=float)
            if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3 or not np.all(np.isfinite(poly)):
                raise ValueError(f"geofence polygon must be a finite (n >= 3, 2) array, got shape {poly.shape}")
            self._inside = lambda x, y: _point_in_polygon(np.asarray(x, float), np.asarray(y, float), poly)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(n,) bool: which of the (n, 2) ENU points lie inside the fence."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.asarray(self._inside(pts[:, 0], pts[:, 1]), dtype=bool).reshape(-1)

    def check(self, points: np.ndarray) -> None:
        """Raise ValueError naming the first waypoint outside the fence."""
        ok = self.contains(points)
        if not np.all(ok):
            i = int(np.argmin(ok))
            x, y = np.asarray(points, dtype=float).reshape(-1, 2)[i]
            raise ValueError(f"waypoint {i} at ({x:.2f}, {y:.2f}) m is outside the geofence")


def points_along(path: np.ndarray, x: float, y: float, spacing: float, count: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Points (count, 2) spaced ``spacing`` [m] apart along the polyline ``path`` (k >= 2, 2),
    starting one spacing beyond the projection of (x, y) on its first segment (the last
    vertex repeats once the path runs out), and the unit tangents (count, 2) of the path
    there. The NMPC's moving reference.
    """
    seg = np.diff(path, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    s0 = 0.0
    if lengths[0] > 0.0:
        along = ((x - path[0, 0]) * seg[0, 0] + (y - path[0, 1]) * seg[0, 1]) / lengths[0]
        s0 = min(max(along, 0.0), lengths[0])
    s = np.minimum(s0 + spacing * np.arange(1, count + 1), cum[-1])
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lengths) - 1)
    safe = np.where(lengths > 0.0, lengths, 1.0)
    frac = np.where(lengths[i] > 0.0, (s - cum[i]) / safe[i], 0.0)
    tangents = seg[i] / safe[i][:, None]
    # A zero-length segment has a zero tangent: its points then carry no position cost.
    return path[i] + frac[:, None] * seg[i], tangents
