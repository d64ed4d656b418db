"""Manoeuvre figures (asvsim.platforms.manoeuvres) against a toy plant whose answers are analytic."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import brentq

from asvsim.platforms import manoeuvres as mv

SURGE_T, YAW_T = 2.0, 0.5       # time constants of the toy plant [s]
SURGE_GAIN, YAW_GAIN = 2.0, 0.5  # steady u per unit mean command [m/s]; steady r per unit difference [rad/s]


class FirstOrderPlant:
    """u' = (G_u (cl + cr)/2 - u)/T_u, r' = (G_r (cr - cl) - r)/T_r, no sway; exact per step."""

    def __init__(self, dt: float = 0.01) -> None:
        self.dt, self.t, self.x, self.y, self.psi, self.u, self.r = dt, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0

    def advance(self, left: float, right: float, duration: float) -> None:
        eu, er = math.exp(-self.dt / SURGE_T), math.exp(-self.dt / YAW_T)
        for _ in range(round(duration / self.dt)):
            u0, r0 = self.u, self.r
            self.u = SURGE_GAIN * 0.5 * (left + right) + (u0 - SURGE_GAIN * 0.5 * (left + right)) * eu
            self.r = YAW_GAIN * (right - left) + (r0 - YAW_GAIN * (right - left)) * er
            self.psi += 0.5 * (r0 + self.r) * self.dt
            self.x += 0.5 * (u0 + self.u) * self.dt * math.cos(self.psi)
            self.y += 0.5 * (u0 + self.u) * self.dt * math.sin(self.psi)
            self.t += self.dt

    @property
    def state(self):
        return SimpleNamespace(time=self.t, position=np.array([self.x, self.y, 0.0]),
                               rpy=np.array([0.0, 0.0, self.psi]), nu=np.array([self.u, 0, 0, 0, 0, self.r]))


def test_steady_speed_and_turning_circle():
    assert mv.steady_speed(FirstOrderPlant(), 0.6, 30.0) == pytest.approx(1.2, rel=1e-5)
    turn, track = mv.turning_circle(FirstOrderPlant(), 0.4, 0.8, duration=30.0)
    assert turn.yaw_rate == pytest.approx(0.2, rel=1e-5) and turn.speed == pytest.approx(1.2, rel=1e-5)
    assert turn.drift_deg == 0.0 and turn.diameter == pytest.approx(12.0, rel=1e-5)
    # the track closes on a circle of that diameter (algebraic circle fit to the last 15 s)
    tail = track.time > 15.0
    x, y = track.x[tail], track.y[tail]
    (a, b, c), *_ = np.linalg.lstsq(np.column_stack([x, y, np.ones_like(x)]), x * x + y * y, rcond=None)
    assert math.sqrt(c + a * a / 4 + b * b / 4) == pytest.approx(6.0, rel=0.01)


def test_zigzag_overshoot_and_period_of_a_first_order_yaw():
    """From a steady yaw rate r0 the switched rate is r0 (2 e^{-t/T} - 1): it reverses after T ln 2,
    the heading overshoots by r0 T (1 - ln 2), and a half cycle ends when the heading has come
    back through the 40 deg between the two switching headings."""
    r0 = YAW_GAIN * 0.4
    zz, _ = mv.zigzag(FirstOrderPlant(0.002), 0.5, 0.2, switches=4, sample_dt=0.002)
    assert zz.overshoots_deg[1:] == pytest.approx([math.degrees(r0 * YAW_T * (1 - math.log(2)))] * 3, rel=0.02)

    def heading(t):        # heading change after a switch from steady r0, towards the new side
        return r0 * (t - 2 * YAW_T * (1 - math.exp(-t / YAW_T)))
    half = brentq(lambda t: heading(t) - math.radians(40.0), 0.1, 20.0)
    assert zz.period == pytest.approx(2 * half, rel=0.01)
    assert zz.yaw_rate_peaks[1:] == pytest.approx([r0] * 3, rel=0.01)


def test_crash_stop_of_a_first_order_surge():
    """u(t) = u_a + (u0 - u_a) e^{-t/T}: zero at T ln((u0 - u_a)/(-u_a)); reach = integral of u."""
    u0, ua = SURGE_GAIN * 0.8, -SURGE_GAIN * 1.0
    stop, _ = mv.crash_stop(FirstOrderPlant(0.005), 0.8, -1.0, approach_s=30.0, sample_dt=0.005)
    t = SURGE_T * math.log((u0 - ua) / -ua)
    assert stop.stop_time == pytest.approx(t, rel=2e-3)
    assert stop.head_reach == pytest.approx(ua * t + (u0 - ua) * SURGE_T * (1 - math.exp(-t / SURGE_T)), rel=2e-3)


def test_zigzag_that_cannot_turn_far_enough_is_a_clear_error():
    with pytest.raises(RuntimeError, match="only 0 switches"):
        mv.zigzag(FirstOrderPlant(0.05), 0.5, 0.0, timeout_s=5.0)
