"""Control building blocks against independent computations: allocation (brute force),
pole placement (polynomial roots), reference-model limits, LOS geometry, the geofence
(matplotlib's point-in-polygon) and the path reference."""

import math

import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from scipy.optimize import linprog

from asvsim.control.allocation import allocate
from asvsim.control.autopilot import HeadingReference, pid_gains
from asvsim.errors import ConfigError
from asvsim.control.config import HeadingGains
from asvsim.control.model import ManeuveringModel
from asvsim.platforms.control_eval import Trace, lawnmower_course, square_course, track_figures
from asvsim.control.guidance import IntegralLos, WaypointFence, leg_coordinates, points_along
import asvsim.mission.config  # noqa: F401  (registers TrialConfig: the keys asserted are its paths)

LEVER, FWD, REV = 0.3, 40.0, 25.0


def _lexicographic_lp(x_dem, n_dem):
    """Independent optimum by two linear programs over (T_L, T_R, slack): first the smallest
    feasible yaw-moment error, then, holding it, the smallest surge-force error."""
    box = [(-REV, FWD), (-REV, FWD), (0, None)]
    # |l (T_R - T_L) - N| <= s, minimise s.
    a_yaw = [[-LEVER, LEVER, -1.0], [LEVER, -LEVER, -1.0]]
    first = linprog([0, 0, 1], A_ub=a_yaw, b_ub=[n_dem, -n_dem], bounds=box)
    best_n = first.x[2]
    a_ub = [[-LEVER, LEVER, 0.0], [LEVER, -LEVER, 0.0], [1, 1, -1], [-1, -1, -1]]
    b_ub = [n_dem + best_n + 1e-9, -n_dem + best_n + 1e-9, x_dem, -x_dem]
    second = linprog([0, 0, 1], A_ub=a_ub, b_ub=b_ub, bounds=box)
    return best_n, second.x[2]


@pytest.mark.parametrize("x_dem,n_dem", [(30.0, 2.0), (-20.0, -3.0), (0.0, 0.0), (78.0, 0.0),
                                         (90.0, 10.0), (70.0, -12.0), (-60.0, 4.0), (10.0, 40.0)])
def test_allocation_is_exact_when_feasible_and_keeps_yaw_first(x_dem, n_dem):
    tl, tr = allocate(x_dem, n_dem, LEVER, FWD, REV)
    assert -REV - 1e-9 <= tl <= FWD + 1e-9 and -REV - 1e-9 <= tr <= FWD + 1e-9
    best_n, best_x = _lexicographic_lp(x_dem, n_dem)
    # Yaw moment as good as the best feasible one, and then the surge force as close as it can be.
    assert abs(LEVER * (tr - tl) - n_dem) == pytest.approx(best_n, abs=1e-6)
    assert abs(tl + tr - x_dem) == pytest.approx(best_x, abs=1e-6)
    feasible = all(-REV <= t <= FWD for t in (0.5 * x_dem - 0.5 * n_dem / LEVER, 0.5 * x_dem + 0.5 * n_dem / LEVER))
    if feasible:
        assert tl + tr == pytest.approx(x_dem) and LEVER * (tr - tl) == pytest.approx(n_dem)


@pytest.mark.parametrize("omega,zeta,ratio", [(1.0, 1.0, 0.1), (2.0, 0.7, 0.2), (0.5, 1.5, 0.0)])
def test_pid_gains_place_the_closed_loop_poles(omega, zeta, ratio):
    m, d = 34.0, 15.0
    kp, kd, ki = pid_gains(m, d, omega, zeta, ratio)
    got = np.sort_complex(np.roots([m, d + kd, kp, ki]))
    want = np.sort_complex(np.roots(np.polymul([1.0, 2 * zeta * omega, omega ** 2], [1.0, ratio * omega])))
    np.testing.assert_allclose(got, want, atol=1e-6 * omega)


def test_poles_slower_than_the_yaw_damping_are_refused_not_given_a_negative_kd():
    m, d = 34.0, 15.0
    lowest = d / (m * (2.0 * 1.0 + 0.1))  # Kd = m (2 zeta w + ki_ratio w) - d = 0 here
    assert pid_gains(m, d, lowest * 1.001, 1.0, 0.1)[1] >= 0.0
    with pytest.raises(ConfigError, match=r"heading\.omega_n: .* must be >= 0\.21"):
        pid_gains(m, d, lowest * 0.999, 1.0, 0.1)


@pytest.mark.parametrize("boat", ["asv", "otter"])
def test_the_tuners_omega_n_range_keeps_kd_non_negative(boat):
    from asvsim.platforms.tuning import TUNABLE
    from asvsim.physics.config import VesselConfig
    from asvsim.physics.vessel import VesselSim

    model = ManeuveringModel.from_vessel_params(VesselSim(VesselConfig(model=boat)).params)
    gains = HeadingGains()
    for guidance in ("pursuit", "los"):
        lo = dict((k, a) for k, a, _ in TUNABLE[guidance])["heading.omega_n"]
        assert model.m66 * (2.0 * gains.zeta + gains.ki_ratio) * lo - model.d66 >= 0.0
        pid_gains(model.m66, model.d66, lo, gains.zeta, gains.ki_ratio)


def test_heading_reference_respects_its_limits_and_settles():
    gains = HeadingGains(rate_limit_deg_s=10.0, accel_limit_deg_s2=5.0, reference_omega=1.0)
    ref = HeadingReference(gains)
    ref.reset(0.0)
    rates, dt = [], 0.1
    prev_rate = 0.0
    for _ in range(400):
        psi, rate, accel = ref.update(math.radians(120.0), dt)
        assert abs(rate) <= math.radians(10.0) + 1e-12
        assert abs(rate - prev_rate) <= math.radians(5.0) * dt + 1e-12
        prev_rate = rate
        rates.append(rate)
    assert psi == pytest.approx(math.radians(120.0), abs=1e-3)
    assert max(rates) == pytest.approx(math.radians(10.0))  # the step was big enough to saturate


def test_heading_reference_takes_the_short_way_round():
    ref = HeadingReference(HeadingGains())
    ref.reset(math.radians(170.0))
    _, rate, _ = ref.update(math.radians(-170.0), 0.1)
    assert rate > 0.0  # +20 deg through 180, not -340


def test_leg_coordinates_match_vector_geometry():
    rng = np.random.default_rng(1)
    for _ in range(50):
        a, b, p = rng.uniform(-50, 50, (3, 2))
        s, e, alpha, length = leg_coordinates(p[0], p[1], tuple(a), tuple(b))
        t = (b - a) / np.linalg.norm(b - a)
        normal_left = np.array([-t[1], t[0]])
        assert s == pytest.approx(np.dot(p - a, t))
        assert e == pytest.approx(np.dot(p - a, normal_left))
        assert length == pytest.approx(np.linalg.norm(b - a))
        assert np.allclose(a + s * t + e * normal_left, p)


def test_ilos_removes_a_steady_cross_current_on_a_kinematic_boat():
    """Unicycle at 1.5 m/s with a 0.3 m/s current across the leg: plain LOS keeps a steady
    offset Delta * tan(beta) (with beta = asin(0.3/1.5)), ILOS drives it to zero."""
    def run(sigma):
        los = IntegralLos(lookahead=8.0, integral_gain=sigma)
        x, y, dt = 0.0, 0.0, 0.05
        for _ in range(int(600 / dt)):
            _, e, alpha, _ = leg_coordinates(x, y, (0.0, 0.0), (1e4, 0.0))
            psi = los.course(e, alpha, dt)  # the heading follows the command exactly
            x += dt * 1.5 * math.cos(psi)
            y += dt * (1.5 * math.sin(psi) + 0.3)
        return y
    beta = math.asin(0.3 / 1.5)
    # Plain LOS equilibrium: 1.5 sin(atan(e/Delta)) = 0.3  ->  e = Delta tan(beta).
    assert run(0.0) == pytest.approx(8.0 * math.tan(beta), rel=1e-3)
    assert abs(run(0.5)) < 0.02


def test_polygon_fence_agrees_with_matplotlib():
    poly = np.array([[0, 0], [50, 0], [50, 30], [25, 10], [0, 30]], dtype=float)
    fence = WaypointFence(poly)
    pts = np.random.default_rng(2).uniform(-10, 60, (2000, 2))
    np.testing.assert_array_equal(fence.contains(pts), MplPath(poly).contains_points(pts))
    with pytest.raises(ValueError, match=r"waypoint 1 at \(25.00, 25.00\)"):
        fence.check(np.array([[10.0, 5.0], [25.0, 25.0]]))
    with pytest.raises(ValueError, match="polygon"):
        WaypointFence(np.array([[0.0, 0.0], [1.0, 1.0]]))


def test_points_along_are_evenly_spaced_on_the_polyline():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    pts, tangents = points_along(path, 3.0, -2.0, 2.0, 10)
    # From the projection s0 = 3: s = 5, 7, 9, 11, ..., 21 (capped at the end, 20).
    s = np.array([5, 7, 9, 11, 13, 15, 17, 19, 20, 20], dtype=float)
    want = np.where(s[:, None] <= 10, np.c_[s, 0 * s], np.c_[10 + 0 * s, np.minimum(s, 20) - 10])
    np.testing.assert_allclose(pts, want)
    np.testing.assert_allclose(tangents, np.where(s[:, None] < 10, [1.0, 0.0], [0.0, 1.0]))


def test_courses_have_the_stated_shape():
    sq = square_course(40.0, origin=(5.0, -5.0))
    sides = np.hypot(*np.diff(np.vstack([[5.0, -5.0], sq]), axis=0).T)
    np.testing.assert_allclose(sides, 40.0)
    np.testing.assert_allclose(sq[-1], [5.0, -5.0])
    mow = lawnmower_course(80.0, 20.0, 3)
    legs = np.diff(np.vstack([[0.0, 0.0], mow]), axis=0)
    np.testing.assert_allclose(np.abs(legs).sum(axis=1), [80, 20, 80, 20, 80])
    assert np.all(legs[::2, 1] == 0) and np.all(legs[1::2, 0] == 0)  # rows east-west, steps north
    with pytest.raises(ValueError, match="lawnmower"):
        lawnmower_course(80.0, -1.0, 3)


def test_track_figures_of_a_synthetic_run():
    """A boat 0.5 m left of a 100 m east leg at 1.45 m/s, then 1.0 m right of a north leg:
    cross-track, straight-part speed and time ratio by hand."""
    t = np.arange(0.0, 100.0, 0.5)
    first = t < 50.0
    x = np.where(first, 1.45 * t, 101.0)
    y = np.where(first, 0.5, 1.45 * (t - 50.0))
    vel = np.where(first[:, None], [1.45, 0.0], [0.0, 1.45])
    index = np.where(first, 0, 1)
    trace = Trace(t, np.c_[x, y], vel, index, np.full((t.size, 2), 0.5), np.array([0.0, 0.0]),
                  np.array([[100.0, 0.0], [100.0, 100.0]]))
    fig = track_figures(trace, speed=1.5, hit_radius=3.0, settle_m=15.0)
    assert fig["xte_mean"] == pytest.approx(0.75)
    assert fig["speed_mean"] == pytest.approx(1.45) and fig["speed_within"] == 1.0
    assert fig["speed_dev_mean"] == pytest.approx(0.05)
    assert fig["effort"] == pytest.approx(0.25)
    assert fig["missed"] == 1 and fig["time_ratio"] == pytest.approx(99.5 / (200.0 / 1.5))
