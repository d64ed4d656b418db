"""IMU and heading source: noise and bias statistics against their parameters.

The reference Allan variance is computed independently of ``allan_deviation``: from the exact
autocovariance of white noise plus a first-order Gauss-Markov (AR(1)) bias,
R(j) = sw^2 delta_j + sb^2 a^|j|, the variance of the difference of two adjacent m-sample means.
"""

import math

import numpy as np
import pytest

from asvsim.core.rng import stream
from asvsim.sensors.noise import ErrorProcess, allan_deviation, white_sigma_from_density
from asvsim.core.frames import wrap_angle
from asvsim.sensors.config import HeadingConfig, ImuConfig
from asvsim.sensors.config import G0
from asvsim.sensors.imu import HeadingSensor, Imu


def theoretical_avar(m: int, white_sigma: float, bias_sigma: float, a: float) -> float:
    """Allan variance of m-sample cluster means for white + AR(1) noise (rate units squared)."""
    j = np.arange(-(m - 1), m)
    weights = (m - np.abs(j)).astype(float)

    def cov(lag):
        lag = np.abs(lag)
        return white_sigma ** 2 * (lag == 0) + bias_sigma ** 2 * a ** lag

    var_mean = np.sum(weights * cov(j)) / m ** 2
    cov_adjacent = np.sum(weights * cov(j + m)) / m ** 2
    return float(var_mean - cov_adjacent)


def record(imu: Imu, n: int, omega=(0.0, 0.0, 0.0), force=(0.0, 0.0, G0)) -> np.ndarray:
    out = np.empty((n, 6))
    for k in range(n):
        s = imu.sample(k * imu.period, omega, force)
        out[k, :3] = s.gyro
        out[k, 3:] = s.accel
    return out


def test_allan_deviation_matches_white_plus_gauss_markov_theory():
    # Exaggerated bias (short tau, large sigma) so that both regimes show within a short record.
    cfg = ImuConfig(gyro_noise_density_deg_s_rthz=0.05, gyro_bias_sigma_deg_h=3600.0, gyro_bias_tau_s=2.0,
                    accel_noise_density_mg_rthz=1.0, accel_bias_sigma_mg=5.0, accel_bias_tau_s=2.0)
    imu = Imu(cfg, stream(3, "sensors.imu"))
    n = 120_000
    data = record(imu, n)
    data[:, 5] -= G0
    dt = imu.period
    clusters = [1, 10, 100, 300]
    taus, adev = allan_deviation(data, dt, clusters)
    a = math.exp(-dt / 2.0)
    for axis, (w, b) in enumerate([(cfg.gyro_noise_density, cfg.gyro_bias_sigma)] * 3
                                  + [(cfg.accel_noise_density, cfg.accel_bias_sigma)] * 3):
        for i, m in enumerate(clusters):
            expected = math.sqrt(theoretical_avar(m, white_sigma_from_density(w, cfg.rate_hz), b, a))
            # Overlapping ADEV: relative standard error about 1/sqrt(n/m); 4 sigma at m = 300.
            assert adev[i, axis] == pytest.approx(expected, rel=0.15), (axis, m)
    assert np.allclose(taus, np.array(clusters) * dt)


def test_default_noise_density_is_the_datasheet_figure():
    # VN-100: gyro 0.0035 deg/s/sqrt(Hz), accel 0.14 mg/sqrt(Hz): ADEV(tau) = N / sqrt(tau) while
    # the (300 s) bias is still invisible.
    imu = Imu(ImuConfig(), stream(4, "sensors.imu"))
    data = record(imu, 60_000)
    _, adev = allan_deviation(data - data.mean(axis=0), imu.period, [10])
    tau = 0.1
    assert adev[0, :3] == pytest.approx([math.radians(0.0035) / math.sqrt(tau)] * 3, rel=0.08)
    assert adev[0, 3:] == pytest.approx([0.14e-3 * G0 / math.sqrt(tau)] * 3, rel=0.08)


def test_bias_is_stationary_with_its_sigma_and_correlation_time():
    dt, sigma, tau = 0.01, 2.0, 0.5
    proc = ErrorProcess(stream(5, "test.bias"), dt, white_sigma=0.0, bias_sigma=[sigma] * 4,
                        bias_tau_s=tau, block=1000)
    b = np.array([proc.next().copy() for _ in range(200_000)])  # 4000 correlation times per axis
    assert b.std(axis=0) == pytest.approx([sigma] * 4, rel=0.05)
    lag = round(tau / dt)
    rho = np.mean(b[lag:] * b[:-lag], axis=0) / np.mean(b * b, axis=0)
    assert rho == pytest.approx([math.exp(-1.0)] * 4, abs=0.04)


def test_turn_on_bias_is_drawn_from_the_stationary_law():
    sigma = 3.0
    first = np.array([ErrorProcess(stream(s, "test.bias"), 0.01, 0.0, sigma, 100.0, block=1).next()[0]
                      for s in range(2000)])
    assert first.std() == pytest.approx(sigma, rel=0.06)
    assert abs(first.mean()) < 4 * sigma / math.sqrt(2000)


def test_imu_reads_truth_plus_error_and_reports_its_bias():
    cfg = ImuConfig(gyro_noise_density_deg_s_rthz=0.0, accel_noise_density_mg_rthz=0.0)
    imu = Imu(cfg, stream(6, "sensors.imu"))
    omega, force = (0.1, -0.2, 0.3), (1.0, 2.0, 9.0)
    s = imu.sample(0.0, omega, force)
    assert np.allclose(np.r_[s.gyro, s.accel] - np.r_[omega, force], imu.bias, atol=1e-15)


def test_same_seed_same_readings_and_streams_independent():
    a = record(Imu(ImuConfig(), stream(7, "sensors.imu")), 500)
    b = record(Imu(ImuConfig(), stream(7, "sensors.imu")), 500)
    c = record(Imu(ImuConfig(), stream(8, "sensors.imu")), 500)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_error_process_rejects_bad_parameters():
    rng = stream(0, "x")
    with pytest.raises(ValueError, match="bias_tau_s"):
        ErrorProcess(rng, 0.01, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="white_sigma"):
        ErrorProcess(rng, 0.01, -1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="dt"):
        ErrorProcess(rng, math.nan, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="cluster"):
        allan_deviation(np.zeros(10), 0.01, [6])


def test_heading_has_its_offset_and_noise_and_wraps():
    cfg = HeadingConfig(noise_deg=2.0, offset_deg=1.5)
    sensor = HeadingSensor(cfg, stream(9, "sensors.heading"))
    truth = np.linspace(-math.pi, math.pi, 20_000)
    err = np.array([wrap_angle(sensor.measure(0.1 * i, y).yaw - y) for i, y in enumerate(truth)])
    assert np.degrees(err.mean()) == pytest.approx(1.5, abs=0.05)
    assert np.degrees(err.std()) == pytest.approx(2.0, rel=0.03)
    near_pi = sensor.measure(0.0, math.pi - 1e-4).yaw
    assert -math.pi < near_pi <= math.pi
