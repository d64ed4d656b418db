"""Closed-loop evaluation of a controller: courses, a recorded run, and its figures.

Used by the tests, the tuning and the closed-loop benchmark, so that all three measure
the same thing. A run drives a loop object with the ``PhysicalLoop`` interface
(``run_for(duration_s, controller)``, ``time``, ``truth`` with ENU ``position`` and
``velocity_world``) and records the *true* position: the figures score where the boat
went, while the controller only ever saw the EKF's estimate.

Figures (ENU, metres, seconds):
- cross-track error |e| of the true position to the active leg (previous waypoint, or the
  start, to the current waypoint): ``xte_mean`` over the whole run and ``xte_straight``
  over the straight parts, which start ``settle_m`` past a leg's start (the turn is over)
  and end at the hit circle of its waypoint;
- ground speed on the straight parts: ``speed_mean`` and ``speed_within`` (fraction of
  samples within ``speed_tol`` of the command), ``speed_dev_mean`` and ``speed_dev_p95`` (95th percentile of
  |speed - command|);
- ``missed`` waypoints, ``time_ratio`` (run time over course length / speed: an orbit
  around a waypoint that is never hit shows here), ``effort`` (mean of (left^2 + right^2) / 2 of the commands);
- station keeping: the largest and mean distance to the park point after a settling time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asvsim.control.guidance import leg_coordinates


def square_course(side: float, origin=(0.0, 0.0)) -> np.ndarray:
    """(4, 2) corners of a counter-clockwise square of ``side`` [m] starting east of ``origin``."""
    if not side > 0:
        raise ValueError(f"side must be > 0 [m], got {side!r}")
    ox, oy = origin
    return np.array([[ox + side, oy], [ox + side, oy + side], [ox, oy + side], [ox, oy]], dtype=float)


def lawnmower_course(length: float, spacing: float, rows: int, origin=(0.0, 0.0)) -> np.ndarray:
    """Waypoints (2 rows - 1, 2) of a lawnmower from ``origin``: ``rows`` legs of ``length`` [m]
    alternately east and west, ``spacing`` [m] apart northwards."""
    if not (length > 0 and spacing > 0 and rows >= 1):
        raise ValueError(f"lawnmower needs length > 0, spacing > 0, rows >= 1; got {length}, {spacing}, {rows}")
    ox, oy = origin
    ends = [ox + length if k % 2 == 0 else ox for k in range(rows)]
    pts = [(ends[0], oy)]
    for k in range(1, rows):
        y = oy + k * spacing
        pts += [(ends[k - 1], y), (ends[k], y)]
    return np.array(pts, dtype=float)


class CommandRecorder:
    """Wraps a controller: passes its commands through, keeps the last one (for the effort
    figure) and, with ``keep_estimates``, every (estimate, t) it was called with (to replay)."""

    def __init__(self, controller, keep_estimates: bool = False) -> None:
        self.controller = controller
        self.last = (0.0, 0.0)
        self.seen = [] if keep_estimates else None

    def command(self, estimate, t):
        if self.seen is not None:
            self.seen.append((estimate, t))
        self.last = self.controller.command(estimate, t)
        return self.last


@dataclass(frozen=True)
class Trace:
    """A recorded run: true time [s], position (k, 2) [m], ground velocity (k, 2) [m/s],
    active waypoint index (k,), commands (k, 2), plus the start and the waypoints."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    index: np.ndarray
    commands: np.ndarray
    start: np.ndarray
    waypoints: np.ndarray


def fly(loop, controller, waypoints, max_time: float, record_dt: float = 0.1,
        hit_radius: float | None = None) -> Trace:
    """Follow ``waypoints`` from where the boat is until done or ``max_time`` [s] of loop time pass."""
    rec = CommandRecorder(controller)
    start = np.asarray(loop.truth.position[:2], dtype=float).copy()
    controller.set_waypoints(waypoints, hit_radius)
    t, pos, vel, idx, cmd = [], [], [], [], []
    t_end = loop.time + max_time
    while loop.time < t_end - 1e-9 and not controller.finished:
        loop.run_for(record_dt, rec)
        truth = loop.truth
        t.append(loop.time)
        pos.append(np.asarray(truth.position[:2], dtype=float))
        vel.append(np.asarray(truth.velocity_world[:2], dtype=float))
        idx.append(controller.reached)
        cmd.append(rec.last)
    return Trace(np.array(t), np.array(pos).reshape(-1, 2), np.array(vel).reshape(-1, 2), np.array(idx, dtype=int),
                 np.array(cmd, dtype=float).reshape(-1, 2), start, np.asarray(waypoints, dtype=float))


def track_figures(trace: Trace, speed: float, hit_radius: float, settle_m: float = 15.0,
                  speed_tol: float = 0.1) -> dict:
    """The figures of the module doc for a recorded run (speed = commanded speed [m/s])."""
    wps = trace.waypoints
    n = len(wps)
    xte, straight, spd = [], [], []
    for (x, y), (vx, vy), i in zip(trace.position, trace.velocity, trace.index):
        if i >= n:
            continue
        a = trace.start if i == 0 else wps[i - 1]
        s, e, _, length = leg_coordinates(x, y, tuple(a), tuple(wps[i]))
        xte.append(abs(e))
        if settle_m <= s <= length - hit_radius:
            straight.append(abs(e))
            spd.append(np.hypot(vx, vy))
    spd = np.array(spd)
    reached = int(trace.index[-1]) if len(trace.index) else 0
    legs = np.diff(np.vstack([trace.start, wps]), axis=0)
    nominal = float(np.sum(np.hypot(legs[:, 0], legs[:, 1]))) / speed
    duration = float(trace.t[-1] - trace.t[0]) if len(trace.t) else 0.0
    return {
        "reached": reached,
        "missed": n - reached,
        "duration_s": duration,
        "time_ratio": duration / nominal if nominal > 0 else float("nan"),
        "xte_mean": float(np.mean(xte)) if xte else float("nan"),
        "xte_straight": float(np.mean(straight)) if straight else float("nan"),
        "xte_max_straight": float(np.max(straight)) if straight else float("nan"),
        "speed_mean": float(np.mean(spd)) if spd.size else float("nan"),
        "speed_dev_mean": float(np.mean(np.abs(spd - speed))) if spd.size else float("nan"),
        "speed_within": float(np.mean(np.abs(spd - speed) <= speed_tol)) if spd.size else float("nan"),
        "speed_dev_p95": float(np.percentile(np.abs(spd - speed), 95)) if spd.size else float("nan"),
        "effort": float(np.mean(0.5 * np.sum(trace.commands ** 2, axis=1))) if len(trace.commands) else 0.0,
    }


def hold_station(loop, controller, point, duration: float, settle: float, record_dt: float = 0.5) -> dict:
    """Park at ``point`` for ``duration`` [s]; distances [m] to it after ``settle`` [s]."""
    controller.park(point)
    t0 = loop.time
    dist = []
    while loop.time < t0 + duration - 1e-9:
        loop.run_for(record_dt, controller)
        if loop.time - t0 >= settle:
            p = loop.truth.position
            dist.append(float(np.hypot(p[0] - point[0], p[1] - point[1])))
    return {"max_distance": max(dist), "mean_distance": float(np.mean(dist))}
