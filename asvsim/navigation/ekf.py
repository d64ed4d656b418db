"""Navigation EKF on filterpy: IMU-driven prediction, heading and RTK GNSS updates.

State (13): the IMU point's horizontal position p = (x, y) ENU [m] and velocity v [m/s], the
body attitude as ZYX Euler angles (roll, pitch, yaw) [rad], the gyro bias (3) [rad/s], the
horizontal accelerometer bias (2) [m/s^2] and the heading source's offset [rad] (a random
constant: a compass's residual deviation would otherwise pull the yaw, and through the GNSS
lever arm the position, off by more than their covariance admits). Navigating the IMU point
(not the hull's origin) makes the mechanisation exact: no lever-arm angular-acceleration
terms enter the prediction.
The output (``NavEstimate``) is moved to the body origin with the IMU lever arm.

Prediction (each IMU sample, ``dt`` since the previous one; docs/sensors_estimation.md):
    w = gyro - b_g,  f = accel - (b_ax, b_ay, 0)
    roll'  = w_x + (w_y sin(roll) + w_z cos(roll)) tan(pitch)
    pitch' = w_y cos(roll) - w_z sin(roll)
    yaw'   = (w_y sin(roll) + w_z cos(roll)) / cos(pitch)
    a_xy   = rows 0, 1 of R(roll, pitch, yaw) f     (gravity has no horizontal part)
    p' = v, v' = a_xy;  biases: first-order Gauss-Markov (the IMU model's time constants).
Samples are buffered (about 1 us each) and integrated in plain floats, and the covariance is
propagated once per batch, when a measurement or an estimate is needed (10 Hz in the loop),
with the transition matrix of the batch:
    F = I + A T + (A T)^2 / 2,  Q = Qc T,
A being the Jacobian of the model at the batch's mean inputs. Over T <= 0.1 s the inputs barely
change, so this matches per-sample propagation to second order at a tenth of the cost; the
(A Qc + Qc A^T) T^2 / 2 and A Qc A^T T^3 / 3 terms of Q changed the Monte Carlo check of P
(tests) by under 0.1 % and are left out. ``predict_x`` integrates the batch and refreshes ``F``
and ``Q`` of filterpy's ``ExtendedKalmanFilter``; ``predict`` is filterpy's without its copies of
the prior.

Updates (``_InsFilter.joseph_update``: the Joseph-form update of filterpy's ``update``, with the
diagonal noise applied by columns, the at most 3 x 3 innovation covariance inverted in closed
form and the gate tested before the state changes; innovations wrapped for yaw):
- GNSS: antenna position = p + (R l_ant)_xy; R = h_acc^2 I. A fix applies to the last
  propagated state; if that is later than the fix, the prediction is back-dated by the
  difference with the velocity and yaw rate. In the loop a fix's epoch is a propagation epoch
  (10 Hz), so latency costs nothing: the fix arrives a few IMU samples late and updates the
  state at its own time, before those samples are integrated.
- Heading: yaw + offset, R = sigma^2.
A heading reading and the GNSS fix of the same epoch go into one update (the fix arrives a
latency later; the reading waits for it, or is fused alone before the state moves on), which
halves the number of updates: ``estimate()`` may therefore not yet include the current
epoch's heading reading. Each measurement is chi-square gated (``gate_probability``) on its own
block of the innovation covariance. ``gate_reset_after`` consecutive
rejected GNSS fixes mean the filter, not the receiver, is wrong (e.g. after a long outage): the
position covariance is inflated by the innovation and the fix accepted. When the fix state
improves (single -> float -> fixed), the position error the filter absorbed from the worse,
correlated state is uncertain at that state's accuracy: its variance is added to the position
covariance so the better fix is not gated away.

Bad input (malformed or non-finite messages, missing messages, time running backwards, an IMU
time jump beyond ``max_imu_gap_s``, a fix from the future or too old, a GNSS datum other than
``expected_datum``, no fix) is rejected with a logged reason (logger ``asvsim.navigation.ekf``) and
counted in ``rejections``; the filter is left as it was. A genuine IMU gap (confirmed by two
consecutive samples on the new time base) is bridged at constant velocity with the unknown motion
added to the covariance.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from asvsim.core.frames import into_axes_xy, rotate_xy, rotation_zyx, wrap_angle
from asvsim.navigation.config import EkfConfig
from asvsim.core.geo import LocalFrame
from asvsim.sensors.gnss import FixType, GnssFix
from asvsim.sensors.imu import HeadingMeasurement, ImuSample

log = logging.getLogger(__name__)

X, Y, VX, VY, ROLL, PITCH, YAW, BGX, BGY, BGZ, BAX, BAY, HOFF = range(13)
N_STATES = 13




@dataclass(frozen=True, eq=False)
class NavEstimate:
    """The navigation solution at ``time`` [s], for the body origin.

    position (2,) ENU [m]; yaw [rad] ENU (0 east, CCW), wrapped to (-pi, pi]; velocity_world (2,)
    ENU [m/s] over ground; nu (3,) body [u, v, r] (surge, sway [m/s] in the yaw frame, yaw rate
    [rad/s]); position_cov (2, 2) [m^2]; yaw_var [rad^2]; roll, pitch [rad].
    """

    time: float
    position: np.ndarray
    yaw: float
    velocity_world: np.ndarray
    nu: np.ndarray
    position_cov: np.ndarray
    yaw_var: float
    roll: float = 0.0
    pitch: float = 0.0


def _chi2_gate(dof: int, probability: float) -> float:
    return float(chi2.ppf(probability, dof))


class _InsFilter(ExtendedKalmanFilter):
    """filterpy EKF whose ``predict_x`` integrates a batch of buffered IMU samples."""

    def __init__(self, cfg: EkfConfig) -> None:
        super().__init__(dim_x=N_STATES, dim_z=2)
        imu = cfg.imu_model
        k = cfg.noise_inflation
        self._tau_g = imu.gyro_bias_tau_s
        self._tau_a = imu.accel_bias_tau_s
        self._qg = (k * imu.gyro_noise_density) ** 2
        self._qa = (k * imu.accel_noise_density) ** 2
        self._qbg = 2.0 * imu.gyro_bias_sigma ** 2 / self._tau_g
        self._qba = 2.0 * imu.accel_bias_sigma ** 2 / self._tau_a
        self._A = np.zeros((N_STATES, N_STATES))
        self._A[X, VX] = self._A[Y, VY] = 1.0
        for i in (BGX, BGY, BGZ):
            self._A[i, i] = -1.0 / self._tau_g
        for i in (BAX, BAY):
            self._A[i, i] = -1.0 / self._tau_a
        self._Qc = np.zeros((N_STATES, N_STATES))
        self._Qc[VX, VX] = self._Qc[VY, VY] = self._qa
        for i in (BGX, BGY, BGZ):
            self._Qc[i, i] = self._qbg
        for i in (BAX, BAY):
            self._Qc[i, i] = self._qba
        self.rate_body = (0.0, 0.0, 0.0)  # last bias-corrected gyro [rad/s], for outputs

    def predict_x(self, u=()) -> None:
        """Integrate the buffered samples ``u`` [(dt, gx, gy, gz, fx, fy, fz), ...]; refresh F, Q."""
        px, py, vx, vy, ph, th, ps, bgx, bgy, bgz, bax, bay, hoff = self.x[:, 0].tolist()
        sin, cos = math.sin, math.cos
        total = swx = swy = swz = sfx = sfy = sfz = 0.0
        wx = wy = wz = 0.0
        for dt, g0, g1, g2, a0, a1, a2 in u:
            wx, wy, wz = g0 - bgx, g1 - bgy, g2 - bgz
            fx, fy = a0 - bax, a1 - bay
            sr, cr, sp, cp, sy, cy = sin(ph), cos(ph), sin(th), cos(th), sin(ps), cos(ps)
            # Horizontal acceleration: rows 0, 1 of R f (ZYX), gravity being vertical.
            g1r = cr * fy - sr * a2
            g2r = sr * fy + cr * a2
            h0 = cp * fx + sp * g2r
            ax = cy * h0 - sy * g1r
            ay = sy * h0 + cy * g1r
            px += (vx + 0.5 * ax * dt) * dt
            py += (vy + 0.5 * ay * dt) * dt
            vx += ax * dt
            vy += ay * dt
            s = wy * sr + wz * cr
            ph += (wx + s * sp / cp) * dt
            th += (wy * cr - wz * sr) * dt
            ps += s / cp * dt
            total += dt
            swx += wx * dt
            swy += wy * dt
            swz += wz * dt
            sfx += fx * dt
            sfy += fy * dt
            sfz += a2 * dt
        ps = wrap_angle(ps)
        self.x[:, 0] = (px, py, vx, vy, ph, th, ps, bgx, bgy, bgz, bax, bay, hoff)
        self.rate_body = (wx, wy, wz)
        if total <= 0.0:
            self.F = self._I
            self.Q = np.zeros((N_STATES, N_STATES))
            return
        self._refresh_transition(total, (swx / total, swy / total, swz / total),
                                 (sfx / total, sfy / total, sfz / total))

    def predict(self, u=()) -> None:
        """x, F, Q <- the batch ``u`` (``predict_x``); P <- F P F^T + Q.

        filterpy's ``predict`` without its copies of the prior (nothing here reads them).
        """
        self.predict_x(u)
        self.P = self.F.dot(self.P).dot(self.F.T) + self.Q

    def joseph_update(self, H: np.ndarray, r, y, gates=None) -> list[float] | None:
        """The Kalman update with Jacobian ``H`` (p, 13), diagonal noise ``r`` (p variances) and
        innovation ``y`` (p floats, z - h(x), angles wrapped), p <= 3; x, P <- the posterior.

        K = P H^T S^-1 with S = H P H^T + diag(r), and the Joseph form
        P = (I - K H) P (I - K H)^T + K diag(r) K^T, which stays symmetric positive definite
        under rounding. S (at most 3 x 3) is inverted in closed form on floats
        (ZeroDivisionError if it is exactly singular). ``gates``:
        consecutive (rows, threshold) blocks of y (one or two rows each); each block's chi-square
        y_b' S_bb^-1 y_b is computed first, and if one exceeds its threshold, or is not finite,
        nothing is updated and the chi-squares are returned (NaN for each if S^-1 is not finite).
        None when the update was applied.
        """
        P = self.P
        p = len(r)
        PHT = P.dot(H.T)
        S = H.dot(PHT).tolist()
        for i in range(p):
            S[i][i] += r[i]
        if gates is not None:
            chi = _block_chi_squares(S, y, gates)
            if any(not c <= g for c, (_, g) in zip(chi, gates, strict=True)):   # NaN fails too
                return chi
        S_inv = _inverse(S)
        # With P and y finite, only the inverse can make the posterior non-finite.
        if not math.isfinite(sum(v for row in S_inv for v in row)):
            return [math.nan] * (len(gates) if gates is not None else 1)
        K = PHT.dot(np.array(S_inv))
        self.x = self.x + K.dot(np.array(y).reshape(p, 1))
        I_KH = self._I - K.dot(H)
        self.P = I_KH.dot(P).dot(I_KH.T) + (K * r).dot(K.T)
        return None

    # Entries of A that depend on the state and inputs, in the order _refresh_transition lists them.
    _ROWS = np.array([VX, VX, VX, VY, VY, VY, VX, VX, VY, VY, ROLL, ROLL, PITCH, YAW, YAW]
                     + [ROLL] * 3 + [PITCH] * 3 + [YAW] * 3)
    _COLS = np.array([ROLL, PITCH, YAW, ROLL, PITCH, YAW, BAX, BAY, BAX, BAY, ROLL, PITCH, ROLL, ROLL, PITCH]
                     + [BGX, BGY, BGZ] * 3)
    _EE_ROWS = np.array([ROLL, ROLL, ROLL, PITCH, PITCH, PITCH, YAW, YAW, YAW])
    _EE_COLS = np.array([ROLL, PITCH, YAW] * 3)

    def _refresh_transition(self, T: float, w, f) -> None:
        """F and Q over a batch of length T [s] at mean corrected rates w and specific force f.

        A's entries are computed in floats and written with one fancy-index assignment (numpy's
        per-call overhead, not arithmetic, is the cost at this size).
        """
        ph, th, ps = self.x[ROLL:YAW + 1, 0].tolist()
        _, _, dax, day = rotate_xy(ph, th, ps, f[0], f[1], f[2])
        sr, cr = math.sin(ph), math.cos(ph)
        sp, cp = math.sin(th), math.cos(th)
        sy, cy = math.sin(ps), math.cos(ps)
        tp = sp / cp
        s = w[1] * sr + w[2] * cr
        c = w[1] * cr - w[2] * sr
        # Euler-rate matrix E (angle rates = E w); the gyro bias enters the angles as -E.
        e01, e02, e11, e12, e21, e22 = sr * tp, cr * tp, cr, -sr, sr / cp, cr / cp
        A = self._A
        A[self._ROWS, self._COLS] = (
            *dax, *day,
            -cy * cp, -(cy * sp * sr - sy * cr), -sy * cp, -(sy * sp * sr + cy * cr),  # -R[:2, :2]
            c * tp, s / cp ** 2, -s, c / cp, s * sp / cp ** 2,
            -1.0, -e01, -e02, 0.0, -e11, -e12, 0.0, -e21, -e22)
        q = self._qg  # attitude noise: q E E^T
        ee00 = 1.0 + e01 * e01 + e02 * e02
        ee01 = e01 * e11 + e02 * e12
        ee02 = e01 * e21 + e02 * e22
        ee11 = e11 * e11 + e12 * e12
        ee12 = e11 * e21 + e12 * e22
        ee22 = e21 * e21 + e22 * e22
        Qc = self._Qc
        Qc[self._EE_ROWS, self._EE_COLS] = (q * ee00, q * ee01, q * ee02, q * ee01, q * ee11, q * ee12,
                                            q * ee02, q * ee12, q * ee22)
        AT = A * T
        self.F = self._I + AT + 0.5 * (AT @ AT)
        self.Q = Qc * T


class NavEkf:
    """The navigation filter: feed ``add_imu``, ``add_heading``, ``add_gnss``; read ``estimate()``.

    frame: the world's LocalFrame (GNSS latitude/longitude -> ENU).
    imu_lever_arm, gnss_lever_arm: (3,) positions of the IMU and the GNSS antenna in the body
    frame FLU relative to the body origin [m].
    """

    def __init__(self, cfg: EkfConfig, frame: LocalFrame, imu_lever_arm=(0.0, 0.0, 0.0),
                 gnss_lever_arm=(0.0, 0.0, 0.0)) -> None:
        self.cfg = cfg
        self.frame = frame
        self.imu_lever = _vector3("imu_lever_arm", imu_lever_arm)
        self.gnss_lever = _vector3("gnss_lever_arm", gnss_lever_arm)
        self._antenna_from_imu = self.gnss_lever - self.imu_lever
        # the per-epoch code computes on plain floats (numpy scalars cost ~3x per operation)
        self._imu_lever_floats = tuple(self.imu_lever.tolist())
        self._antenna_floats = tuple(self._antenna_from_imu.tolist())
        self.kf = _InsFilter(cfg)
        self._gate2 = _chi2_gate(2, cfg.gate_probability)
        self._gate1 = _chi2_gate(1, cfg.gate_probability)
        self._buffer: list[tuple] = []  # (dt, gyro (3), accel (3)) since the last propagation
        self.time = math.nan  # time of the propagated state [s]
        self._imu_time = math.nan  # time of the latest IMU sample [s]
        self._jump_time = math.nan  # time of the last sample rejected as a time jump [s]
        self.initialized = False
        self._last_gnss_time = -math.inf
        self._last_heading_time = -math.inf
        self._last_h_acc = math.inf
        self._gnss_rejected_in_row = 0
        self._pending_heading: HeadingMeasurement | None = None
        self.rejections: Counter = Counter()
        self.accepted: Counter = Counter()

    # ----------------------------------------------------------------- initialisation
    def initialize(self, time: float, imu: ImuSample, heading: HeadingMeasurement,
                   gnss: GnssFix | None = None, fallback_origin_xy=None) -> None:
        """Start the filter at ``time`` [s] from one sample of each sensor.

        Roll and pitch come from the accelerometer (gravity at rest), yaw from the heading
        source, the position from the GNSS fix (moved from the antenna to the IMU). Without a
        usable fix, ``fallback_origin_xy`` (ENU, m) is used with ``fallback_position_sigma_m``.
        """
        cfg = self.cfg
        fx, fy, fz = imu.accel
        values = (time, fx, fy, fz, heading.yaw, heading.sigma)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"initialize: non-finite input {values}")
        roll = math.atan2(fy, fz)
        pitch = math.atan2(-fx, math.hypot(fy, fz))
        yaw = wrap_angle(heading.yaw)
        R = rotation_zyx(roll, pitch, yaw)
        if gnss is not None and self._gnss_problem(gnss, time) is None:
            e, n, _ = self.frame.to_enu(gnss.latitude_deg, gnss.longitude_deg, gnss.height_m)
            p = np.array([float(e), float(n)]) - (R @ self._antenna_from_imu)[:2]
            pos_sigma = gnss.h_acc_m
            self._last_h_acc = gnss.h_acc_m
            self._last_gnss_time = gnss.time
        elif fallback_origin_xy is not None:
            p = _vector2("fallback_origin_xy", fallback_origin_xy) + (R @ self.imu_lever)[:2]
            pos_sigma = cfg.fallback_position_sigma_m
        else:
            raise ValueError("initialize: no usable GNSS fix and no fallback_origin_xy")
        imu_model = cfg.imu_model
        bg_sigma = (imu_model.gyro_bias_sigma if cfg.initial_gyro_bias_sigma_deg_h is None
                    else math.radians(cfg.initial_gyro_bias_sigma_deg_h) / 3600.0)
        kf = self.kf
        kf.x[:, 0] = (p[0], p[1], 0.0, 0.0, roll, pitch, yaw, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        offset_var = math.radians(cfg.heading_offset_sigma_deg) ** 2
        tilt = math.radians(cfg.initial_tilt_sigma_deg)
        kf.P = np.diag([pos_sigma ** 2] * 2 + [cfg.initial_velocity_sigma_m_s ** 2] * 2
                       + [tilt ** 2] * 2 + [heading.sigma ** 2 + offset_var] + [bg_sigma ** 2] * 3
                       + [imu_model.accel_bias_sigma ** 2] * 2 + [offset_var])
        # yaw = reading - offset: the two start anti-correlated.
        kf.P[YAW, HOFF] = kf.P[HOFF, YAW] = -offset_var
        self.time = self._imu_time = float(time)
        self._buffer = []
        self._pending_heading = None
        self.initialized = True

    # ----------------------------------------------------------------- prediction
    def add_imu(self, sample: ImuSample) -> bool:
        """Buffer one IMU sample (propagated lazily). False (logged) if rejected."""
        try:
            t = sample.time
            g0, g1, g2 = sample.gyro
            a0, a1, a2 = sample.accel
            # One sum is finite iff every term is: a single check on the hot path.
            finite = math.isfinite(t + g0 + g1 + g2 + a0 + a1 + a2)
        except (AttributeError, TypeError, ValueError):
            return self._reject("imu", "malformed", f"sample {sample!r}", math.nan)
        if not finite:
            return self._reject("imu", "non-finite", f"sample {sample}", t)
        if not self.initialized:
            return self._reject("imu", "not initialised", "filter not initialised", t)
        dt = t - self._imu_time
        if dt <= 0.0:
            return self._reject("imu", "out of order", f"time {t!r} not after the last one", t)
        if dt > self.cfg.max_imu_gap_s:
            since_jump = t - self._jump_time
            if not 0.0 < since_jump <= self.cfg.max_imu_gap_s:
                self._jump_time = t
                return self._reject("imu", "time jump", f"{dt:.6g} s after the last sample "
                                    f"(max {self.cfg.max_imu_gap_s} s); the clock stays at {self._imu_time!r}", t)
            # Two consecutive samples on the new time base: a genuine gap, not a bad stamp.
            self._bridge_gap(self._jump_time)
            dt = since_jump
        self._jump_time = math.nan
        self._imu_time = t
        self._buffer.append((dt, g0, g1, g2, a0, a1, a2))
        if len(self._buffer) >= self.cfg.max_batch:
            self._flush()
        return True

    def _flush(self) -> None:
        """Propagate state and covariance through the buffered IMU samples.

        A heading reading held for this epoch is fused first (it belongs to the current state).
        """
        if not self._buffer:
            return
        if self._pending_heading is not None:
            self._fuse(heading=self._pending_heading)
        self.time = self._imu_time
        self.kf.predict(u=self._buffer)
        self._buffer = []
        P = self.kf.P
        self.kf.P = 0.5 * (P + P.T)

    def _bridge_gap(self, t_end: float) -> None:
        """Move the filter across an IMU gap to ``t_end`` [s] without inertial data.

        Constant velocity, attitude and biases held; the unknown motion enters the covariance as a
        random constant horizontal acceleration (sigma_a) and yaw rate (sigma_r) over the gap G:
        position += sigma_a^2 G^4 / 4, velocity += sigma_a^2 G^2 (correlated G^3 / 2), yaw +=
        (sigma_r G)^2, capped at the variance of a uniform angle, pi^2 / 3. Roll and pitch (a
        boat's are bounded, not drifting) get the initial tilt variance again: a tilt error the
        filter trusted would turn gravity into a horizontal acceleration.
        """
        self._flush()
        cfg = self.cfg
        gap = t_end - self.time
        log.warning("t=%s: IMU gap of %.3f s bridged at constant velocity", t_end, gap)
        self.accepted["imu_gap"] += 1
        kf = self.kf
        F = np.eye(N_STATES)
        F[X, VX] = F[Y, VY] = gap
        kf.x = F @ kf.x
        qa = cfg.gap_accel_sigma_m_s2 ** 2
        Q = np.zeros((N_STATES, N_STATES))
        for p, v in ((X, VX), (Y, VY)):
            Q[p, p] = qa * gap ** 4 / 4.0
            Q[p, v] = Q[v, p] = qa * gap ** 3 / 2.0
            Q[v, v] = qa * gap ** 2
        Q[YAW, YAW] = min((math.radians(cfg.gap_yaw_rate_sigma_deg_s) * gap) ** 2, math.pi ** 2 / 3.0)
        Q[ROLL, ROLL] = Q[PITCH, PITCH] = math.radians(cfg.initial_tilt_sigma_deg) ** 2
        kf.P = F @ kf.P @ F.T + Q
        self.time = self._imu_time = t_end

    @property
    def imu_time(self) -> float:
        """Time of the latest accepted IMU sample [s] (the filter's time once flushed)."""
        return self._imu_time

    # ----------------------------------------------------------------- updates
    def add_heading(self, m: HeadingMeasurement | None) -> bool:
        """Take one heading reading. False (logged) if it is invalid.

        A reading at the propagated state's epoch is held and fused in one update with that
        epoch's GNSS fix (which arrives a latency later), or alone before the state is propagated
        further; an older reading is fused at once. A gated reading is logged and counted
        (``rejections["heading: gated"]``) when fused.
        """
        if m is None:
            return self._reject("heading", "missing", "no message", math.nan)
        try:
            valid = math.isfinite(m.time) and math.isfinite(m.yaw) and math.isfinite(m.sigma) and m.sigma > 0
        except (AttributeError, TypeError, ValueError):
            return self._reject("heading", "malformed", f"message {m!r}", math.nan)
        if not valid:
            return self._reject("heading", "non-finite", f"message {m}", m.time)
        if not self.initialized:
            return self._reject("heading", "not initialised", "filter not initialised", m.time)
        if m.time <= self._last_heading_time:
            return self._reject("heading", "out of order", f"time {m.time!r} not after the last one", m.time)
        if m.time > self.imu_time + 1e-9:
            return self._reject("heading", "future", f"time {m.time!r} ahead of the IMU", m.time)
        self._last_heading_time = m.time
        self._flush()
        if m.time >= self.time - 1e-9:
            self._pending_heading = m
        else:
            self._fuse(heading=m)
        return True

    def add_gnss(self, msg: GnssFix | None, now: float | None = None) -> bool:
        """Fuse one GNSS fix received at ``now`` [s] (default: the latest IMU time). False if rejected."""
        if msg is None:
            return self._reject("gnss", "missing", "no message", math.nan)
        if not self.initialized:
            return self._reject("gnss", "not initialised", "filter not initialised", getattr(msg, "time", math.nan))
        now = self.imu_time if now is None else now
        try:
            problem = self._gnss_problem(msg, now)
        except (AttributeError, TypeError, ValueError):
            return self._reject("gnss", "malformed", f"message {msg!r} (now={now!r})", math.nan)
        if problem is not None:
            return self._reject("gnss", problem[0], problem[1], msg.time,
                                level=logging.DEBUG if problem[0] == "no fix" else logging.WARNING)
        self._last_gnss_time = msg.time
        # Update the last propagated state, not a freshly flushed one: with the fix's epoch on a
        # propagation epoch (10 Hz GNSS and heading share their epochs) the fix arrives a few
        # IMU samples late and applies to the state at its own time exactly (lag 0), with no
        # extra batch propagation. Otherwise the prediction is back-dated by the lag.
        if self.time < msg.time:
            self._flush()
        self._inflate_on_better_fix(msg)
        return self._fuse(gnss=msg, heading=self._pending_heading)

    def _gnss_part(self, msg: GnssFix) -> _Part:
        """Measurement model of a fix: antenna = p + (R l)_xy, back-dated by the fix's age."""
        x = self.kf.x[:, 0].tolist()
        lag = self.time - msg.time
        e, n, _ = self.frame.to_enu(msg.latitude_deg, msg.longitude_deg, msg.height_m)
        yaw_then = x[YAW] - self.kf.rate_body[2] * lag
        lx, ly, dax, day = rotate_xy(x[ROLL], x[PITCH], yaw_then, *self._antenna_floats)
        H = [[1.0, 0.0, -lag, 0.0, *dax] + [0.0] * 6, [0.0, 1.0, 0.0, -lag, *day] + [0.0] * 6]
        return _Part("gnss", msg.time, (float(e), float(n)), H,
                     (x[X] + lx - x[VX] * lag, x[Y] + ly - x[VY] * lag), msg.h_acc_m ** 2, self._gate2, False)

    def _heading_part(self, m: HeadingMeasurement) -> _Part:
        """Measurement model of a heading reading: yaw + offset, the innovation wrapped."""
        predicted = float(self.kf.x[YAW, 0] + self.kf.x[HOFF, 0])
        return _Part("heading", m.time, (m.yaw,), _HEADING_ROW, (predicted,), m.sigma ** 2, self._gate1, True)

    def _fuse(self, gnss: GnssFix | None = None, heading: HeadingMeasurement | None = None) -> bool:
        """Fuse a fix and/or a heading reading of the current epoch; True if the fix was used.

        Both go into one update; each is gated on its own block of the innovation
        covariance, and if one fails the other is fused alone.
        """
        parts = []
        if gnss is not None:
            parts.append(self._gnss_part(gnss))
        if heading is not None:
            self._pending_heading = None
            parts.append(self._heading_part(heading))
        chi = self._update(parts)
        if chi is not None:
            passing = [p for p, c in zip(parts, chi, strict=True) if c <= p.gate]
            if passing:
                self._update(passing)
            for part, c in zip(parts, chi, strict=True):
                if c > part.gate and part.source == "heading":
                    innovation = math.degrees(wrap_angle(part.z[0] - part.hx[0]))
                    self._reject("heading", "gated", f"innovation {innovation:.2f} deg (chi2 {c:.1f})", part.time,
                                 level=logging.INFO)
        accepted = {p.source for p, c in zip(parts, chi or [0.0] * len(parts), strict=True) if c <= p.gate}
        if "heading" in accepted:
            self.accepted["heading"] += 1
        if gnss is None:
            return False
        if "gnss" in accepted:
            self._gnss_rejected_in_row = 0
            self.accepted["gnss"] += 1
            return True
        return self._gnss_gated(parts[0], chi[0])

    def _gnss_gated(self, part: _Part, chi_square: float) -> bool:
        """Count a gated fix; after ``gate_reset_after`` in a row trust the receiver instead."""
        self._gnss_rejected_in_row += 1
        y = np.subtract(part.z, part.hx)
        if self._gnss_rejected_in_row < self.cfg.gate_reset_after:
            return self._reject("gnss", "gated", f"innovation {math.hypot(*y):.3f} m (chi2 {chi_square:.1f})",
                                part.time, level=logging.INFO)
        log.warning("t=%.2f: %d GNSS fixes gated in a row; inflating the position covariance",
                    part.time, self._gnss_rejected_in_row)
        self.kf.P[X:Y + 1, X:Y + 1] += np.outer(y, y) + np.eye(2) * part.r
        self._update([part._replace(gate=math.inf)])
        self._gnss_rejected_in_row = 0
        self.accepted["gnss_reset"] += 1
        self.accepted["gnss"] += 1
        return True

    def _gnss_problem(self, msg: GnssFix, now: float) -> tuple[str, str] | None:
        """(key, detail) saying why ``msg`` cannot be used at time ``now``, or None.

        Raises AttributeError / TypeError for a malformed message or ``now``.
        """
        if not math.isfinite(now):
            return "non-finite", f"receive time now={now!r}"
        if msg.datum != self.cfg.expected_datum:
            return "wrong datum", f"datum {msg.datum!r} is not {self.cfg.expected_datum!r}"
        if msg.fix is FixType.NONE:
            return "no fix", "receiver reports no fix"
        values = (msg.time, msg.latitude_deg, msg.longitude_deg, msg.height_m, msg.h_acc_m)
        if not all(math.isfinite(v) for v in values) or msg.h_acc_m <= 0:
            return "non-finite", f"(time, lat, lon, h, h_acc) = {values}"
        if msg.time <= self._last_gnss_time:
            return "out of order", f"time {msg.time!r} not after the last one {self._last_gnss_time!r}"
        if msg.time > now + 1e-9:
            return "future", f"time {msg.time!r} is after the filter's time {now!r}"
        if msg.time > self._imu_time + 1e-9:
            return "future", f"time {msg.time!r} is ahead of the IMU ({self._imu_time!r})"
        if now - msg.time > self.cfg.max_latency_s:
            return "stale", f"fix {now - msg.time:.3f} s old (max {self.cfg.max_latency_s} s)"
        return None

    def _inflate_on_better_fix(self, msg: GnssFix) -> None:
        if msg.h_acc_m < self._last_h_acc and math.isfinite(self._last_h_acc):
            # The estimate carries the old state's correlated error; it is no longer averaged down.
            self.kf.P[X, X] += self._last_h_acc ** 2
            self.kf.P[Y, Y] += self._last_h_acc ** 2
        self._last_h_acc = msg.h_acc_m

    def _update(self, parts: list[_Part]) -> list[float] | None:
        """One Kalman update (``joseph_update``) with the stacked ``parts``; None if it stands.

        Each part's chi-square y_i' S_ii^-1 y_i is read from the update's own innovation y and
        covariance S (built from the prior P) before anything changes, so gating costs no
        second computation and a gated update needs no undoing. If any part exceeds its gate
        the filter is left as it was and the chi-squares are returned; if the update would make
        the state non-finite, it is left as it was too (logged, counted) and they are all inf.
        """
        kf = self.kf
        H = np.array([row for p in parts for row in p.H])
        r = [p.r for p in parts for _ in p.z]
        y = [wrap_angle(z - hx) if p.angle else z - hx for p in parts for z, hx in zip(p.z, p.hx, strict=True)]
        try:
            chi = kf.joseph_update(H, r, y, [(len(p.z), p.gate) for p in parts])
        except ZeroDivisionError:   # a singular innovation covariance: a broken P
            chi = [math.nan]
        if chi is not None:
            if not math.isfinite(sum(chi)):   # one sum is finite iff every term is
                log.error("t=%.2f: the update would make the state non-finite; not applied", self.time)
                self.rejections["non-finite update"] += 1
                return [math.inf] * len(parts)
            return chi
        kf.x[YAW, 0] = wrap_angle(float(kf.x[YAW, 0]))
        return None

    def _reject(self, source: str, key: str, detail: str, t: float, level: int = logging.WARNING) -> bool:
        """Count and log a rejected input.

        ``level``: WARNING for bad data (NaN, out of order, wrong datum); INFO for an
        innovation-gated outlier, which a healthy filter sees now and then; DEBUG for
        routine rejections such as "no fix" through an outage.
        """
        log.log(level, "t=%s: %s rejected (%s): %s", t, source, key, detail)
        self.rejections[f"{source}: {key}"] += 1
        return False

    # ----------------------------------------------------------------- output
    def estimate(self) -> NavEstimate:
        """The current solution for the body origin (propagates any buffered IMU samples)."""
        if not self.initialized:
            raise RuntimeError("estimate: the filter has not been initialised")
        self._flush()
        kf = self.kf
        x = kf.x[:, 0].tolist()
        roll, pitch, yaw = x[ROLL], x[PITCH], x[YAW]
        l0, l1, l2 = self._imu_lever_floats
        wx, wy, wz = kf.rate_body
        # Origin = IMU point - R l; its velocity = v_imu - R (w x l) (rigid body, w in body axes).
        ox, oy, dox, doy = rotate_xy(roll, pitch, yaw, -l0, -l1, -l2)
        cx, cy_, _, _ = rotate_xy(roll, pitch, yaw, wy * l2 - wz * l1, wz * l0 - wx * l2, wx * l1 - wy * l0)
        vx, vy = x[VX] - cx, x[VY] - cy_
        # d(origin)/d(the states up to yaw); the later ones (biases, offset) do not move it
        J = np.array([[1.0, 0.0, 0.0, 0.0, *dox], [0.0, 1.0, 0.0, 0.0, *doy]])
        position = np.array([x[X] + ox, x[Y] + oy])
        velocity = np.array([vx, vy])
        nu = np.array([*into_axes_xy(yaw, vx, vy), wz])
        cov = J.dot(kf.P[:YAW + 1, :YAW + 1]).dot(J.T)
        for arr in (position, velocity, nu, cov):
            arr.setflags(write=False)
        return NavEstimate(self.time, position, yaw, velocity, nu, cov, float(kf.P[YAW, YAW]), roll, pitch)


class _Part(NamedTuple):
    """One measurement block: z, its prediction hx, Jacobian rows H (lists of N_STATES), variance r."""

    source: str
    time: float
    z: tuple
    H: np.ndarray
    hx: tuple
    r: float
    gate: float
    angle: bool  # its residuals are wrapped to (-pi, pi]


_HEADING_ROW = ([1.0 if i in (YAW, HOFF) else 0.0 for i in range(N_STATES)],)


def _inverse(S: list) -> list:
    """The inverse of a 1 x 1, 2 x 2 or 3 x 3 matrix given as rows of floats: the adjugate over
    the determinant (ZeroDivisionError for an exactly singular one)."""
    if len(S) == 1:
        return [[1.0 / S[0][0]]]
    if len(S) == 2:
        (a, b), (c, d) = S
        det = a * d - b * c
        return [[d / det, -b / det], [-c / det, a / det]]
    (a, b, c), (d, e, f), (g, h, i) = S
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    return [[A / det, (c * h - b * i) / det, (b * f - c * e) / det],
            [B / det, (a * i - c * g) / det, (c * d - a * f) / det],
            [C / det, (b * g - a * h) / det, (a * e - b * d) / det]]


def _block_chi_squares(S: list, y: list, blocks) -> list[float]:
    """y_b' S_bb^-1 y_b for consecutive diagonal blocks of one or two rows ((rows, gate), ...);
    ZeroDivisionError for an exactly singular block."""
    chi, row = [], 0
    for rows, _ in blocks:
        if rows == 1:
            chi.append(y[row] ** 2 / S[row][row])
        elif rows == 2:
            a, b, d = S[row][row], S[row][row + 1], S[row + 1][row + 1]
            y0, y1 = y[row], y[row + 1]
            chi.append((d * y0 * y0 - 2.0 * b * y0 * y1 + a * y1 * y1) / (a * d - b * b))
        else:
            raise ValueError(f"measurement blocks have one or two rows, not {rows}")
        row += rows
    return chi


def _vector3(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers [m], got {value!r}")
    return arr


def _vector2(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 2 finite numbers [m], got {value!r}")
    return arr
