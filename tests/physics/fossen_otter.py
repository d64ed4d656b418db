"""An independent reference: Fossen's Otter USV equations of motion, written here from the Handbook.

Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., ch. 3-6, and
the Otter model of his MSS toolbox, in *his* frames: world NED, body FRD, origin at the CO
(midships on the waterline). Parameters come from ``asvsim.physics.otter_reference.published()``
(tested there to reproduce the published matrices); nothing of our simulator is used.

    M nu' + C_RB(nu) nu + C_A(nu) nu + D nu + d_NL(nu) + G eta = tau_thr + g_payload

* C_RB: the linear-velocity-independent form at the CG, [m S(w), 0; 0, -S(I_g w)], moved to the
  CO with H(r_g) (his simplification; it gives the same forces as any skew form).
* C_A: m2c of the diagonal added mass. His Handbook-era otter.m (2019-2021) simplifies it by
  dropping the yaw Munk moment (CA[5, 0:2] = 0); the toolbox's current Otter keeps it, and so
  does this reference by default (``Features.munk_yaw``).
* D diagonal; his nonlinear yaw damping N = -D66 (1 + 10 |r|) r; Hoerner cross-flow drag by
  his strip sum (21 points, dx = L/20, rho = 1026, C_d from Hoerner's curve at B_pont / 2T).
* Restoring: the linear G eta at the CO, plus his projected payload weight R^T [0, 0, m_p g]
  (with its moment r_p x f) as an external load.
* Propellers: T = k n|n| (k_pos, k_neg), n saturated, first-order lag T_n.

Integrated with classical RK4 at a fixed step (``dt``, default 0.02 s) on
[eta (6), nu (6), n (2)], eta = [x, y, z, phi, theta, psi] with ZYX Euler kinematics.

``Features`` switch single modelling choices, so that a deliberate difference of our 6-DOF boat
can be reproduced by adding that same feature here (tests/physics/test_otter_manoeuvres.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from asvsim.physics import otter_reference as ref

# Hoerner's 2-D cross-flow drag coefficient against B / 2T, as digitised in Fossen's MSS
# toolbox (Hoerner 1965, fig. for rectangular sections with rounded corners).
HOERNER_B2T = (0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
               0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031)
HOERNER_CD = (1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
              0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593)
STRIP_RHO = 1026.0      # his cross-flow routine's water density [kg/m^3]
STRIPS = 20             # his strip count (the sum runs over STRIPS + 1 points)


def skew(a) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def h_matrix(r) -> np.ndarray:
    """Fossen's H(r): moves a 6-DOF matrix from a point r (body, from the CO) to the CO."""
    h = np.eye(6)
    h[0:3, 3:6] = skew(r).T
    return h


def rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_NED_from_body for ZYX Euler angles [rad]."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([[cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
                     [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
                     [-st, ct * sf, ct * cf]])


def tzyx(phi: float, theta: float) -> np.ndarray:
    """Euler-angle rates from body angular velocity (ZYX)."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return np.array([[1.0, sf * st / ct, cf * st / ct], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def m2c(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Skew-symmetric Coriolis-centripetal matrix of a 6x6 mass matrix (Fossen eq. 3.46)."""
    M = 0.5 * (M + M.T)
    a1 = M[0:3, 0:3] @ nu[0:3] + M[0:3, 3:6] @ nu[3:6]
    a2 = M[3:6, 0:3] @ nu[0:3] + M[3:6, 3:6] @ nu[3:6]
    C = np.zeros((6, 6))
    C[0:3, 3:6] = -skew(a1)
    C[3:6, 0:3] = -skew(a1)
    C[3:6, 3:6] = -skew(a2)
    return C


def hoerner_cd(b2t: float) -> float:
    """Hoerner's 2-D cross-flow drag coefficient at B / 2T (linear interpolation)."""
    return float(np.interp(b2t, HOERNER_B2T, HOERNER_CD))


@dataclass(frozen=True)
class Features:
    """Modelling choices of the reference. Defaults: Fossen's Otter as his toolbox publishes it now.

    munk_yaw: keep the ideal-fluid yaw Munk moment (his earlier otter.m drops it).
    payload_weight: his projected payload weight as an external load.
    crossflow_cd: None = Hoerner at B_pont / 2T; a number replaces it.
    crossflow_exact: the exact strip integral over [-L/2, L/2] at rho = 1025 instead of his
        21-point sum at rho = 1026.
    surge_air_drag: X = -k |u| u added in surge [N s^2/m^2] (our boat's own head wind).
    """

    munk_yaw: bool = True
    payload_weight: bool = True
    crossflow_cd: float | None = None
    crossflow_exact: bool = False
    surge_air_drag: float = 0.0


class FossenOtter:
    """Fossen's Otter, NED/FRD, integrated by RK4; shaft speeds in rad/s."""

    def __init__(self, features: Features = Features(), dt: float = 0.02) -> None:
        p = ref.published()
        self.features, self.dt = features, dt
        self.M, self.Minv, self.D, self.G = p["M"], np.linalg.inv(p["M"]), p["D"], p["G"]
        self.mass, self.Ig, self.rg = p["mass"], p["Ig"], p["rg"]
        self.MA = np.diag(p["added_mass"])
        self.H_rg = h_matrix(p["rg"])
        self.draft = p["draft"]
        self.cd = hoerner_cd(ref.B_PONT / (2 * self.draft)) if features.crossflow_cd is None \
            else features.crossflow_cd
        # constant parts of the loads, so the derivative is a handful of small products
        self.x_strip, self.dx_strip, self.k_strip = self._strips()
        self.payload_weight = ref.PAYLOAD_MASS * ref.G if features.payload_weight else 0.0
        self.s_payload = skew(ref.PAYLOAD_POS)
        self.x = np.zeros(14)       # eta (6), nu (6), shaft speeds (2) [rad/s]
        self.time = 0.0

    # -- loads ---------------------------------------------------------------
    def coriolis(self, nu: np.ndarray) -> np.ndarray:
        """C_RB(nu) + C_A(nu) at the CO, with the yaw Munk terms dropped unless features say."""
        c_cg = np.zeros((6, 6))
        c_cg[0:3, 0:3] = self.mass * skew(nu[3:6])
        c_cg[3:6, 3:6] = -skew(self.Ig @ nu[3:6])
        ca = m2c(self.MA, nu)
        if not self.features.munk_yaw:
            ca[5, 0] = ca[5, 1] = 0.0
        return self.H_rg.T @ c_cg @ self.H_rg + ca

    def _strips(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Stations x [m], their weights [m] and the gain 0.5 rho T C_d [kg/m^2] of the strip sum."""
        if self.features.crossflow_exact:      # Simpson on 401 points: exact to ~1e-7 here
            x = np.linspace(-ref.L / 2, ref.L / 2, 401)
            w = np.ones_like(x)
            w[1:-1:2], w[2:-1:2] = 4.0, 2.0
            return x, w * (x[1] - x[0]) / 3.0, 0.5 * ref.RHO * self.draft * self.cd
        dx = ref.L / STRIPS
        x = -ref.L / 2 + dx * np.arange(STRIPS + 1)
        return x, np.full_like(x, dx), 0.5 * STRIP_RHO * self.draft * self.cd

    def crossflow(self, v: float, r: float) -> tuple[float, float]:
        """(Y, N) of Hoerner cross-flow drag [N, N m] (FRD) at sway v [m/s] and yaw rate r [rad/s]."""
        s = v + self.x_strip * r
        s = self.dx_strip * s * np.abs(s)
        return -self.k_strip * float(s.sum()), -self.k_strip * float(self.x_strip @ s)

    @staticmethod
    def thrust(n: float) -> float:
        """Propeller thrust [N] at shaft speed n [rad/s], saturated to his limits."""
        n = min(max(n, ref.N_MIN), ref.N_MAX)
        return (ref.K_POS if n > 0 else ref.K_NEG) * n * abs(n)

    def derivative(self, x: np.ndarray, n_cmd: np.ndarray) -> np.ndarray:
        """d/dt [eta, nu, n] with shaft-speed demands n_cmd (2,) [rad/s]; calm water."""
        eta, nu, n = x[0:6], x[6:12], x[12:14]
        R = rzyx(eta[3], eta[4], eta[5])
        t1, t2 = self.thrust(float(n[0])), self.thrust(float(n[1]))
        tau = np.array([t1 + t2, 0.0, 0.0, 0.0, 0.0, ref.Y_PONT * (t1 - t2)])
        tau -= self.D @ nu
        tau[5] -= 10.0 * self.D[5, 5] * abs(nu[5]) * nu[5]
        tau[0] -= self.features.surge_air_drag * abs(nu[0]) * nu[0]
        y_cf, n_cf = self.crossflow(nu[1], nu[5])
        tau[1] += y_cf
        tau[5] += n_cf
        tau -= self.coriolis(nu) @ nu + self.G @ eta
        if self.payload_weight:
            f = self.payload_weight * R[2]          # R^T [0, 0, m_p g]
            tau[0:3] += f
            tau[3:6] += self.s_payload @ f
        out = np.empty(14)
        out[0:3] = R @ nu[0:3]
        out[3:6] = tzyx(eta[3], eta[4]) @ nu[3:6]
        out[6:12] = self.Minv @ tau
        out[12:14] = (n_cmd - n) / ref.T_N
        return out

    def energy(self, x: np.ndarray | None = None) -> float:
        """Kinetic plus linear restoring energy 0.5 nu^T M nu + 0.5 eta^T G eta [J]."""
        x = self.x if x is None else x
        eta, nu = x[0:6], x[6:12]
        return 0.5 * float(nu @ self.M @ nu) + 0.5 * float(eta @ self.G @ eta)

    # -- integration ---------------------------------------------------------
    def run(self, n_left: float, n_right: float, duration: float) -> None:
        """Integrate ``duration`` [s] (whole steps) with constant shaft-speed demands [rad/s]."""
        n_cmd = np.array([n_left, n_right], dtype=float)
        h, f = self.dt, self.derivative
        for _ in range(round(duration / h)):
            x = self.x
            k1 = f(x, n_cmd)
            k2 = f(x + 0.5 * h * k1, n_cmd)
            k3 = f(x + 0.5 * h * k2, n_cmd)
            k4 = f(x + h * k3, n_cmd)
            self.x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            self.time += h


@dataclass(frozen=True)
class FluState:
    """The part of asvsim's VesselState the manoeuvres read (ENU-like world, FLU body)."""

    time: float
    position: np.ndarray
    rpy: np.ndarray
    nu: np.ndarray


class FossenPlant:
    """FossenOtter behind the VesselSim interface the manoeuvres drive: normalised commands
    c in [-1, 1] (shaft speed over its limit in that direction) and a FLU state.

    NED/FRD -> FLU is the rotation by pi about x (otter_reference): world (x, -y, -z), body
    (u, -v, -w, p, -q, -r), Euler angles (phi, -theta, -psi).
    """

    def __init__(self, features: Features = Features(), dt: float = 0.02) -> None:
        self.otter = FossenOtter(features, dt)

    @property
    def dt(self) -> float:
        return self.otter.dt

    def advance(self, left: float, right: float, duration: float) -> None:
        def shaft(c: float) -> float:
            return c * (ref.N_MAX if c >= 0 else -ref.N_MIN)
        self.otter.run(shaft(left), shaft(right), duration)

    @property
    def state(self) -> FluState:
        x = self.otter.x
        flip = np.array([1.0, -1.0, -1.0])
        return FluState(time=self.otter.time, position=flip * x[0:3], rpy=np.array([x[3], -x[4], -x[5]]),
                        nu=np.concatenate([flip * x[6:9], flip * x[9:12]]))
