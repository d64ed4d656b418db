"""The NMPC's model and solver against independent computations: scipy's adaptive ODE
solver for the shooting integrator, IPOPT for the optimum of the same problem."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from asvsim.errors import ConfigError
from asvsim.control.config import ControllerConfig, NmpcGains
from asvsim.control.model import ManeuveringModel, dynamics
from asvsim.control.guidance import points_along
from asvsim.control.nmpc import CurrentObserver, NmpcTracker
import asvsim.mission.config  # noqa: F401  (registers TrialConfig: the keys asserted are its paths)

MODEL = ManeuveringModel(m11=60.0, m22=110.0, m66=30.0, d11=19.0, d22=60.0, d66=12.0,
                         d11q=5.0, d22q=40.0, d66q=8.0, lever=0.3, max_forward=40.0, max_reverse=25.0)


def _tracker(**nmpc):
    return NmpcTracker(ControllerConfig(guidance="nmpc", nmpc=NmpcGains(**nmpc)), MODEL)


def test_shooting_interval_matches_an_adaptive_ode_solution():
    tracker = _tracker(rk4_substeps=4)
    z0 = np.array([1.0, -2.0, 0.7, 1.2, 0.1, 0.2])
    w = np.array([0.6, 0.3])
    cur = np.array([0.1, 0.25])
    got = np.asarray(tracker._interval(z0, w, cur)).reshape(-1)
    sol = solve_ivp(lambda t, z: dynamics(MODEL, z, 40.0 * w[0], 40.0 * w[1], cur), (0.0, tracker.h), z0,
                    rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(got, sol.y[:, -1], atol=1e-5)


def test_gauss_newton_sqp_reaches_the_ipopt_optimum():
    tracker = _tracker(intervals=8, horizon_s=4.0)
    z0 = np.array([0.0, 1.5, 0.3, 1.3, 0.0, 0.0])
    path = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 30.0]])
    ref, tangents = points_along(path, 0.0, 1.5, 1.5 * tracker.h, tracker.n)
    params = tracker.parameters(z0, np.array([0.0, 0.3]), ref, tangents, np.array([0.4, 0.4]), 1.5)
    guess = np.concatenate([np.tile(z0, tracker.n), np.tile([0.4, 0.4], tracker.n)])
    lo, hi = tracker.bounds()
    y = ca.MX.sym("y", guess.size)
    res = tracker.residuals(y, params)
    nlp = {"x": y, "f": ca.dot(res, res), "g": tracker.gaps(y, params)}
    ipopt = ca.nlpsol("check", "ipopt", nlp, {"print_time": False, "ipopt": {"print_level": 0, "tol": 1e-10}})
    ref_sol = ipopt(x0=guess, lbx=lo, ubx=hi, lbg=0, ubg=0)
    want = np.asarray(ref_sol["x"]).reshape(-1)
    got = tracker.sqp(guess, params, 30)
    n_state = tracker.n * 6
    np.testing.assert_allclose(got[n_state:], want[n_state:], atol=2e-3)  # the thrust sequence
    gap = np.asarray(tracker.gaps(got, params)).reshape(-1)
    assert np.max(np.abs(gap)) < 1e-6
    assert np.all(got[n_state:] >= lo[n_state:] - 1e-9) and np.all(got[n_state:] <= hi[n_state:] + 1e-9)


def test_nmpc_turns_towards_a_path_on_its_left_and_respects_limits():
    """Boat on a north-east leg, 3 m to the right of it: the first move is a left turn
    (right thruster harder), within the thrusters' limits."""
    tracker = _tracker()

    class Est:
        position = np.array([0.0, -3.0])
        yaw = 0.0
        velocity_world = np.array([1.5, 0.0])
        nu = np.array([1.5, 0.0, 0.0])

    path = np.array([[0.0, 0.0], [50.0, 0.0]])
    for _ in range(5):
        left, right = tracker.thrusts(Est(), path, 1.5, 0.1)
    assert right > left
    assert -MODEL.max_reverse - 1e-9 <= min(left, right) and max(left, right) <= MODEL.max_forward + 1e-9
    assert len(tracker.solve_times) == 5 and tracker.failures == 0
    assert math.isfinite(sum(tracker.solve_times))


@pytest.mark.parametrize("key,value", [("horizon_s", -1.0), ("intervals", 1), ("weight_speed", float("nan"))])
def test_bad_nmpc_settings_are_refused_by_name(key, value):
    with pytest.raises(ConfigError, match=f"nmpc.{key}"):
        NmpcGains(**{key: value})


def test_all_zero_tracking_weights_are_refused_by_name():
    with pytest.raises(ConfigError, match=r"mujoco\.controller\.nmpc\.weight_position / mujoco\.controller\.nmpc\.weight_speed"):
        NmpcGains(weight_position=0.0, weight_speed=0.0)
    NmpcGains(weight_position=0.0)  # the speed weight alone still drives the boat


def test_current_observer_runs_on_time_not_on_calls():
    """The same motion (straight ahead from rest on constant thrust in a steady current, solved
    by scipy) sampled at 20 Hz and at irregular 0.05-0.3 s steps must give the same current
    estimate at the same times: the observer's time constants are seconds, not calls."""
    current = np.array([0.25, -0.15])
    psi, thrust = 0.4, 15.0
    truth = solve_ivp(lambda t, z: dynamics(MODEL, z, thrust, thrust, current), (0.0, 60.0),
                      np.array([0.0, 0.0, psi, 0.0, 0.0, 0.0]), dense_output=True, rtol=1e-9, atol=1e-11)

    def estimates_at(times):
        obs = CurrentObserver(MODEL)
        out, t_prev = {}, None
        for t in times:
            z = truth.sol(t)
            vg = np.array([math.cos(psi) * z[3] - math.sin(psi) * z[4], math.sin(psi) * z[3] + math.cos(psi) * z[4]])
            est = type("Est", (), {"yaw": psi, "velocity_world": vg + current, "nu": np.array([0.0, 0.0, z[5]])})
            _, c = obs.update(est, thrust, thrust, 0.0 if t_prev is None else t - t_prev)
            out[round(t, 6)], t_prev = c, t
        return out

    regular = estimates_at(np.arange(0.0, 60.0 + 1e-9, 0.05))
    steps = np.tile([0.05, 0.3, 0.1, 0.25, 0.2, 0.1], 100)
    irregular = estimates_at(np.concatenate([[0.0], np.cumsum(steps)[np.cumsum(steps) <= 60.0 + 1e-9]]))
    for t in (5.0, 10.0, 20.0):
        np.testing.assert_allclose(irregular[t], regular[t], atol=0.1 * np.linalg.norm(current))
    assert np.linalg.norm(regular[10.0]) < 0.9 * np.linalg.norm(current)  # still converging at 10 s ...
    np.testing.assert_allclose(regular[60.0], current, atol=0.02)       # ... and there after a minute
    np.testing.assert_allclose(irregular[60.0], current, atol=0.02)


def test_warm_start_shifted_by_the_elapsed_time_is_near_the_next_optimum():
    """Solve, let 0.1 s pass on the model with the applied thrust, and compare guesses for the
    next solve with its converged optimum: the guess shifted by 0.1 s (the warm start) must be
    closer than one shifted by a whole interval."""
    tracker = _tracker()
    path = np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 40.0]])
    z0 = np.array([0.0, -2.0, 0.2, 1.4, 0.0, 0.0])
    current = np.zeros(2)

    def solve(z, guess, iterations):
        ref, tangents = points_along(path, z[0], z[1], 1.5 * tracker.h, tracker.n)
        params = tracker.parameters(z, current, ref, tangents, tracker._w_applied, 1.5)
        return tracker.sqp(guess, params, iterations)

    y = solve(z0, tracker.warm_start(z0, 0.0), 30)
    n_state = tracker.n * 6
    tracker._solution = (np.vstack([z0, y[:n_state].reshape(-1, 6)]), y[n_state:].reshape(-1, 2))
    tracker._w_applied = y[n_state:n_state + 2]
    dt = 0.1
    z1 = solve_ivp(lambda t, z: dynamics(MODEL, z, 40.0 * y[n_state], 40.0 * y[n_state + 1], current),
                   (0.0, dt), z0, rtol=1e-10, atol=1e-12).y[:, -1]
    optimum = solve(z1, tracker.warm_start(z1, dt), 30)
    err_warm = np.linalg.norm(tracker.warm_start(z1, dt) - optimum)
    err_whole = np.linalg.norm(tracker.warm_start(z1, tracker.h) - optimum)
    assert err_warm < 0.5 * err_whole
