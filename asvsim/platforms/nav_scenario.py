"""Navigation figures: the standard EKF scenario on the physical loop, and its metrics.

The scenario of issue 3: a 10-minute run with 0.3 m/s current and 5 m/s gusty wind, the boat
driven round a square of waypoints by ``asvsim.control.waypoint.WaypointController`` (which reads the
EKF's estimate), RTK fixed throughout except one scheduled 30 s GNSS outage and one 5 m glitch.
Random fix-state events are switched off so that the figures measure the filter, not the luck
of the draw. ``navigation_figures`` turns the recorded errors into the issue's figures; both
the tests and ``scripts/bench_estimation.py`` use them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.stats import chi2

from asvsim.core.frames import wrap_angle
from asvsim.control.waypoint import WaypointController
from asvsim.control.config import ControllerConfig, ModelConfig
from asvsim.physics.config import CurrentConfig, WindConfig
from asvsim.sensors.config import GnssConfig
from asvsim.sensors.gnss import FixType
from asvsim.sensors.config import SensorsConfig
from asvsim.platforms.config import PhysicalLoopConfig
from asvsim.platforms.controller_model import controller_model
from asvsim.platforms.loop import PhysicalLoop
from asvsim.physics.config import VesselConfig

SQUARE = ((60.0, 0.0), (60.0, 60.0), (0.0, 60.0), (0.0, 0.0))


@dataclass(frozen=True)
class NavScenario:
    """The run's length and its scheduled GNSS events (times in s, glitch offset in m ENU)."""

    duration_s: float = 600.0
    outage: tuple[float, float] = (300.0, 30.0)       # (start, duration)
    glitch: tuple[float, float, float] = (450.0, 5.0, 0.0)  # (time, east, north)
    warmup_s: float = 10.0

    def loop_config(self) -> PhysicalLoopConfig:
        vessel = VesselConfig(wind=WindConfig(mean_speed=5.0, toward_deg=30.0, gust_std=1.5),
                              current=CurrentConfig(speed=0.3, toward_deg=100.0))
        gnss = GnssConfig(lock_loss_rate_per_h=0.0, corrections_loss_rate_per_h=0.0, outage_rate_per_h=0.0,
                          scheduled_outages=(self.outage,), scheduled_glitches=(self.glitch,))
        return PhysicalLoopConfig(vessel=vessel, sensors=replace(SensorsConfig(), gnss=gnss))


class TruthRecorder:
    """Wraps a controller; at each of its calls records the estimate's error against the truth."""

    def __init__(self, loop: PhysicalLoop, controller) -> None:
        self.loop = loop
        self.controller = controller
        self.rows: list[tuple] = []

    def command(self, estimate, t: float):
        truth = self.loop.truth
        err = estimate.position - truth.position[:2]
        self.rows.append((t, err[0], err[1], estimate.position_cov[0, 0], estimate.position_cov[0, 1],
                          estimate.position_cov[1, 1], wrap_angle(estimate.yaw - float(truth.rpy[2])),
                          int(self.loop.gnss.fix)))
        return self.controller.command(estimate, t)

    def arrays(self) -> dict:
        r = np.array(self.rows)
        cov = np.stack([np.c_[r[:, 3], r[:, 4]], np.c_[r[:, 4], r[:, 5]]], axis=1)
        err = r[:, 1:3]
        return {"t": r[:, 0], "err": err, "cov": cov, "yaw_err": r[:, 6], "fix": r[:, 7].astype(int),
                "nees": np.einsum("ni,nij,nj->n", err, np.linalg.inv(cov), err)}


def run_navigation(scenario: NavScenario = NavScenario(), seed: int = 0, waypoints=SQUARE,
                   record: bool = True, prepare=None) -> tuple[PhysicalLoop, TruthRecorder | None,
                                                                WaypointController]:
    """Run the scenario on the physical loop; returns (loop, recorder or None, controller).

    prepare: optional ``prepare(loop, controller) -> controller`` called before the run (a
    benchmark installs its timers there and may wrap the controller).
    """
    loop = PhysicalLoop(scenario.loop_config(), seed=seed)
    model = controller_model(ModelConfig(), loop.cfg.vessel.model, loop.sim.params)
    controller = WaypointController(ControllerConfig(), model)
    laps = max(1, math.ceil(scenario.duration_s * 1.5 / (4 * 60.0)))  # more than the boat can do
    controller.set_waypoints(list(waypoints) * laps)
    driver = controller if prepare is None else prepare(loop, controller)
    recorder = TruthRecorder(loop, driver) if record else None
    loop.run_for(scenario.duration_s, recorder or driver)
    return loop, recorder, controller


def navigation_figures(rec: dict, scenario: NavScenario = NavScenario(), tolerance_m: float = 0.10) -> dict:
    """The issue's figures from ``TruthRecorder.arrays()``.

    rms_fixed_m: horizontal RMS error over RTK-fixed epochs after the warm-up; heading_rms_deg:
    over all epochs after the warm-up; anees with its 95 % band: mean position NEES over
    snapshots 5 s apart (longer than the error's correlation time, so they count as
    independent) against chi2(2 n) / n; recovery_after_fixed_s: time from RTK fixed's return
    after the outage until the error stays below ``tolerance_m`` (checked to 60 s after);
    recovery_after_first_fix_s: the same from the first fix of any kind; glitch_shift_m: the
    largest change of the error in the 3 s after the glitch; outage_*: the covariance's growth
    and the largest NEES during the outage.
    """
    t, err, cov, nees, fix = rec["t"], rec["err"], rec["cov"], rec["nees"], rec["fix"]
    dist = np.hypot(err[:, 0], err[:, 1])
    after = t >= scenario.warmup_s
    fixed = after & (fix == int(FixType.FIXED))
    snap = np.nonzero(fixed)[0][::50]
    lo, hi = chi2.ppf([0.025, 0.975], 2 * snap.size) / snap.size
    start, length = scenario.outage
    end = start + length
    during = (t > start + 0.15) & (t < end)  # the last fix before the outage arrives 0.05 s late
    trace = cov[during, 0, 0] + cov[during, 1, 1]
    back_fixed = t[(t >= end) & (fix == int(FixType.FIXED))][0]
    back_any = t[(t >= end) & (fix != int(FixType.NONE))][0]
    window = (t >= end) & (t < end + 60.0)
    bad = t[window & (dist >= tolerance_m)]
    settled = bad[-1] + (t[1] - t[0]) if bad.size else end
    tg = scenario.glitch[0]
    before = np.nonzero(t <= tg)[0][-1]
    glitch_window = (t > tg) & (t <= tg + 3.0)
    return {
        "rms_fixed_m": float(np.sqrt(np.mean(dist[fixed] ** 2))),
        "heading_rms_deg": float(np.degrees(np.sqrt(np.mean(rec["yaw_err"][after] ** 2)))),
        "anees": float(nees[snap].mean()), "anees_band": [float(lo), float(hi)], "anees_snapshots": int(snap.size),
        "nees_share_in_95_band": float(np.mean((nees[fixed] > chi2.ppf(0.025, 2)) & (nees[fixed] < chi2.ppf(0.975, 2)))),
        "recovery_after_fixed_s": float(max(0.0, settled - back_fixed)),
        "recovery_after_first_fix_s": float(max(0.0, settled - back_any)),
        "outage_error_at_end_m": float(dist[during][-1]),
        "outage_sigma_growth": float(math.sqrt(trace[-1] / trace[0])),
        "outage_trace_monotonic": bool(np.all(np.diff(trace) > 0)),
        "outage_max_nees": float(nees[during].max()),
        "glitch_shift_m": float(np.max(np.hypot(*(err[glitch_window] - err[before]).T))),
    }
