"""The NMPC's model and solver against independent computations: scipy's adaptive ODE
solver for the shooting integrator, IPOPT for the optimum of the same problem."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from asvsim.config import ConfigError
from asvsim.control_config import ControllerConfig, NmpcGains
from asvsim.control_model import ManeuveringModel, dynamics
from asvsim.guidance import points_along
from asvsim.nmpc import NmpcTracker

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
        left, right = tracker.thrusts(Est(), path, 1.5)
    assert right > left
    assert -MODEL.max_reverse - 1e-9 <= min(left, right) and max(left, right) <= MODEL.max_forward + 1e-9
    assert len(tracker.solve_times) == 5 and tracker.failures == 0
    assert math.isfinite(sum(tracker.solve_times))


@pytest.mark.parametrize("key,value", [("horizon_s", -1.0), ("intervals", 1), ("weight_speed", float("nan"))])
def test_bad_nmpc_settings_are_refused_by_name(key, value):
    with pytest.raises(ConfigError, match=f"nmpc.{key}"):
        NmpcGains(**{key: value})
