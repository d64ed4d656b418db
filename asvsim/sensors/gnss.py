"""RTK GNSS receiver: latitude/longitude through the world's datum, with a fix-state machine.

The receiver samples the true antenna position (ENU, m; the lever arm is physical: the caller
passes the antenna site's position, not the hull's) at ``rate_hz`` and emits a ``GnssFix``
stamped with its validity time and delivered ``latency_s`` later. Its horizontal error depends
on the fix state (u-blox ZED-F9P figures, reference/figures.md):

- FIXED (RTK fixed): white, CEP ``fixed_cep_m`` + ``fixed_ppm`` x baseline;
- FLOAT (RTK float): decimetres, a Gauss-Markov error (carrier ambiguities not resolved drift
  slowly, so the error is correlated, not white), CEP ``float_cep_m``, time constant
  ``float_tau_s``;
- SINGLE (standalone): metres, Gauss-Markov (atmosphere, orbits), CEP ``single_cep_m``;
- NONE: no position (latitude/longitude NaN).

CEP (50 % circle) converts to the per-axis sigma by sigma = CEP / sqrt(2 ln 2) = CEP / 1.1774.
Every message carries ``h_acc_m``, the receiver's 1-sigma per-axis accuracy for its state (what
a filter uses as R), the fix state, and the datum tag of its coordinates ("WGS84").

The state machine (evaluated each epoch, all random draws made every epoch so the stream does
not depend on the path taken):
- sky outages (scheduled windows, plus random ones at ``outage_rate_per_h`` of mean length
  ``outage_mean_s``): NONE; on reacquisition the receiver reports SINGLE for
  ``reacquire_single_s``, then FLOAT for ``reacquire_float_s``, then FIXED;
- corrections outages (random, ``corrections_loss_rate_per_h``, mean ``corrections_loss_mean_s``):
  SINGLE while they last, then FLOAT for ``reacquire_float_s``;
- carrier-lock losses while FIXED (``lock_loss_rate_per_h``): FLOAT for an exponential time of
  mean ``float_to_fixed_mean_s``;
- glitches (scheduled ``(time_s, east_m, north_m)``, or random at ``glitch_rate_per_h`` of size
  ``glitch_magnitude_m``): one message displaced by the glitch, reported with its usual accuracy
  (the receiver does not know; multipath jumps look like that).
The receiver starts FIXED (RTK converged before the run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from asvsim.sensors.config import CEP_TO_SIGMA, GnssConfig
from asvsim.core.geo import WGS84, LocalFrame
from asvsim.sensors.noise import ErrorProcess



class FixType(IntEnum):
    """Fix state, numbered as NMEA GGA's quality field."""

    NONE = 0
    SINGLE = 1
    FIXED = 4
    FLOAT = 5




@dataclass(frozen=True)
class GnssFix:
    """One receiver message.

    time: validity time of the position [s]; receive_time: when it reaches the computer [s];
    fix: FixType; latitude_deg, longitude_deg [deg], height_m [m above the ellipsoid] in the datum
    named by ``datum``, NaN without a fix; h_acc_m: reported 1-sigma per horizontal axis [m]
    (inf without a fix).
    """

    time: float
    receive_time: float
    fix: FixType
    latitude_deg: float
    longitude_deg: float
    height_m: float
    h_acc_m: float
    datum: str = WGS84


class GnssReceiver:
    """``measure(t, antenna_position_world)`` -> GnssFix, called once per epoch (period 1/rate_hz)."""

    def __init__(self, cfg: GnssConfig, frame: LocalFrame, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.frame = frame
        self.period = 1.0 / cfg.rate_hz
        self._rng = rng
        s_fix = cfg.fixed_sigma
        s_float = cfg.float_cep_m * CEP_TO_SIGMA
        s_single = cfg.single_cep_m * CEP_TO_SIGMA
        v = cfg.vertical_factor
        # Axes: fixed (e, n, u) white; float (e, n, u) Gauss-Markov; single (e, n, u) Gauss-Markov.
        self._errors = ErrorProcess(
            rng, self.period,
            white_sigma=[s_fix, s_fix, v * s_fix] + [0.0] * 6,
            bias_sigma=[0.0] * 3 + [s_float, s_float, v * s_float, s_single, s_single, v * s_single],
            bias_tau_s=[1.0] * 3 + [cfg.float_tau_s] * 3 + [cfg.single_tau_s] * 3)
        self._h_acc = {FixType.FIXED: s_fix, FixType.FLOAT: math.hypot(s_float, s_fix),
                       FixType.SINGLE: math.hypot(s_single, s_fix), FixType.NONE: math.inf}
        self._outage_until = -math.inf
        self._corrections_until = -math.inf
        self._single_until = -math.inf
        self._float_until = -math.inf
        self._glitches = list(cfg.scheduled_glitches)
        self.fix = FixType.FIXED

    def _probability(self, rate_per_h: float) -> float:
        return 1.0 - math.exp(-rate_per_h * self.period / 3600.0)

    def _scheduled_outage_end(self, t: float) -> float | None:
        for start, duration in self.cfg.scheduled_outages:
            if start <= t < start + duration:
                return start + duration
        return None

    def _advance_state(self, t: float, draws: list[float]) -> FixType:
        """Update the fix state for epoch ``t`` from this epoch's eight uniform draws."""
        cfg = self.cfg
        scheduled_end = self._scheduled_outage_end(t)
        if scheduled_end is not None:
            self._outage_until = max(self._outage_until, scheduled_end)
        elif t >= self._outage_until and draws[0] < self._probability(cfg.outage_rate_per_h):
            self._outage_until = t - cfg.outage_mean_s * math.log1p(-draws[3])
        if t < self._outage_until:
            self._single_until = self._outage_until + cfg.reacquire_single_s
            self._float_until = self._single_until + cfg.reacquire_float_s
            return FixType.NONE
        if t >= self._corrections_until and draws[1] < self._probability(cfg.corrections_loss_rate_per_h):
            self._corrections_until = t - cfg.corrections_loss_mean_s * math.log1p(-draws[6])
        if t < self._corrections_until:
            self._float_until = max(self._float_until, self._corrections_until + cfg.reacquire_float_s)
            return FixType.SINGLE
        if t < self._single_until:
            return FixType.SINGLE
        if t < self._float_until:
            return FixType.FLOAT
        if draws[2] < self._probability(cfg.lock_loss_rate_per_h):
            self._float_until = t - cfg.float_to_fixed_mean_s * math.log1p(-draws[7])
            return FixType.FLOAT
        return FixType.FIXED

    def _glitch(self, t: float, draws: list[float]) -> tuple[float, float]:
        for i, (tg, east, north) in enumerate(self._glitches):
            if abs(t - tg) <= 0.5 * self.period:
                del self._glitches[i]
                return east, north
        if draws[4] < self._probability(self.cfg.glitch_rate_per_h):
            angle = 2.0 * math.pi * draws[5]
            m = self.cfg.glitch_magnitude_m
            return m * math.cos(angle), m * math.sin(angle)
        return 0.0, 0.0

    def measure(self, t: float, antenna_position_world) -> GnssFix:
        """Message for epoch ``t`` [s] of the true antenna position (3,) ENU [m]."""
        t = float(t)
        draws = self._rng.random(8).tolist()      # plain floats: numpy scalars are dearer to compare
        errors = self._errors.next_list()
        self.fix = fix = self._advance_state(t, draws)
        glitch_e, glitch_n = self._glitch(t, draws)
        receive = t + self.cfg.latency_s
        if fix is FixType.NONE:
            return GnssFix(t, receive, fix, math.nan, math.nan, math.nan, math.inf)
        k = {FixType.FIXED: 0, FixType.FLOAT: 3, FixType.SINGLE: 6}[fix]
        e = float(antenna_position_world[0]) + errors[k] + glitch_e
        n = float(antenna_position_world[1]) + errors[k + 1] + glitch_n
        u = float(antenna_position_world[2]) + errors[k + 2]
        lat, lon, h = self.frame.to_geodetic(e, n, u)
        return GnssFix(t, receive, fix, float(lat), float(lon), float(h), self._h_acc[fix])
