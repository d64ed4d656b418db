"""The controllers' 3-DOF manoeuvring model (surge, sway, yaw) of a twin-thruster boat.

Body frame FLU (x forward, y left, z up); nu = [u, v, r] in m/s, m/s, rad/s. With a
diagonal mass matrix M = diag(m11, m22, m66) (rigid body + added mass) the equations
of motion on the velocity relative to the water are (Fossen 2021, ch. 6, CG on the
centreline; the form is the same in FLU and FRD because y and r both flip sign):

    m11 u' =  X + m22 v r - d11 u - d11q |u| u
    m22 v' =     - m11 u r - d22 v - d22q |v| v
    m66 r' =  N + (m11 - m22) u v - d66 r - d66q |r| r

An identified model (asvsim.platforms.identification) adds the sway-yaw coupling: a mass
coupling m26 (= m x_g for a centre of mass x_g ahead of the origin, with its centripetal
terms m26 r^2 in surge and -m26 u r in yaw), linear cross damping d26 (sway force per yaw
rate) and d62 (yaw moment per sway speed), and its own yaw moment coefficient n_uv in place
of the ideal-fluid Munk value m11 - m22:

    m11 u'          =  X  + m22 v r + m26 r^2 - d11 u - d11q |u| u
    m22 v' + m26 r' =     - m11 u r - d22 v - d26 r - d22q |v| v
    m26 v' + m66 r' =  N  + n_uv u v - m26 u r - d62 v - d66 r - d66q |r| r

With m26 = d26 = d62 = 0 and n_uv = m11 - m22 (the defaults) this is the model above.

The two stern thrusters sit at y = +l (left) and y = -l (right) and push along x, so
X = T_left + T_right and N = l (T_right - T_left).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ManeuveringModel:
    """Parameters [SI] of the 3-DOF model above, plus the thrusters' limits.

    m11, m22, m66: surge/sway mass [kg] and yaw inertia [kg m^2] including added mass.
    d11, d22, d66: linear damping [N s/m, N s/m, N m s]; d11q, d22q, d66q quadratic.
    m26 [kg m], d26 [N s], d62 [N s], n_uv [kg]: the sway-yaw coupling above; n_uv None means
    the ideal-fluid Munk coefficient m11 - m22.
    lever: lateral distance of each thruster from the centreline [m].
    max_forward, max_reverse: thrust limits of one thruster [N, both positive].
    Commands follow the vessel's thruster law (``asvsim.physics.thrusters``): a command c in [-1, 1]
    is the normalised shaft speed, and the steady thrust is max_forward c^2 ahead and
    -max_reverse c^2 astern. Written here in plain floats because it runs every control step.
    """

    m11: float
    m22: float
    m66: float
    d11: float
    d22: float
    d66: float
    d11q: float
    d22q: float
    d66q: float
    lever: float
    max_forward: float
    max_reverse: float
    m26: float = 0.0
    d26: float = 0.0
    d62: float = 0.0
    n_uv: float | None = None

    def __post_init__(self) -> None:
        for name in ("m11", "m22", "m66", "lever", "max_forward", "max_reverse"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ManeuveringModel.{name} must be finite and > 0, got {value!r}")
        for name in ("d11", "d22", "d66", "d11q", "d22q", "d66q"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"ManeuveringModel.{name} must be finite and >= 0, got {value!r}")
        for name in ("m26", "d26", "d62", "n_uv"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ValueError(f"ManeuveringModel.{name} must be finite, got {value!r}")
        if not self.m26 * self.m26 < self.m22 * self.m66:
            raise ValueError(f"ManeuveringModel: sway-yaw mass matrix [[m22, m26], [m26, m66]] = "
                             f"[[{self.m22}, {self.m26}], [{self.m26}, {self.m66}]] is not positive definite")

    @property
    def yaw_uv(self) -> float:
        """Yaw moment per u v [kg]: n_uv, or the ideal-fluid Munk value m11 - m22 when unset."""
        return self.m11 - self.m22 if self.n_uv is None else self.n_uv

    def command(self, thrust: float) -> float:
        """The command in [-1, 1] whose steady thrust is ``thrust`` [N] (clipped to the limits)."""
        frac = thrust / self.max_forward if thrust >= 0.0 else thrust / self.max_reverse
        frac = min(max(frac, -1.0), 1.0)
        return math.copysign(math.sqrt(abs(frac)), frac)

    def thrust(self, command: float) -> float:
        """Steady thrust [N] of one thruster at ``command`` in [-1, 1] (inverse of :meth:`command`)."""
        c = min(max(command, -1.0), 1.0)
        frac = c * abs(c)
        return frac * (self.max_forward if frac >= 0.0 else self.max_reverse)

    @classmethod
    def from_vessel_params(cls, params) -> ManeuveringModel:
        """The model of ``asvsim.physics.vessel_params.VesselParams`` (``sim.params``).

        Keeps the diagonal of its 3x3 mass matrix: the off-diagonal sway-yaw coupling
        m x_g of a centre of mass off the origin is small for our boats and a diagonal
        model keeps the controllers' algebra (and the NMPC's) simple. The thrusters must sit
        symmetrically about the centreline (both boats do); lever is half their spacing.
        """
        y_left, y_right = (float(v) for v in params.thruster_y)
        if not math.isclose(y_left, -y_right, rel_tol=1e-6, abs_tol=1e-9):
            raise ValueError(f"thrusters must be symmetric about the centreline, got y = {y_left}, {y_right} m")
        M, D, q = params.M, params.D, params.quadratic_damping
        return cls(m11=float(M[0, 0]), m22=float(M[1, 1]), m66=float(M[2, 2]),
                   d11=float(D[0, 0]), d22=float(D[1, 1]), d66=float(D[2, 2]),
                   d11q=float(q[0]), d22q=float(q[1]), d66q=float(q[2]),
                   lever=0.5 * (y_left - y_right), max_forward=float(params.max_forward_thrust),
                   max_reverse=float(params.max_reverse_thrust))

    @classmethod
    def from_config(cls, config, params) -> ManeuveringModel:
        """The model a ``ControllerConfig.model`` (``asvsim.control.config.ModelConfig``) selects for
        the boat of ``params`` (``sim.params``): its physical model, or the identified values
        with the boat's thruster lever and limits."""
        if config.source == "boat":
            raise ValueError("ModelConfig.source 'boat' must be resolved for the boat first "
                             "(asvsim.platforms.controller_model.resolve)")
        physical = cls.from_vessel_params(params)
        if config.source == "physics":
            return physical
        keys = ("m11", "m22", "m66", "d11", "d22", "d66", "d11q", "d22q", "d66q", "m26", "d26", "d62", "n_uv")
        return dataclasses.replace(physical, **{k: float(getattr(config, k)) for k in keys})

    def surge_drag(self, u: float) -> float:
        """Surge damping force [N] at surge speed u [m/s] (what the thrusters must supply)."""
        return self.d11 * u + self.d11q * abs(u) * u

    def yaw_drag(self, r: float) -> float:
        """Yaw damping moment [N m] at yaw rate r [rad/s]."""
        return self.d66 * r + self.d66q * abs(r) * r

    def steady_sway(self, u: float, r: float) -> float:
        """Sway speed [m/s] that balances the sway row at surge speed u [m/s] and yaw rate r [rad/s]
        (v' = r' = 0): d22q |v| v + d22 v = -(m11 u + d26) r, solved in the form that stays exact
        for d22q = 0 (0 when the model has no sway damping at all: no balance exists)."""
        b = -(self.m11 * u + self.d26) * r
        den = self.d22 + math.sqrt(self.d22 * self.d22 + 4.0 * self.d22q * abs(b))
        return 0.0 if den == 0.0 else 2.0 * b / den

    def turn_moment(self, u: float, r: float) -> float:
        """Yaw moment [N m] that holds yaw rate r [rad/s] at surge speed u [m/s] with the sway at
        its balance (:meth:`steady_sway`): the yaw row with v' = r' = 0, sway-yaw coupling included."""
        v = self.steady_sway(u, r)
        return self.yaw_drag(r) + self.d62 * v + self.m26 * u * r - self.yaw_uv * u * v

    @property
    def max_yaw_moment(self) -> float:
        """Largest yaw moment [N m]: one thruster full ahead, the other full astern."""
        return self.lever * (self.max_forward + self.max_reverse)


def dynamics(model: ManeuveringModel, state, thrust_left, thrust_right, current=(0.0, 0.0),
             cos=math.cos, sin=math.sin) -> list:
    """Time derivative of state = [x, y, psi, u_r, v_r, r] (ENU position [m], yaw [rad],
    velocity relative to the water in FLU [m/s], yaw rate [rad/s]) under the two thrusts [N]
    and a uniform constant current (2,) ENU [m/s] (irrotational, so it enters only the
    kinematics). Written with operators that floats and casadi symbols share, so the NMPC's
    model and a numeric plant are one definition; pass casadi's cos/sin for symbols.
    """
    m = model
    _, _, psi, u, v, r = (state[i] for i in range(6))
    c, s = cos(psi), sin(psi)
    x_force = thrust_left + thrust_right
    n_moment = m.lever * (thrust_right - thrust_left)
    sway = -m.m11 * u * r - m.d22 * v - m.d22q * abs(v) * v
    yaw = n_moment + m.yaw_uv * u * v - m.d66 * r - m.d66q * abs(r) * r
    surge = x_force + m.m22 * v * r - m.d11 * u - m.d11q * abs(u) * u
    if m.m26 == 0.0 and m.d26 == 0.0 and m.d62 == 0.0:     # the diagonal model, as before
        v_dot, r_dot = sway / m.m22, yaw / m.m66
    else:
        surge = surge + m.m26 * r * r
        sway, yaw = sway - m.d26 * r, yaw - m.d62 * v - m.m26 * u * r
        det = m.m22 * m.m66 - m.m26 * m.m26
        v_dot, r_dot = (m.m66 * sway - m.m26 * yaw) / det, (m.m22 * yaw - m.m26 * sway) / det
    return [
        c * u - s * v + current[0],
        s * u + c * v + current[1],
        r,
        surge / m.m11,
        v_dot,
        r_dot,
    ]
