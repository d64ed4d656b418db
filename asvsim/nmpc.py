"""Nonlinear MPC path tracking on casadi: a compact multiple-shooting problem solved by SQP.

Problem (every control step, typically 10 Hz). State z = [x, y, psi, u_r, v_r, r] of
``asvsim.control_model.dynamics`` (ENU position, yaw, FLU velocity relative to the water,
yaw rate); control w = (T_L, T_R) / max_forward, the thrusts normalised by the forward
limit, boxed to [-max_reverse/max_forward, 1]. With N intervals of h = horizon/N:

    min  sum_{k=1..N} q_p |p_k - p_ref,k|^2 + q_u (u_k - U)^2 + q_r r_k^2
                        + q_dw |w_{k-1} - w_{k-2}|^2                    (w_{-1}: last applied)
    s.t. z_{k+1} = RK4_h(z_k, w_k, c),  z_0 = estimate,  w_k in box

where p_ref,k are points along the remaining path spaced U h apart ahead of the boat's
projection on its leg, U the commanded speed and c the current/disturbance estimate.
The states z_1..z_N are decision variables (multiple shooting: the problem stays well
conditioned for a long horizon at few intervals). Small N (8 by default for 4 s) keeps the
QP tiny; ``sqpmethod`` with the active-set QP solver ``qrqp`` and a warm start from the
previous solution shifted by one step converges in one or two iterations.

Offset-free tracking: the model does not know the wind or the current, so a velocity
offset c (ENU) is estimated by comparing the measured ground velocity with the model's
one-step prediction from the previous estimate and applied thrust, low-passed over
``DISTURBANCE_TAU`` seconds; c enters the kinematics as a uniform current.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from asvsim.control_config import ControllerConfig
from asvsim.control_model import ManeuveringModel, dynamics
from asvsim.guidance import points_along

#: Time constant [s] of the velocity-offset (current + wind) estimator.
DISTURBANCE_TAU = 5.0


def _rk4(f, z, w, c, h: float, steps: int):
    dt = h / steps
    for _ in range(steps):
        k1 = f(z, w, c)
        k2 = f(z + 0.5 * dt * k1, w, c)
        k3 = f(z + 0.5 * dt * k2, w, c)
        k4 = f(z + dt * k3, w, c)
        z = z + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


class NmpcTracker:
    """Thrusts from the NMPC above; ``solve_times`` keeps every solve's wall time [s]."""

    def __init__(self, config: ControllerConfig, model: ManeuveringModel, control_dt: float = 0.1) -> None:
        g = config.nmpc
        self.model = model
        self.n = g.intervals
        self.h = g.horizon_s / g.intervals
        self.control_dt = control_dt
        self.w_min = -model.max_reverse / model.max_forward
        self.solve_times: list[float] = []
        self.failures = 0

        z = ca.SX.sym("z", 6)
        w = ca.SX.sym("w", 2)
        c = ca.SX.sym("c", 2)
        scale = model.max_forward
        f = ca.Function("f", [z, w, c], [ca.vertcat(*dynamics(model, z, scale * w[0], scale * w[1], c,
                                                              cos=ca.cos, sin=ca.sin))])
        step = _rk4(f, z, w, c, self.h, g.rk4_substeps)
        self._interval = ca.Function("F", [z, w, c], [step])
        self._one_step = ca.Function("F1", [z, w, c], [_rk4(f, z, w, c, control_dt, 1)])

        N = self.n
        Z = ca.SX.sym("Z", 6, N)        # z_1..z_N
        W = ca.SX.sym("W", 2, N)        # w_0..w_{N-1}
        z0 = ca.SX.sym("z0", 6)
        cur = ca.SX.sym("cur", 2)
        ref = ca.SX.sym("ref", 2, N)
        w_prev = ca.SX.sym("w_prev", 2)
        speed = ca.SX.sym("speed")
        residuals, gaps = [], []
        z_k, w_last = z0, w_prev
        sq = math.sqrt
        for k in range(N):
            gaps.append(Z[:, k] - self._interval(z_k, W[:, k], cur))
            residuals += [sq(g.weight_position) * (Z[0:2, k] - ref[:, k]),
                          sq(g.weight_speed) * (Z[3, k] - speed),
                          sq(g.weight_yaw_rate) * Z[5, k],
                          sq(g.weight_thrust_rate) * (W[:, k] - w_last)]
            z_k, w_last = Z[:, k], W[:, k]
        self._nz = 6 * N
        y = ca.vertcat(ca.vec(Z), ca.vec(W))
        params = ca.vertcat(z0, cur, ca.vec(ref), w_prev, speed)
        res = ca.vertcat(*residuals)
        gap = ca.vertcat(*gaps)
        #: casadi Functions (decision, params) -> residuals / shooting gaps: the NLP, for checks.
        self.residuals = ca.Function("residuals", [y, params], [res])
        self.gaps = ca.Function("gaps", [y, params], [gap])
        self.n_params = params.numel()
        jr = ca.jacobian(res, y)
        # Gauss-Newton: H = Jr' Jr is positive semi-definite, so every QP is convex and the
        # active-set solver needs no globalisation; a tiny ridge makes it definite.
        hess = ca.mtimes(jr.T, jr) + 1e-6 * ca.SX.eye(y.numel())
        self._linearise = ca.Function("lin", [y, params],
                                      [hess, ca.mtimes(jr.T, res), ca.jacobian(gap, y), gap])
        h_sp = hess.sparsity()
        a_sp = ca.jacobian(gap, y).sparsity()
        self._qp = ca.conic("nmpc_qp", "qrqp", {"h": h_sp, "a": a_sp},
                            {"print_iter": False, "print_header": False, "print_info": False,
                             "error_on_fail": False})
        self._max_iter = g.max_iter
        w_lo = np.tile([self.w_min, self.w_min], N)
        self._lo_w, self._hi_w = w_lo, np.ones(2 * N)
        self.reset()

    def reset(self) -> None:
        """Forget the warm start, the disturbance estimate and the last applied thrust."""
        self._guess = None
        self.current = np.zeros(2)
        self._w_applied = np.zeros(2)
        self._predicted = None

    def _relative_state(self, estimate) -> np.ndarray:
        """Estimate -> model state: ground velocity minus the disturbance, rotated into FLU."""
        psi = float(estimate.yaw)
        cs, sn = math.cos(psi), math.sin(psi)
        vx = float(estimate.velocity_world[0]) - self.current[0]
        vy = float(estimate.velocity_world[1]) - self.current[1]
        return np.array([estimate.position[0], estimate.position[1], psi,
                         cs * vx + sn * vy, -sn * vx + cs * vy, estimate.nu[2]], dtype=float)

    def _update_disturbance(self, estimate) -> None:
        if self._predicted is None:
            return
        _, _, p_pred, u_pred, v_pred, _ = self._predicted
        cs, sn = math.cos(p_pred), math.sin(p_pred)
        pred_vx = cs * u_pred - sn * v_pred + self.current[0]
        pred_vy = sn * u_pred + cs * v_pred + self.current[1]
        gain = self.control_dt / (DISTURBANCE_TAU + self.control_dt)
        self.current = self.current + gain * np.array([estimate.velocity_world[0] - pred_vx,
                                                       estimate.velocity_world[1] - pred_vy])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) bounds of the decision vector [z_1..z_N, w_0..w_{N-1}]."""
        free = np.full(self._nz, np.inf)
        return np.concatenate([-free, self._lo_w]), np.concatenate([free, self._hi_w])

    def parameters(self, z0, current, ref, w_prev, speed) -> np.ndarray:
        """The NLP's parameter vector from the initial state (6,), current (2,), reference (N, 2),
        previous normalised thrust (2,) and speed [m/s]."""
        return np.concatenate([z0, current, np.asarray(ref, float).reshape(-1), w_prev, [speed]])

    def sqp(self, y: np.ndarray, params: np.ndarray, iterations: int) -> np.ndarray | None:
        """``iterations`` Gauss-Newton SQP steps from y; None if a QP fails or goes non-finite."""
        n_state = self._nz
        for _ in range(iterations):
            h, grad, a, gap = self._linearise(y, params)
            lbx = np.full(y.size, -np.inf)
            ubx = np.full(y.size, np.inf)
            lbx[n_state:] = self._lo_w - y[n_state:]
            ubx[n_state:] = self._hi_w - y[n_state:]
            b = -np.asarray(gap).reshape(-1)
            sol = self._qp(h=h, g=grad, a=a, lba=b, uba=b, lbx=lbx, ubx=ubx)
            step = np.asarray(sol["x"]).reshape(-1)
            if not np.all(np.isfinite(step)):
                return None
            y = y + step
        return y

    def thrusts(self, estimate, path: np.ndarray, speed: float) -> tuple[float, float]:
        """(T_left, T_right) [N] tracking ``path`` (k >= 2, 2) ENU [m] at ``speed`` [m/s]."""
        self._update_disturbance(estimate)
        z0 = self._relative_state(estimate)
        N = self.n
        ref = points_along(path, z0[0], z0[1], speed * self.h, N)
        params = self.parameters(z0, self.current, ref, self._w_applied, speed)
        if self._guess is None:
            guess = np.concatenate([np.tile(z0, N), np.tile(self._w_applied, N)])
        else:
            guess = self._guess.copy()
            # The estimate's yaw is wrapped, the model's is not: move the guess by whole turns.
            psi_guess = guess[2:self._nz:6]
            psi_guess += 2.0 * math.pi * round((z0[2] - psi_guess[0]) / (2.0 * math.pi))
        started = time.perf_counter()
        y = self.sqp(guess, params, self._max_iter)
        self.solve_times.append(time.perf_counter() - started)
        if y is None:
            # A failed solve must not steer the boat: hold the last thrust and start cold.
            self.failures += 1
            self._guess = None
            w = self._w_applied
        else:
            Zs = y[:self._nz].reshape(N, 6)
            Ws = y[self._nz:].reshape(N, 2)
            w = np.clip(Ws[0], self.w_min, 1.0)
            # Warm start for the next call: shift by one interval, repeat the last.
            self._guess = np.concatenate([np.vstack([Zs[1:], Zs[-1:]]).reshape(-1),
                                          np.vstack([Ws[1:], Ws[-1:]]).reshape(-1)])
        self._w_applied = np.array(w, dtype=float)
        self._predicted = np.asarray(self._one_step(z0, self._w_applied, self.current)).reshape(-1)
        scale = self.model.max_forward
        return float(w[0] * scale), float(w[1] * scale)
