"""The navigation EKF against analytic truth: Jacobians by finite differences, the predicted
covariance by Monte Carlo, and accuracy/consistency on an analytic figure-eight with an outage
and a glitch. The closed-loop figures on the simulated boat are in test_sim_loop.py."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.stats import chi2

from asvsim.navigation.config import EkfConfig
from asvsim.navigation.ekf import HOFF, N_STATES, PITCH, ROLL, YAW, NavEkf, _InsFilter
from asvsim.core.geo import Datum, LocalFrame
from asvsim.sensors.config import GnssConfig
from asvsim.sensors.gnss import FixType, GnssReceiver
from asvsim.core.rng import stream
from asvsim.core.frames import rotation_zyx, wrap_angle
from asvsim.sensors.config import HeadingConfig, ImuConfig
from asvsim.sensors.config import G0
from asvsim.sensors.imu import HeadingMeasurement, HeadingSensor, Imu, ImuSample

FRAME = LocalFrame(Datum(34.08825, -117.8092, 0.0))
LEVER = np.array([-0.5, 0.1, 0.4])  # GNSS antenna from the IMU, body FLU [m]
QUIET = dict(lock_loss_rate_per_h=0.0, corrections_loss_rate_per_h=0.0, outage_rate_per_h=0.0)


def figure_eight(t: float) -> dict:
    """Analytic IMU-point trajectory: a 80 m x 40 m figure-eight at up to 1.5 m/s, heading along
    the track, with roll and pitch oscillations. Body rates and specific force are exact."""
    A, B, w = 40.0, 20.0, 0.03
    c1, s1, c2, s2 = math.cos(w * t), math.sin(w * t), math.cos(2 * w * t), math.sin(2 * w * t)
    vx, vy = A * w * c1, 2 * B * w * c2
    ax, ay = -A * w * w * s1, -4 * B * w * w * s2
    yaw = math.atan2(vy, vx)
    yaw_rate = (vx * ay - vy * ax) / (vx * vx + vy * vy)
    roll, roll_rate = 0.05 * math.sin(0.7 * t), 0.035 * math.cos(0.7 * t)
    pitch, pitch_rate = 0.02 + 0.03 * math.sin(1.1 * t), 0.033 * math.cos(1.1 * t)
    # Body rates from Euler-angle rates (ZYX).
    p = roll_rate - yaw_rate * math.sin(pitch)
    q = pitch_rate * math.cos(roll) + yaw_rate * math.cos(pitch) * math.sin(roll)
    r = -pitch_rate * math.sin(roll) + yaw_rate * math.cos(pitch) * math.cos(roll)
    R = rotation_zyx(roll, pitch, yaw)
    return dict(pos=np.array([A * s1, B * s2, 0.0]), yaw=yaw, R=R, omega=(p, q, r),
                force=R.T @ np.array([ax, ay, G0]))


class Rig:
    """Sensors on the analytic trajectory feeding a NavEkf (IMU 100 Hz, heading and GNSS 10 Hz);
    configs None: the defaults, the GNSS without losses or outages."""

    def __init__(self, seed=0, gnss=None, heading=None, ekf=None):
        gnss = GnssConfig(**QUIET) if gnss is None else gnss
        heading = HeadingConfig() if heading is None else heading
        ekf = EkfConfig() if ekf is None else ekf
        self.imu = Imu(ImuConfig(), stream(seed, "sensors.imu"))
        self.heading = HeadingSensor(heading, stream(seed, "sensors.heading"))
        self.gnss = GnssReceiver(gnss, FRAME, stream(seed, "sensors.gnss"))
        self.ekf = NavEkf(ekf, FRAME, gnss_lever_arm=LEVER)
        tr = figure_eight(0.0)
        self.ekf.initialize(0.0, self.imu.sample(0.0, tr["omega"], tr["force"]),
                            self.heading.measure(0.0, tr["yaw"]), self.gnss.measure(0.0, self.antenna(tr)))
        self.k = 0
        self.pending = []
        self.log = []  # (t, error (2,), cov (2, 2), yaw error, fix)

    @staticmethod
    def antenna(tr):
        return tr["pos"] + tr["R"] @ LEVER

    def run_to(self, t_end: float, tamper=None) -> None:
        while self.k < round(t_end * 100):
            self.k += 1
            t = self.k * 0.01
            tr = figure_eight(t)
            self.ekf.add_imu(self.imu.sample(t, tr["omega"], tr["force"]))
            if self.k % 10 == 0:
                self.ekf.add_heading(self.heading.measure(t, tr["yaw"]))
                fix = self.gnss.measure(t, self.antenna(tr))
                self.pending.append(tamper(fix) if tamper else fix)
            while self.pending and self.pending[0].receive_time <= t + 1e-9:
                self.ekf.add_gnss(self.pending.pop(0), now=t)
            if self.k % 10 == 0:
                est = self.ekf.estimate()
                self.log.append((t, est.position - tr["pos"][:2], est.position_cov,
                                 wrap_angle(est.yaw - tr["yaw"]), self.gnss.fix))

    def arrays(self):
        t = np.array([r[0] for r in self.log])
        err = np.array([r[1] for r in self.log])
        cov = np.array([r[2] for r in self.log])
        nees = np.einsum("ni,nij,nj->n", err, np.linalg.inv(cov), err)
        return t, err, cov, nees, np.array([r[3] for r in self.log]), [r[4] for r in self.log]


def test_transition_matrix_matches_finite_differences_of_the_mechanisation():
    kf = _InsFilter(EkfConfig())
    x0 = np.r_[3.0, -2.0, 1.2, -0.4, 0.2, -0.15, 2.5, 1e-3, -2e-3, 3e-3, 0.02, -0.03, 0.01]
    sample = (1e-3, 0.1, -0.2, 0.35, 0.8, -0.5, 9.6)

    def step(x):
        kf.x = x.reshape(-1, 1).copy()
        kf.predict_x([sample])
        return kf.x[:, 0].copy()

    step(x0)
    F = kf.F.copy()
    J = np.empty((N_STATES, N_STATES))
    for j in range(N_STATES):
        d = np.zeros(N_STATES)
        d[j] = 1e-6
        J[:, j] = (step(x0 + d) - step(x0 - d)) / 2e-6
    # F is linearised at the end of the step; the difference is second order in dt (1e-6).
    assert np.allclose(F, J, atol=2e-5)


@pytest.mark.parametrize("rows", [1, 2, 3])
def test_joseph_update_equals_filterpys_update(rows):
    """The hand-written update against filterpy's generic one on random states, covariances,
    Jacobians and noises (1, 2 or 3 measurement rows, as heading, GNSS and both fused)."""
    from filterpy.kalman import ExtendedKalmanFilter

    rng = np.random.default_rng(40 + rows)
    for _ in range(20):
        A = rng.normal(size=(N_STATES, N_STATES))
        P = A @ A.T * 10.0 ** rng.uniform(-4, 1) + 1e-6 * np.eye(N_STATES)
        x = rng.normal(size=(N_STATES, 1))
        H = rng.normal(size=(rows, N_STATES)) * (rng.random((rows, N_STATES)) < 0.5)
        r = 10.0 ** rng.uniform(-4, 0, rows)
        z, hx = rng.normal(size=(rows, 1)), rng.normal(size=(rows, 1))
        reference = ExtendedKalmanFilter(dim_x=N_STATES, dim_z=rows)
        reference.x, reference.P = x.copy(), P.copy()
        reference.update(z, HJacobian=lambda _x, H=H: H, Hx=lambda _x, hx=hx: hx, R=np.diag(r))
        ours = _InsFilter(EkfConfig())
        ours.x, ours.P = x.copy(), P.copy()
        assert ours.joseph_update(H, r.tolist(), (z - hx)[:, 0].tolist()) is None
        scale = np.abs(reference.P).max()
        # The same equations in another order (closed-form inverse, diagonal noise by columns):
        # equal to rounding.
        assert np.allclose(ours.x, reference.x, rtol=1e-9, atol=1e-9 * np.abs(reference.x).max())
        assert np.allclose(ours.P, reference.P, rtol=1e-9, atol=1e-9 * scale)
        # The update lowers the covariance: P_prior - P_post is positive semi-definite.
        assert np.linalg.eigvalsh(P - ours.P).min() > -1e-9 * scale


def test_a_gated_update_changes_nothing_and_returns_each_blocks_chi_square():
    """Blocks of 2 and 1 rows: the chi-squares are y_b' S_bb^-1 y_b of the prior's S, and a
    block above its gate leaves x and P as they were (the same arrays)."""
    rng = np.random.default_rng(7)
    A = rng.normal(size=(N_STATES, N_STATES))
    P = A @ A.T + np.eye(N_STATES)
    H = rng.normal(size=(3, N_STATES))
    r = [0.3, 0.2, 0.1]
    y = [1.5, -0.7, 2.0]
    S = H @ P @ H.T + np.diag(r)
    expected = [np.array(y[:2]) @ np.linalg.solve(S[:2, :2], y[:2]), y[2] ** 2 / S[2, 2]]
    kf = _InsFilter(EkfConfig())
    kf.x, kf.P = rng.normal(size=(N_STATES, 1)), P
    x_before, P_before = kf.x, kf.P
    chi = kf.joseph_update(H, r, y, [(2, math.inf), (1, 0.5 * expected[1])])
    assert np.allclose(chi, expected, rtol=1e-12)
    assert kf.x is x_before and kf.P is P_before
    # Both under their gates: the update applies.
    assert kf.joseph_update(H, r, y, [(2, 2 * expected[0]), (1, 2 * expected[1])]) is None
    assert kf.P is not P_before


@pytest.mark.parametrize("n", [1, 2, 3])
def test_closed_form_inverse_equals_linalg(n):
    from asvsim.navigation.ekf import _inverse

    rng = np.random.default_rng(n)
    for _ in range(50):
        A = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-3, 3)
        inv = np.array(_inverse(A.tolist()))
        assert np.allclose(inv @ A, np.eye(n), atol=1e-9 * np.linalg.cond(A))
    with pytest.raises(ZeroDivisionError):
        _inverse([[1.0, 2.0], [2.0, 4.0]])


def test_predicted_covariance_matches_monte_carlo_of_the_imu_errors():
    """At rest with no updates, the spread of 200 dead-reckoned runs matches the filter's P."""
    cfg = EkfConfig(noise_inflation=1.0)
    runs, n = 200, 2000  # 20 s
    final = []
    P = None
    for seed in range(runs):
        imu = Imu(cfg.imu_model, stream(seed, "sensors.imu"))
        ekf = NavEkf(cfg, FRAME)
        ekf.initialize(0.0, imu.sample(0.0, (0, 0, 0), (0, 0, G0)), HeadingMeasurement(0.0, 0.0, 0.01),
                       fallback_origin_xy=(0.0, 0.0))
        # Start from the truth with only the biases unknown (their stationary prior).
        ekf.kf.x[:, 0] = 0.0
        P0 = np.zeros((N_STATES, N_STATES))
        P0[7:10, 7:10] = np.eye(3) * cfg.imu_model.gyro_bias_sigma ** 2
        P0[10:12, 10:12] = np.eye(2) * cfg.imu_model.accel_bias_sigma ** 2
        ekf.kf.P = P0
        for k in range(1, n + 1):
            ekf.add_imu(imu.sample(k * 0.01, (0, 0, 0), (0, 0, G0)))
            if k % 10 == 0:
                ekf._flush()  # the loop's 10 Hz batches
        final.append(ekf.kf.x[:, 0].copy())
        P = ekf.kf.P
    final = np.array(final)
    for i in (0, 1, 2, 3, ROLL, PITCH, YAW):
        ratio = final[:, i].var() / P[i, i]
        # Sample variance of 200 draws: 95 % within about +-20 %.
        assert 0.7 < ratio < 1.4, (i, ratio)


@pytest.fixture(scope="module")
def eight():
    gnss = GnssConfig(**QUIET, scheduled_outages=((150.0, 30.0),), scheduled_glitches=((250.05, 5.0, 0.0),))
    rig = Rig(seed=3, gnss=gnss)
    rig.run_to(300.0)
    return rig


def test_figure_eight_accuracy_and_consistency(eight):
    t, err, cov, nees, yaw_err, fix = eight.arrays()
    fixed = np.array([f is FixType.FIXED for f in fix]) & (t > 10.0)
    rms = math.sqrt(np.mean(np.sum(err[fixed] ** 2, axis=1)))
    assert rms < 0.03
    assert math.degrees(math.sqrt(np.mean(yaw_err ** 2))) < 1.0
    # Average NEES over snapshots 5 s apart (errors decorrelate within seconds) in its 95 % band.
    snap = np.nonzero(fixed)[0][::50]
    lo, hi = chi2.ppf([0.025, 0.975], 2 * snap.size) / snap.size
    assert lo < nees[snap].mean() < hi, (nees[snap].mean(), lo, hi)


def test_outage_grows_the_covariance_honestly_and_recovers(eight):
    t, err, cov, nees, _, fix = eight.arrays()
    during = (t >= 150.1) & (t < 180.0)
    trace = cov[during, 0, 0] + cov[during, 1, 1]
    assert np.all(np.diff(trace) > 0)
    assert trace[-1] > 100 * trace[0]
    # The error stays inside the covariance's 99.9 % region throughout.
    assert np.all(nees[during] < chi2.ppf(0.999, 2))
    # Back within 0.10 m no later than 5 s after RTK fixed returns.
    back = np.nonzero((t > 180.0) & np.array([f is FixType.FIXED for f in fix]))[0][0]
    window = (t >= t[back] + 5.0) & (t < 240.0)
    assert np.all(np.hypot(err[window, 0], err[window, 1]) < 0.10)


def test_glitch_is_gated_and_barely_moves_the_estimate(eight):
    t, err, *_ = eight.arrays()
    around = (t > 249.0) & (t < 252.0)
    assert np.max(np.hypot(err[around, 0], err[around, 1])) < 0.2
    assert eight.ekf.rejections["gnss: gated"] >= 1


def test_gate_lockout_recovers_from_a_persistent_jump():
    rig = Rig(seed=4)
    rig.run_to(30.0)
    jump = FRAME.to_geodetic(1.0, 0.0, 0.0)
    base = FRAME.to_geodetic(0.0, 0.0, 0.0)

    def moved(fix):  # the base station moved by 1 m east: every later fix is shifted
        return type(fix)(fix.time, fix.receive_time, fix.fix, fix.latitude_deg + (jump[0] - base[0]),
                         fix.longitude_deg + (jump[1] - base[1]), fix.height_m, fix.h_acc_m)

    rig.run_to(40.0, tamper=moved)
    t, err, *_ = rig.arrays()
    assert rig.ekf.accepted["gnss_reset"] >= 1
    late = t > 36.0
    assert np.all(np.abs(err[late, 0] - 1.0) < 0.1)


@pytest.mark.parametrize("broken", ["nan_in_position_variance", "singular_heading_innovation"])
def test_an_update_that_would_make_the_state_non_finite_is_not_applied(broken, caplog):
    """A NaN in P's position block, or a heading innovation covariance of exactly zero: the
    update is refused, logged and counted, and x and P stay the arrays they were."""
    rig = Rig(seed=6)
    rig.run_to(3.0)
    ekf = rig.ekf
    ekf._flush()
    P = ekf.kf.P.copy()
    if broken == "nan_in_position_variance":
        P[0, 0] = math.nan
        add, item = ekf.add_gnss, rig.gnss.measure(ekf.imu_time, rig.antenna(figure_eight(ekf.imu_time)))
    else:
        # S = P_yy + 2 P_yo + P_oo + sigma^2 = 0 exactly for the reading's yaw + offset
        sigma = 2.0 ** -7
        P[YAW, :] = P[:, YAW] = P[HOFF, :] = P[:, HOFF] = 0.0
        P[YAW, YAW], P[HOFF, HOFF] = 0.25, -(0.25 + sigma ** 2)
        t = ekf.imu_time + 0.01
        ekf.add_imu(rig.imu.sample(t, figure_eight(t)["omega"], figure_eight(t)["force"]))
        ekf._flush()
        add, item = ekf.add_heading, HeadingMeasurement(t, 0.0, sigma)
    ekf.kf.P = P
    x_before = ekf.kf.x
    with caplog.at_level("ERROR", logger="asvsim.navigation.ekf"):
        add(item)
        if broken == "singular_heading_innovation":   # the reading waits for its epoch's fix
            ekf._fuse(heading=ekf._pending_heading)
    assert ekf.rejections["non-finite update"] == 1
    assert ekf.kf.x is x_before and ekf.kf.P is P
    assert any("non-finite" in r.getMessage() for r in caplog.records)


def test_wrong_datum_nan_and_disordered_inputs_are_rejected_and_logged(caplog):
    rig = Rig(seed=5)
    rig.run_to(5.0)
    ekf = rig.ekf
    x0, P0 = ekf.kf.x.copy(), ekf.kf.P.copy()
    t = ekf.imu_time
    tr = figure_eight(t)
    good = rig.gnss.measure(t - 0.05, rig.antenna(tr))
    bad = [
        (ekf.add_imu, ImuSample(t + 0.01, (math.nan, 0.0, 0.0), (0.0, 0.0, G0)), "imu: non-finite"),
        (ekf.add_imu, ImuSample(t + 0.01, (0.0, 0.0, 0.0), (math.inf, 0.0, G0)), "imu: non-finite"),
        (ekf.add_imu, ImuSample(t - 0.01, (0.0, 0.0, 0.0), (0.0, 0.0, G0)), "imu: out of order"),
        (ekf.add_imu, None, "imu: malformed"),
        (ekf.add_imu, ImuSample(t + 0.01, (0.0, 0.0), (0.0, 0.0, G0)), "imu: malformed"),
        (ekf.add_heading, HeadingMeasurement(t, math.nan, 0.01), "heading: non-finite"),
        (ekf.add_heading, HeadingMeasurement(t - 1.0, 0.0, 0.01), "heading: out of order"),
        (ekf.add_heading, HeadingMeasurement(t + 1.0, 0.0, 0.01), "heading: future"),
        (ekf.add_heading, None, "heading: missing"),
        (ekf.add_gnss, dataclasses.replace(good, datum="NAD27"), "gnss: wrong datum"),
        (ekf.add_gnss, dataclasses.replace(good, latitude_deg=math.nan), "gnss: non-finite"),
        (ekf.add_gnss, dataclasses.replace(good, h_acc_m=-1.0), "gnss: non-finite"),
        (ekf.add_gnss, dataclasses.replace(good, time=t - 3.0), "gnss: out of order"),
        (ekf.add_gnss, dataclasses.replace(good, time=t + 1.0), "gnss: future"),
        (ekf.add_gnss, None, "gnss: missing"),
        (ekf.add_imu, ImuSample(t + 10.0, (0.0, 0.0, 0.0), (0.0, 0.0, G0)), "imu: time jump"),
        (ekf.add_heading, (t, 0.0, 0.01), "heading: malformed"),  # a bare tuple: no attributes
        (ekf.add_heading, HeadingMeasurement(t, "north", 0.01), "heading: malformed"),
        (ekf.add_gnss, object(), "gnss: malformed"),
        (ekf.add_gnss, dataclasses.replace(good, h_acc_m="0.01"), "gnss: malformed"),
        (lambda m: ekf.add_gnss(m, now=math.nan), good, "gnss: non-finite"),
        (lambda m: ekf.add_gnss(m, now="later"), good, "gnss: malformed"),
        (lambda m: ekf.add_gnss(m, now=t + 2.0), dataclasses.replace(good, time=t + 1.0), "gnss: future"),
    ]
    with caplog.at_level("WARNING", logger="asvsim.navigation.ekf"):
        for add, item, key in bad:
            before = ekf.rejections[key]
            assert add(item) is False, key
            assert ekf.rejections[key] == before + 1, key
    assert len([r for r in caplog.records if "rejected" in r.getMessage()]) == len(bad)
    assert np.array_equal(ekf.kf.x, x0) and np.array_equal(ekf.kf.P, P0)
    assert ekf.imu_time == t  # the time jump did not move the clock
    # A stale fix (older than max_latency_s) is refused too, and the filter still works after.
    stale = NavEkf(EkfConfig(max_latency_s=0.02), FRAME, gnss_lever_arm=LEVER)
    stale.initialize(0.0, rig.imu.sample(0.0, (0, 0, 0), (0, 0, G0)), HeadingMeasurement(0.0, 0.0, 0.01),
                     fallback_origin_xy=(0.0, 0.0))
    for k in range(1, 11):
        assert stale.add_imu(rig.imu.sample(0.01 * k, (0, 0, 0), (0, 0, G0)))
    assert stale.add_gnss(dataclasses.replace(good, time=0.05)) is False
    assert stale.rejections["gnss: stale"] == 1
    rig.run_to(8.0)
    assert np.all(np.isfinite(ekf.kf.x)) and ekf.accepted["gnss"] > 50


@pytest.mark.parametrize("ahead_s", [10.0, 1e6])
def test_one_sample_stamped_far_ahead_is_refused_and_the_filter_keeps_tracking(ahead_s, caplog):
    rig = Rig(seed=7)
    rig.run_to(5.0)
    ekf = rig.ekf
    t = ekf.imu_time
    with caplog.at_level("WARNING", logger="asvsim.navigation.ekf"):
        assert ekf.add_imu(ImuSample(t + ahead_s, (0.0, 0.0, 0.0), (0.0, 0.0, G0))) is False
    assert ekf.imu_time == t
    assert any("time jump" in r.getMessage() for r in caplog.records)
    rig.run_to(20.0)  # the real samples carry on from t
    assert ekf.rejections["imu: time jump"] == 1 and ekf.rejections["imu: out of order"] == 0
    assert ekf.accepted["imu_gap"] == 0
    times, err, *_ = rig.arrays()
    assert ekf.imu_time == pytest.approx(20.0)
    assert np.all(np.hypot(*err[times > 5.0].T) < 0.1)


def test_a_genuine_imu_gap_is_bridged_with_a_covariance_that_covers_it():
    rig = Rig(seed=8)
    rig.run_to(20.0)
    sigma_before = math.sqrt(np.trace(rig.ekf.estimate().position_cov))
    rig.k += 200  # 2 s in which no sensor reports (a logger pause); then the stream resumes
    rig.run_to(30.0)
    ekf = rig.ekf
    # The first sample after the gap is refused as a jump; the second confirms the new time base.
    assert ekf.rejections["imu: time jump"] == 1 and ekf.accepted["imu_gap"] == 1
    times, err, cov, nees, *_ = rig.arrays()
    first = np.nonzero(times > 22.0)[0][0]
    # The 2 s of unknown motion show in the covariance (0.5 m/s^2 x (2 s)^2 / 2 = 1 m per axis)...
    assert math.sqrt(np.trace(cov[first])) > 10.0 * sigma_before
    # ... which covers the error, and fixes and headings bring the filter back.
    assert nees[first] < chi2.ppf(0.999, 2)
    assert np.all(np.hypot(*err[times > 25.0].T) < 0.1)
    assert np.all(nees[times > 25.0] < chi2.ppf(0.9999, 2))


def test_heading_updates_wrap_across_pi():
    rig = Rig(seed=6)
    rig.run_to(2.0)
    ekf = rig.ekf
    for t in (2.01, 2.02):
        tr = figure_eight(t)
        ekf.add_imu(rig.imu.sample(t, tr["omega"], tr["force"]))
        ekf.estimate()  # the held 2.0 s reading is fused on the way
    ekf.kf.x[YAW, 0] = math.pi - 0.01
    ekf.kf.x[HOFF, 0] = 0.0
    before = ekf.accepted["heading"]
    assert ekf.add_heading(HeadingMeasurement(2.02, -math.pi + 0.01, 0.02))
    tr = figure_eight(2.03)
    ekf.add_imu(rig.imu.sample(2.03, tr["omega"], tr["force"]))
    ekf.estimate()  # propagating past 2.02 fuses the held reading
    assert ekf.accepted["heading"] == before + 1
    # The innovation was +0.02 rad, not -2 pi + 0.02: the yaw moved across pi, stays wrapped.
    yaw = float(ekf.kf.x[YAW, 0])
    assert -math.pi < yaw <= math.pi
    assert abs(wrap_angle(yaw - math.pi)) < 0.03
