"""Controller configuration: the frozen ``ControllerConfig`` that gains TOML files load into.

One file selects the guidance law and holds every gain, so a tuned controller is a
TOML file that trials accept (``asvsim.core.config.load_toml(ControllerConfig, path)``).
Angles in the file are in degrees (the edge); the properties ending in ``_rad`` give
radians to the code. Every range is checked both when loading from TOML and when
constructing directly in Python, so a NaN or negative gain never reaches the loop.
"""

from __future__ import annotations

import math
from dataclasses import field
from typing import Literal

from asvsim.core.config import bounds, config_class, dotted_key
from asvsim.errors import ConfigError


@config_class
class HeadingGains:
    """Heading autopilot: PID placed on the yaw model m66 r' + d66 r = N, plus a reference model.

    omega_n [rad/s] and zeta set the closed-loop poles (figures.md: 1.5-2.5 rad/s, zeta 1
    for the Otter). The defaults of this file are scripts/tune_controller.py's result for
    LOS from hand-tuned gains, rounded (docs/notes/issue-4.md).
    ki_ratio: integral pole as a fraction of omega_n (Fossen's omega_n/10 rule).
    rate_limit_deg_s: the reference model's yaw-rate limit; accel_limit_deg_s2: an optional cap on its
    yaw acceleration (None: only the model's own bound, HeadingAutopilot.reference_bounds).
    reference_omega [rad/s]: bandwidth of the critically damped reference model.
    """

    omega_n: float = field(default=2.6, metadata=bounds(gt=0, le=20))
    zeta: float = field(default=1.0, metadata=bounds(gt=0, le=5))
    ki_ratio: float = field(default=0.1, metadata=bounds(ge=0, le=1))
    rate_limit_deg_s: float = field(default=25.0, metadata=bounds(gt=0, le=180))
    accel_limit_deg_s2: float | None = field(default=None, metadata=bounds(gt=0, le=720))
    reference_omega: float = field(default=1.9, metadata=bounds(gt=0, le=20))

    @property
    def rate_limit_rad_s(self) -> float:
        return math.radians(self.rate_limit_deg_s)

    @property
    def accel_limit_rad_s2(self) -> float | None:
        return None if self.accel_limit_deg_s2 is None else math.radians(self.accel_limit_deg_s2)


@config_class
class SpeedGains:
    """Surge-speed loop: model feed-forward (damping + acceleration) plus PI on surge speed error.

    bandwidth [rad/s]: the PI's proportional gain is m11 * bandwidth [N per m/s].
    ki_ratio: integral gain as a fraction of bandwidth (Ki = Kp * bandwidth * ki_ratio).
    accel_limit [m/s^2]: the speed reference ramps at most this fast.
    """

    bandwidth: float = field(default=1.4, metadata=bounds(gt=0, le=20))
    ki_ratio: float = field(default=0.3, metadata=bounds(ge=0, le=5))
    accel_limit: float = field(default=0.3, metadata=bounds(gt=0, le=10))


@config_class
class LosGains:
    """Integral line-of-sight path following (Fossen's ILOS) with crab-angle compensation.

    lookahead [m]: Delta in chi_d = alpha - atan((e + sigma*e_i)/Delta) (figures.md: 5-20 m).
    integral_gain sigma [-]: weight of the integral state (0 disables ILOS).
    crab_compensation: subtract the measured crab angle (course - heading, from the EKF's
    ground velocity) so that a steady current is cancelled on every leg at once.
    crab_filter_s [s]: time constant of the low-pass on that crab angle.
    """

    lookahead: float = field(default=4.0, metadata=bounds(gt=0, le=200))
    integral_gain: float = field(default=0.03, metadata=bounds(ge=0, le=10))
    crab_compensation: bool = True
    crab_filter_s: float = field(default=10.0, metadata=bounds(gt=0, le=100))


@config_class
class ParkGains:
    """Station keeping at a point with an underactuated boat.

    The bow is aimed at the point from the moment the boat is farther than reaim_radius [m]
    until it is back inside aim_radius [m], then that heading is held (with this hysteresis
    the boat ends up facing into the disturbance); the surge-speed reference is
    speed_gain [1/s] times the along-bow distance, capped at max_speed [m/s] (reverse
    allowed, at reverse_fraction of it because the thrusters are weaker astern).
    """

    speed_gain: float = field(default=0.35, metadata=bounds(gt=0, le=10))
    max_speed: float = field(default=0.8, metadata=bounds(gt=0, le=5))
    reverse_fraction: float = field(default=0.5, metadata=bounds(ge=0, le=1))
    aim_radius: float = field(default=1.0, metadata=bounds(gt=0, le=50))
    reaim_radius: float = field(default=1.5, metadata=bounds(gt=0, le=100))

    def __post_init__(self) -> None:
        if not self.reaim_radius > self.aim_radius:
            raise ConfigError(f"{dotted_key(self, 'reaim_radius')}: {self.reaim_radius!r} must be > "
                              f"{dotted_key(self, 'aim_radius')} "
                              f"({self.aim_radius!r})")


@config_class
class NmpcGains:
    """Nonlinear MPC tracking a reference moving along the path at the commanded speed.

    horizon_s [s] over intervals shooting intervals (multiple shooting, RK4 with
    rk4_substeps per interval); weights on position error [1/m^2], surge-speed error,
    yaw rate and thrust rate (normalised thrust units), of which the position or the speed
    weight must be > 0 (else nothing drives the boat along the path); max_iter SQP iterations per solve
    (warm-started, so 1-2 is a real-time iteration). The weights are scripts/tune_controller.py's
    result for the NMPC (16 evaluations, 3 + 3 scenarios), rounded.
    """

    horizon_s: float = field(default=4.0, metadata=bounds(gt=0, le=60))
    intervals: int = field(default=8, metadata=bounds(ge=2, le=100))
    rk4_substeps: int = field(default=1, metadata=bounds(ge=1, le=20))
    weight_position: float = field(default=1.0, metadata=bounds(ge=0))
    weight_speed: float = field(default=2.2, metadata=bounds(ge=0))
    weight_yaw_rate: float = field(default=0.45, metadata=bounds(ge=0))
    weight_thrust_rate: float = field(default=0.01, metadata=bounds(ge=0))
    max_iter: int = field(default=2, metadata=bounds(ge=1, le=100))

    def __post_init__(self) -> None:
        if not (self.weight_position > 0 or self.weight_speed > 0):
            # With neither, nothing in the cost asks the boat to move: it would just sit.
            raise ConfigError(f"{dotted_key(self, 'weight_position')} / {dotted_key(self, 'weight_speed')}: "
                              "at least one must be > 0 "
                              f"(got {self.weight_position!r} and {self.weight_speed!r})")


#: The value fields of ModelConfig (everything but ``source`` and ``boat``).
MODEL_VALUES = ("m11", "m22", "m66", "d11", "d22", "d66", "d11q", "d22q", "d66q", "m26", "d26", "d62", "n_uv")


@config_class
class ModelConfig:
    """The controllers' 3-DOF manoeuvring model (``asvsim.control.model``; TOML table ``[model]``).

    source "boat" (the default): the boat's default model, resolved where the boat is known
    (``asvsim.platforms.controller_model.resolve``): the identified model shipped for asv and
    otter, "physics" for any other MJCF file; "physics": derived from the boat's parameters
    (``ManeuveringModel.from_vessel_params``: diagonal, with the ideal-fluid yaw Munk moment);
    "identified": the values below, as ``asvsim identify`` writes them
    (asvsim.platforms.identification); values given with another source are refused, since it
    would ignore them. ``boat``: with "identified", the boat whose shipped model these values are
    ("" for a model of the user's own), so a config moved to another boat gets that boat's
    default instead of keeping these. The thrusters' lever and limits always come from the boat. Units: m11, m22 [kg], m66 [kg m^2], m26 [kg m], d11, d22
    [N s/m], d66 [N m s], d26, d62 [N s], d11q, d22q [N s^2/m^2], d66q [N m s^2], n_uv [kg].
    """

    source: Literal["boat", "physics", "identified"] = "boat"
    m11: float = field(default=0.0, metadata=bounds(ge=0))
    m22: float = field(default=0.0, metadata=bounds(ge=0))
    m66: float = field(default=0.0, metadata=bounds(ge=0))
    d11: float = field(default=0.0, metadata=bounds(ge=0))
    d22: float = field(default=0.0, metadata=bounds(ge=0))
    d66: float = field(default=0.0, metadata=bounds(ge=0))
    d11q: float = field(default=0.0, metadata=bounds(ge=0))
    d22q: float = field(default=0.0, metadata=bounds(ge=0))
    d66q: float = field(default=0.0, metadata=bounds(ge=0))
    m26: float = 0.0
    d26: float = 0.0
    d62: float = 0.0
    n_uv: float = 0.0
    boat: str = ""

    def __post_init__(self) -> None:
        if self.source != "identified":
            given = [name for name in MODEL_VALUES if getattr(self, name) != 0.0]
            if given or self.boat:
                raise ConfigError(f"{dotted_key(self, 'source')}: {self.source!r} ignores the model's values "
                                  f"({', '.join(given) or 'boat'} given); set it to 'identified' to use them")
            return
        for name in ("m11", "m22", "m66"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{dotted_key(self, name)}: {getattr(self, name)!r} must be > 0 "
                                  f"when {dotted_key(self, 'source')} = 'identified'")
        if not self.m26 ** 2 < self.m22 * self.m66:
            raise ConfigError(f"{dotted_key(self, 'm26')}: {self.m26!r} makes the sway-yaw mass matrix "
                              f"singular (needs m26^2 < m22 m66 = {self.m22 * self.m66:.6g})")


@config_class
class ControllerConfig:
    """Everything the waypoint controller needs; the gains TOML file trials accept.

    guidance: "pursuit" (the paper's: point the bow at the waypoint, hold speed),
    "los" (integral line-of-sight along the leg from the previous waypoint), or
    "nmpc" (casadi NMPC tracking the same legs).
    speed [m/s]: commanded surge speed on the legs. hit_radius [m]: a waypoint counts as
    reached inside it (figures.md). model: the 3-DOF model the controllers use (ModelConfig).
    """

    guidance: Literal["pursuit", "los", "nmpc"] = "los"
    speed: float = field(default=1.5, metadata=bounds(gt=0, le=5))
    hit_radius: float = field(default=3.0, metadata=bounds(gt=0, le=100))
    heading: HeadingGains = HeadingGains()
    speed_loop: SpeedGains = SpeedGains()
    los: LosGains = LosGains()
    park: ParkGains = ParkGains()
    nmpc: NmpcGains = NmpcGains()
    model: ModelConfig = ModelConfig()
