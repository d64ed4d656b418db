"""Nonlinear MPC path tracking on casadi: a compact multiple-shooting problem solved by SQP.

Problem (every control step, typically 10 Hz). State z = [x, y, psi, u_r, v_r, r] of
``asvsim.control.model.dynamics`` (ENU position, yaw, FLU velocity relative to the water,
yaw rate); control w = (T_L, T_R) / max_forward, the thrusts normalised by the forward
limit, boxed to [-max_reverse/max_forward, 1]. With N intervals of h = horizon/N:

    min  sum_{k=1..N} q_p (n_k . (p_k - p_ref,k))^2 + 0.1 q_p (t_k . (p_k - p_ref,k))^2
                        + q_u (u_g,k - U)^2 + q_r r_k^2
                        + q_dw |w_{k-1} - w_{k-2}|^2                    (w_{-1}: last applied)
    s.t. z_{k+1} = RK4_h(z_k, w_k, c),  z_0 = estimate,  w_k in box

where u_g = u_r + c . (cos psi, sin psi) is the surge speed over ground, p_ref,k are points
along the remaining path spaced U h apart ahead of the boat's projection on its leg, t_k
and n_k the path's unit tangent and normal there, U the commanded speed and c the
current estimate.
The states z_1..z_N are decision variables (multiple shooting: the problem stays well
conditioned for a long horizon at few intervals). Small N (8 by default for 4 s) keeps the
QP tiny. The cost is a sum of squares, so a Gauss-Newton SQP (Hessian J'J, positive
semi-definite: every QP is convex) over casadi's active-set QP solver ``qrqp`` needs no
globalisation; warm-started from the previous solution shifted by the time since the last
call (interpolated along the predicted trajectory), one or two iterations per control step
suffice (real-time iteration). casadi's ``sqpmethod`` with the
exact Hessian diverged on this problem: the constraints' Hessian is indefinite away from
the solution.

Offset-free tracking: the model knows neither the wind nor the current. We measure only
the ground velocity v_g = R(psi) nu_r + c, so ``CurrentObserver`` runs the model's water-
relative velocity nu_r on the applied thrust and splits the prediction error between a
fast correction of nu_r and a slow one of c (time constants ``OBSERVER_TAU``): at steady
state nu_r is the model's answer to the thrust and c = v_g - R nu_r, the drift the model
cannot explain (current, and the wind's push, lumped as an apparent current).
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from asvsim.control.config import ControllerConfig
from asvsim.control.model import ManeuveringModel, dynamics
from asvsim.control.guidance import points_along

#: Weight of the along-path position error relative to the cross-path one: progress is the
#: speed term's job; a full along-path weight would demand a sprint whenever the boat is off
#: the path (the reference point one interval ahead is then farther than U h away).
ALONG_WEIGHT = 0.1

#: Time constants [s] of the observer's corrections of nu_r (fast) and the current (slow).
OBSERVER_TAU = (1.0, 8.0)


def _rk4(f, z, w, c, h: float, steps: int):
    dt = h / steps
    for _ in range(steps):
        k1 = f(z, w, c)
        k2 = f(z + 0.5 * dt * k1, w, c)
        k3 = f(z + 0.5 * dt * k2, w, c)
        k4 = f(z + dt * k3, w, c)
        z = z + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


class CurrentObserver:
    """Water-relative velocity nu_r = (u_r, v_r, r) and apparent current c (ENU) from the
    measured ground velocity and the applied thrusts (module doc). The yaw rate is measured,
    so r is taken as is; the model step is explicit Euler over the time since the last
    estimate (``dt``, whatever the control rate), ample for time constants of a second and
    more."""

    def __init__(self, model: ManeuveringModel) -> None:
        self.model = model
        self.nu_r = None
        self.current = np.zeros(2)

    def update(self, estimate, thrust_left: float, thrust_right: float,
               dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Fold in one estimate, ``dt`` [s] after the last one, with the thrusts applied since [N];
        returns (nu_r (3,), c (2,)). dt <= 0 (first call, or after a pause) restarts nu_r from
        the measured ground velocity less the current estimate."""
        psi = float(estimate.yaw)
        cs, sn = math.cos(psi), math.sin(psi)
        vx, vy = float(estimate.velocity_world[0]), float(estimate.velocity_world[1])
        r = float(estimate.nu[2])
        if self.nu_r is None or not dt > 0.0:
            wx, wy = vx - self.current[0], vy - self.current[1]
            self.nu_r = np.array([cs * wx + sn * wy, -sn * wx + cs * wy, r])
            return self.nu_r.copy(), self.current.copy()
        fast = dt / (OBSERVER_TAU[0] + dt)
        slow = dt / (OBSERVER_TAU[1] + dt)
        state = (0.0, 0.0, psi, self.nu_r[0], self.nu_r[1], r)
        deriv = dynamics(self.model, state, thrust_left, thrust_right)
        u = self.nu_r[0] + dt * deriv[3]
        v = self.nu_r[1] + dt * deriv[4]
        # Prediction error of the ground velocity, in the world frame.
        ex = vx - (cs * u - sn * v + self.current[0])
        ey = vy - (sn * u + cs * v + self.current[1])
        self.nu_r = np.array([u + fast * (cs * ex + sn * ey), v + fast * (-sn * ex + cs * ey), r])
        self.current = self.current + slow * np.array([ex, ey])
        return self.nu_r.copy(), self.current.copy()


class NmpcTracker:
    """Thrusts from the NMPC above; ``solve_times`` keeps every solve's wall time [s] and
    ``solve_cpu_times`` its CPU time [s] (on a loaded machine the two differ)."""

    def __init__(self, config: ControllerConfig, model: ManeuveringModel) -> None:
        g = config.nmpc
        self.model = model
        self.n = g.intervals
        self.h = g.horizon_s / g.intervals
        self.w_min = -model.max_reverse / model.max_forward
        self.solve_times: list[float] = []
        self.solve_cpu_times: list[float] = []
        self.failures = 0

        z = ca.SX.sym("z", 6)
        w = ca.SX.sym("w", 2)
        c = ca.SX.sym("c", 2)
        scale = model.max_forward
        f = ca.Function("f", [z, w, c], [ca.vertcat(*dynamics(model, z, scale * w[0], scale * w[1], c,
                                                              cos=ca.cos, sin=ca.sin))])
        step = _rk4(f, z, w, c, self.h, g.rk4_substeps)
        self._interval = ca.Function("F", [z, w, c], [step])

        N = self.n
        Z = ca.SX.sym("Z", 6, N)        # z_1..z_N
        W = ca.SX.sym("W", 2, N)        # w_0..w_{N-1}
        z0 = ca.SX.sym("z0", 6)
        dist = ca.SX.sym("dist", 2)
        ref = ca.SX.sym("ref", 2, N)
        tangent = ca.SX.sym("tangent", 2, N)
        w_prev = ca.SX.sym("w_prev", 2)
        speed = ca.SX.sym("speed")
        residuals, gaps = [], []
        z_k, w_last = z0, w_prev
        sq = math.sqrt
        for k in range(N):
            gaps.append(Z[:, k] - self._interval(z_k, W[:, k], dist))
            dp = Z[0:2, k] - ref[:, k]
            t_k = tangent[:, k]
            residuals += [sq(g.weight_position) * (t_k[0] * dp[1] - t_k[1] * dp[0]),
                          sq(g.weight_position * ALONG_WEIGHT) * ca.dot(t_k, dp),
                          # Surge speed over ground: what the mission's speed means.
                          sq(g.weight_speed) * (Z[3, k] + dist[0] * ca.cos(Z[2, k]) + dist[1] * ca.sin(Z[2, k])
                                                - speed),
                          sq(g.weight_yaw_rate) * Z[5, k],
                          sq(g.weight_thrust_rate) * (W[:, k] - w_last)]
            z_k, w_last = Z[:, k], W[:, k]
        self._nz = 6 * N
        y = ca.vertcat(ca.vec(Z), ca.vec(W))
        params = ca.vertcat(z0, dist, ca.vec(ref), ca.vec(tangent), w_prev, speed)
        res = ca.vertcat(*residuals)
        gap = ca.vertcat(*gaps)
        #: casadi Functions (decision, params) -> residuals / shooting gaps: the NLP, for checks.
        self.residuals = ca.Function("residuals", [y, params], [res])
        self.gaps = ca.Function("gaps", [y, params], [gap])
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

    def cold_start(self) -> None:
        """Drop the warm start (after a pause the shifted old solution says nothing)."""
        self._solution = None

    def reset(self) -> None:
        """Forget the warm start, the current estimate and the last applied thrust."""
        self._solution = None
        self.observer = CurrentObserver(self.model)
        self._w_applied = np.zeros(2)

    def warm_start(self, z0: np.ndarray, dt: float) -> np.ndarray:
        """Initial guess of the decision vector for a solve ``dt`` [s] after the last one.

        The last solution's trajectory (its z_0..z_N at 0, h, .., N h) is read at dt + k h,
        linearly interpolated (held at N h beyond the end), and its piecewise-constant thrusts
        at the start of each shifted interval; the yaw moves by whole turns to match the
        wrapped estimate. Without a solution, or with dt <= 0 (a pause): z0 and the last
        applied thrust held over the horizon.
        """
        N = self.n
        if self._solution is None or not dt > 0.0:
            return np.concatenate([np.tile(z0, N), np.tile(self._w_applied, N)])
        Zs, Ws = self._solution
        s = dt / self.h
        nodes = np.arange(N + 1)
        at = s + np.arange(1, N + 1)
        Z = np.column_stack([np.interp(at, nodes, Zs[:, j]) for j in range(6)])
        W = Ws[np.minimum((s + np.arange(N)).astype(int), N - 1)]
        # The estimate's yaw is wrapped, the model's is not: move the guess by whole turns.
        Z[:, 2] += 2.0 * math.pi * round((z0[2] - Z[0, 2]) / (2.0 * math.pi))
        return np.concatenate([Z.reshape(-1), W.reshape(-1)])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) bounds of the decision vector [z_1..z_N, w_0..w_{N-1}]."""
        free = np.full(self._nz, np.inf)
        return np.concatenate([-free, self._lo_w]), np.concatenate([free, self._hi_w])

    def parameters(self, z0, current, ref, tangents, w_prev, speed) -> np.ndarray:
        """The NLP's parameter vector from the initial state (6,), current (2,), reference points
        and path tangents (N, 2) each, previous normalised thrust (2,) and speed [m/s]."""
        return np.concatenate([z0, current, np.asarray(ref, float).reshape(-1),
                               np.asarray(tangents, float).reshape(-1), w_prev, [speed]])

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

    def thrusts(self, estimate, path: np.ndarray, speed: float, dt: float) -> tuple[float, float]:
        """(T_left, T_right) [N] tracking ``path`` (k >= 2, 2) ENU [m] at ``speed`` [m/s];
        dt [s]: time since the last call (<= 0: first call or after a pause)."""
        scale = self.model.max_forward
        nu_r, current = self.observer.update(estimate, scale * self._w_applied[0], scale * self._w_applied[1], dt)
        z0 = np.array([estimate.position[0], estimate.position[1], estimate.yaw, nu_r[0], nu_r[1], nu_r[2]],
                      dtype=float)
        N = self.n
        ref, tangents = points_along(path, z0[0], z0[1], speed * self.h, N)
        params = self.parameters(z0, current, ref, tangents, self._w_applied, speed)
        guess = self.warm_start(z0, dt)
        started, started_cpu = time.perf_counter(), time.process_time()
        y = self.sqp(guess, params, self._max_iter)
        self.solve_times.append(time.perf_counter() - started)
        self.solve_cpu_times.append(time.process_time() - started_cpu)
        if y is None:
            # A failed solve must not steer the boat: hold the last thrust and start cold.
            self.failures += 1
            self._solution = None
            w = self._w_applied
        else:
            Ws = y[self._nz:].reshape(N, 2)
            w = np.clip(Ws[0], self.w_min, 1.0)
            # Kept for the next call's warm start: the trajectory from z0, and the thrusts.
            self._solution = (np.vstack([z0, y[:self._nz].reshape(N, 6)]), Ws)
        self._w_applied = np.array(w, dtype=float)
        return float(w[0] * scale), float(w[1] * scale)
