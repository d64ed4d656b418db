"""On-board navigation sensors: the IMU and the heading source, and the sensor suite's config.

Sensors take plain truth (time, body rates, specific force, yaw), never the simulator, so each
can be tested against analytic trajectories. Each draws from its own random stream
(``asvsim.core.rng.stream(seed, "sensors.imu")`` and so on), so adding a sensor changes no other's noise.

IMU (``Imu``): gyro [rad/s] and accelerometer (specific force [m/s^2]) in the body frame FLU at
the IMU's site, each axis = truth + white noise + Gauss-Markov bias (``asvsim.sensors.noise``).
Defaults are the VectorNav VN-100 datasheet figures (reference/figures.md): gyro noise density
0.0035 deg/s/sqrt(Hz), bias instability 10 deg/h; accelerometer 0.14 mg/sqrt(Hz), bias 0.04 mg.
The bias correlation time (300 s) is our judgement; the datasheet gives none.

Heading source (``HeadingSensor``): a heading sensor (magnetic compass or dual-antenna GNSS) reporting
ENU yaw [rad] (0 = east, counter-clockwise) with white noise and a fixed offset (residual
calibration / declination error), wrapped to (-pi, pi].

Degrees appear only in the config fields that say so; everything past the constructor is SI.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from asvsim.core.frames import wrap_angle
from asvsim.sensors.config import HeadingConfig, ImuConfig
from asvsim.sensors.noise import ErrorProcess, white_sigma_from_density









class ImuSample(NamedTuple):
    """One IMU reading: time [s], gyro (3,) [rad/s] and specific force (3,) [m/s^2], body FLU."""

    time: float
    gyro: tuple[float, float, float]
    accel: tuple[float, float, float]


class HeadingMeasurement(NamedTuple):
    """One heading reading: time [s], ENU yaw [rad] in (-pi, pi], and its 1-sigma noise [rad]."""

    time: float
    yaw: float
    sigma: float


class Imu:
    """Fixed-rate IMU: ``sample(t, angular_velocity_body, specific_force_body)`` -> ImuSample.

    The k-th call is the k-th sample of the error processes (period 1 / rate_hz), whatever ``t``
    says: the caller samples at the configured rate.
    """

    def __init__(self, cfg: ImuConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.period = 1.0 / cfg.rate_hz
        gyro_white = white_sigma_from_density(cfg.gyro_noise_density, cfg.rate_hz)
        accel_white = white_sigma_from_density(cfg.accel_noise_density, cfg.rate_hz)
        self._errors = ErrorProcess(
            rng, self.period,
            white_sigma=[gyro_white] * 3 + [accel_white] * 3,
            bias_sigma=[cfg.gyro_bias_sigma] * 3 + [cfg.accel_bias_sigma] * 3,
            bias_tau_s=[cfg.gyro_bias_tau_s] * 3 + [cfg.accel_bias_tau_s] * 3)

    @property
    def bias(self) -> np.ndarray:
        """(6,) true biases of the last sample: gyro [rad/s] then accelerometer [m/s^2]."""
        return self._errors.bias

    def sample(self, t: float, angular_velocity_body, specific_force_body) -> ImuSample:
        """Reading at time ``t`` [s] of true body rates [rad/s] and specific force [m/s^2] (FLU)."""
        e0, e1, e2, e3, e4, e5 = self._errors.next_list()
        # tolist() turns numpy truth into plain floats at once (numpy scalars would slow the EKF).
        w0, w1, w2 = _floats(angular_velocity_body)
        f0, f1, f2 = _floats(specific_force_body)
        return ImuSample(float(t), (w0 + e0, w1 + e1, w2 + e2), (f0 + e3, f1 + e4, f2 + e5))


def _floats(values) -> list[float] | tuple:
    """Three readings as plain floats. A tuple is used as it is: the loop's IMU truth
    (``VesselSim.imu_truth_floats``) is one of floats already, checking each would cost
    as much as converting it, and any other tuple of numbers gives the same sums."""
    if isinstance(values, np.ndarray):
        return values.tolist()
    if type(values) is tuple:
        return values
    return [float(v) for v in values]


class HeadingSensor:
    """Heading source: ``measure(t, true_yaw)`` -> HeadingMeasurement (ENU yaw, wrapped)."""

    def __init__(self, cfg: HeadingConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.period = 1.0 / cfg.rate_hz
        self.sigma = math.radians(cfg.noise_deg)
        self.offset = math.radians(cfg.offset_deg)
        self._errors = ErrorProcess(rng, self.period, white_sigma=self.sigma, bias_sigma=0.0,
                                    bias_tau_s=1.0)

    def measure(self, t: float, true_yaw: float) -> HeadingMeasurement:
        """Reading at time ``t`` [s] of the true ENU yaw [rad]."""
        (noise,) = self._errors.next_list()
        return HeadingMeasurement(float(t), wrap_angle(float(true_yaw) + self.offset + noise),
                                  self.sigma)
