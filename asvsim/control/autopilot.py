"""Heading autopilot (PID by pole placement with a reference model) and surge-speed controller.

Heading: the yaw model m66 r' + d66 r = N (linear part of the 3-DOF model) with a PID on
the tracking error psi~ = psi - psi_ref gives the closed-loop characteristic polynomial

    m66 s^3 + (d66 + Kd) s^2 + Kp s + Ki.

Placing its roots at a double pole -omega_n (damping zeta) and an integral pole -a,
(s^2 + 2 zeta omega_n s + omega_n^2)(s + a), gives

    Kd = m66 (2 zeta omega_n + a) - d66,  Kp = m66 (omega_n^2 + 2 zeta omega_n a),  Ki = m66 omega_n^2 a.

The reference model (a critically damped second-order filter whose rate is capped and
whose acceleration is bounded by what the model can do under the thrusters' moment limit,
``HeadingAutopilot.reference_bounds``) turns a step in commanded heading into a smooth psi_ref,
r_ref, r_ref'; the moment is then N = m66 r_ref' + turn_moment(u, r_ref) + (feedback): the
feed-forward is the model's yaw row with the sway at its steady-turn value (docs/control.md),
so the PID corrects the model's errors and the sway's lag. The bounds are taken explicitly at
the rate the step starts from and the feed-forward at the rate it ends on, so while a turn
builds up the feed-forward may ask for up to m66 |r_ref'| dt d(turn_moment)/dr more than the
thrusters have (first order in dt: 13.5 % of the limit at the controller's 10 Hz on the
asv's identified model at 0.6 m/s, tests/control/test_model_based_heading.py), which the
allocation clips. Taking both at the start rate (feed-forward within the limit), or bounding
implicitly at the end rate, gave LOS -2.3 % to +1.4 % of the physical model's per course of
issue 16's seven, each worse on one course (docs/notes/issue-16.md): no better, so the
measured scheme stays. u is the surge speed of the estimate (over ground: the controllers do
not know the current).

Surge: N-free analogue, X = m11 u_ref' + d11 u_ref + d11q |u_ref| u_ref + Kp (u_ref - u) + Ki int(...),
with Kp = m11 * bandwidth and Ki = Kp * bandwidth * ki_ratio; u_ref ramps to the command at
accel_limit. The integrators are clamped (anti-windup) so saturation never winds them up.
"""

from __future__ import annotations

from asvsim.errors import ConfigError
from asvsim.control.config import HeadingGains, SpeedGains
from asvsim.core.config import dotted_key
from asvsim.control.model import ManeuveringModel
from asvsim.core.frames import wrap_angle


def pid_gains(m: float, d: float, omega_n: float, zeta: float, ki_ratio: float) -> tuple[float, float, float]:
    """(Kp, Kd, Ki) placing the poles of m psi'' + d psi' = PID(psi~) as in the module doc.

    Poles slower than the boat's own yaw damping would need Kd < 0 (a derivative term that
    pushes the turn on): refused with a ConfigError naming heading.omega_n and its minimum
    d / (m (2 zeta + ki_ratio)).
    """
    a = ki_ratio * omega_n
    kd = m * (2.0 * zeta * omega_n + a) - d
    if kd < 0.0:
        raise ConfigError(f"{dotted_key(HeadingGains, 'omega_n')}: {omega_n!r} rad/s is slower than the boat's yaw damping allows "
                          f"(Kd = {kd:.3g} < 0); it must be >= {d / (m * (2.0 * zeta + ki_ratio)):.3g} rad/s "
                          f"for zeta {zeta!r} and ki_ratio {ki_ratio!r}")
    kp = m * (omega_n * omega_n + 2.0 * zeta * omega_n * a)
    ki = m * omega_n * omega_n * a
    return kp, kd, ki


class HeadingReference:
    """Rate- and acceleration-limited second-order reference model for heading [rad, rad/s, rad/s^2]."""

    def __init__(self, gains: HeadingGains) -> None:
        self.omega = gains.reference_omega
        self.rate_limit = gains.rate_limit_rad_s
        self.accel_limit = gains.accel_limit_rad_s2
        self.psi = None
        self.rate = 0.0
        self.accel = 0.0

    def reset(self, psi: float, rate: float = 0.0) -> None:
        """Start the reference at the boat's heading and yaw rate (no jump at engagement)."""
        self.psi, self.rate, self.accel = psi, min(max(rate, -self.rate_limit), self.rate_limit), 0.0

    def update(self, psi_cmd: float, dt: float, accel_bounds: tuple[float, float] | None = None
               ) -> tuple[float, float, float]:
        """Advance by dt [s] towards psi_cmd; returns (psi_ref, r_ref, r_ref').

        The acceleration is clipped to the configured cap (if any), then to accel_bounds
        (lo, hi) [rad/s^2] when given: the boat's own limits at the present reference rate
        (``HeadingAutopilot.reference_bounds``), which win because they are what the boat can do.
        """
        w = self.omega
        accel = w * w * wrap_angle(psi_cmd - self.psi) - 2.0 * w * self.rate
        if self.accel_limit is not None:
            accel = min(max(accel, -self.accel_limit), self.accel_limit)
        if accel_bounds is not None:
            accel = min(max(accel, accel_bounds[0]), accel_bounds[1])
        self.accel = accel
        rate = self.rate + self.accel * dt
        self.rate = min(max(rate, -self.rate_limit), self.rate_limit)
        self.psi = wrap_angle(self.psi + self.rate * dt)
        return self.psi, self.rate, self.accel


class HeadingAutopilot:
    """Yaw moment [N m] that makes the heading follow a commanded heading through the reference model."""

    def __init__(self, gains: HeadingGains, model: ManeuveringModel) -> None:
        self.model = model
        self.kp, self.kd, self.ki = pid_gains(model.m66, model.d66, gains.omega_n, gains.zeta, gains.ki_ratio)
        self.reference = HeadingReference(gains)
        # The integral may hold at most a third of the moment the thrusters can make.
        self.integral_limit = model.max_yaw_moment / 3.0
        self.integral = 0.0

    def reset(self, psi: float, rate: float = 0.0) -> None:
        self.reference.reset(psi, rate)
        self.integral = 0.0

    def reference_bounds(self, u: float) -> tuple[float, float]:
        """The reference's acceleration bounds [rad/s^2] at surge speed u [m/s]: what the model can do
        at the present reference rate, m66 r' = N - turn_moment(u, r_ref) with |N| <= max_yaw_moment."""
        m = self.model
        steady = m.turn_moment(u, self.reference.rate)
        return (-m.max_yaw_moment - steady) / m.m66, (m.max_yaw_moment - steady) / m.m66

    def reference_step(self, psi_cmd: float, u: float, dt: float) -> tuple[float, float, float]:
        """Advance the reference by dt [s] towards psi_cmd [rad] at surge speed u [m/s]; returns
        (psi_ref [rad], r_ref [rad/s], feed-forward moment [N m] = m66 r_ref' + turn_moment(u, r_ref))."""
        psi_ref, r_ref, a_ref = self.reference.update(psi_cmd, dt, self.reference_bounds(u))
        return psi_ref, r_ref, self.model.m66 * a_ref + self.model.turn_moment(u, r_ref)

    def moment(self, psi_cmd: float, psi: float, r: float, u: float, dt: float) -> float:
        """Yaw moment [N m] for commanded heading psi_cmd, measured heading psi [rad], yaw rate r
        [rad/s] and surge speed u [m/s]."""
        if self.reference.psi is None:
            self.reset(psi, r)
        psi_ref, r_ref, feedforward = self.reference_step(psi_cmd, u, dt)
        err = wrap_angle(psi - psi_ref)
        if self.ki > 0.0:
            lim = self.integral_limit
            self.integral = min(max(self.integral + self.ki * err * dt, -lim), lim)
        return feedforward - self.kp * err - self.kd * (r - r_ref) - self.integral


class SpeedController:
    """Surge force [N] that makes the surge speed follow a command, ramped at accel_limit."""

    def __init__(self, gains: SpeedGains, model: ManeuveringModel) -> None:
        self.model = model
        self.kp = model.m11 * gains.bandwidth
        self.ki = self.kp * gains.bandwidth * gains.ki_ratio
        self.accel_limit = gains.accel_limit
        self.integral_limit = model.max_forward
        self.u_ref = None
        self.integral = 0.0

    def reset(self, u: float) -> None:
        self.u_ref, self.integral = u, 0.0

    def force(self, u_cmd: float, u: float, dt: float) -> float:
        """Surge force [N] for commanded surge speed u_cmd [m/s] and measured surge speed u [m/s]."""
        if self.u_ref is None:
            self.reset(u)
        step = self.accel_limit * dt
        accel = min(max(u_cmd - self.u_ref, -step), step) / dt if dt > 0.0 else 0.0
        self.u_ref += accel * dt
        err = self.u_ref - u
        if self.ki > 0.0:
            lim = self.integral_limit
            self.integral = min(max(self.integral + self.ki * err * dt, -lim), lim)
        return self.model.m11 * accel + self.model.surge_drag(self.u_ref) + self.kp * err + self.integral

