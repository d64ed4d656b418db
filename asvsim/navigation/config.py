"""The EKF's configuration (plain config class, importable without filterpy or scipy)."""

from __future__ import annotations

from dataclasses import field

from asvsim.core.config import bounds, config_class
from asvsim.sensors.config import ImuConfig

#: asvsim.core.geo.WGS84, spelled here so that building a config imports no numpy or pyproj.
WGS84 = "WGS84"


@config_class
class EkfConfig:
    """The filter's beliefs and safeguards.

    imu_model: the IMU error model the filter assumes (by default the sensor's datasheet model);
    noise_inflation multiplies its white-noise densities to cover discretisation and linearisation.
    max_imu_gap_s: the longest step between IMU samples integrated as one step (default 5 periods
    of the 100 Hz IMU; raise it for a slower IMU). A sample further ahead is rejected as a "time
    jump" without moving the clock; a following sample within max_imu_gap_s of it confirms a
    genuine gap, which is bridged without inertial data: constant velocity, with an unknown
    acceleration of gap_accel_sigma_m_s2 and yaw rate of gap_yaw_rate_sigma_deg_s (1-sigma), and
    the initial tilt sigma, added to the covariance (``NavEkf._bridge_gap``).
    """

    imu_model: ImuConfig = field(default_factory=ImuConfig)
    noise_inflation: float = field(default=1.3, metadata=bounds(ge=1))
    gate_probability: float = field(default=0.9999, metadata=bounds(gt=0.5, lt=1))
    gate_reset_after: int = field(default=20, metadata=bounds(ge=1))
    expected_datum: str = WGS84
    max_latency_s: float = field(default=1.0, metadata=bounds(gt=0))
    initial_velocity_sigma_m_s: float = field(default=0.5, metadata=bounds(gt=0))
    initial_tilt_sigma_deg: float = field(default=2.0, metadata=bounds(gt=0))
    initial_gyro_bias_sigma_deg_h: float | None = None
    heading_offset_sigma_deg: float = field(default=1.0, metadata=bounds(gt=0))
    fallback_position_sigma_m: float = field(default=10.0, metadata=bounds(gt=0))
    max_batch: int = field(default=50, metadata=bounds(ge=1))
    max_imu_gap_s: float = field(default=0.05, metadata=bounds(gt=0))
    gap_accel_sigma_m_s2: float = field(default=0.5, metadata=bounds(gt=0))
    gap_yaw_rate_sigma_deg_s: float = field(default=10.0, metadata=bounds(gt=0))
