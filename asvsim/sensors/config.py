"""The sensor suite's configuration: IMU, heading source, RTK GNSS and depth sounder.

Plain config classes (no numpy), so a TrialConfig can be built and checked without
importing the sensor models that use them.
"""

from __future__ import annotations

import math
from dataclasses import field

from asvsim.core.config import bounds, config_class, dotted_key
from asvsim.errors import ConfigError

G0 = 9.80665  # standard gravity [m/s^2], converts the datasheet's mg
CEP_TO_SIGMA = 1.0 / math.sqrt(2.0 * math.log(2.0))  # circular Gaussian: CEP = 1.1774 sigma


@config_class
class GnssConfig:
    """RTK GNSS receiver model; see the module doc for the state machine."""

    rate_hz: float = field(default=10.0, metadata=bounds(gt=0))
    latency_s: float = field(default=0.05, metadata=bounds(ge=0, lt=1.0))
    fixed_cep_m: float = field(default=0.01, metadata=bounds(gt=0))
    fixed_ppm: float = field(default=1.0, metadata=bounds(ge=0))
    baseline_m: float = field(default=1000.0, metadata=bounds(ge=0))
    float_cep_m: float = field(default=0.2, metadata=bounds(gt=0))
    float_tau_s: float = field(default=30.0, metadata=bounds(gt=0))
    single_cep_m: float = field(default=1.5, metadata=bounds(gt=0))
    single_tau_s: float = field(default=120.0, metadata=bounds(gt=0))
    vertical_factor: float = field(default=2.0, metadata=bounds(gt=0))
    lock_loss_rate_per_h: float = field(default=2.0, metadata=bounds(ge=0))
    float_to_fixed_mean_s: float = field(default=10.0, metadata=bounds(gt=0))
    corrections_loss_rate_per_h: float = field(default=0.5, metadata=bounds(ge=0))
    corrections_loss_mean_s: float = field(default=20.0, metadata=bounds(gt=0))
    outage_rate_per_h: float = field(default=0.5, metadata=bounds(ge=0))
    outage_mean_s: float = field(default=5.0, metadata=bounds(gt=0))
    reacquire_single_s: float = field(default=1.0, metadata=bounds(ge=0))
    reacquire_float_s: float = field(default=3.0, metadata=bounds(ge=0))
    glitch_rate_per_h: float = field(default=0.0, metadata=bounds(ge=0))
    glitch_magnitude_m: float = field(default=5.0, metadata=bounds(ge=0))
    scheduled_outages: tuple[tuple[float, float], ...] = ()
    scheduled_glitches: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        for i, (start, duration) in enumerate(self.scheduled_outages):
            if not (math.isfinite(start) and math.isfinite(duration) and start >= 0 and duration > 0):
                raise ConfigError(f"{dotted_key(self, 'scheduled_outages')}[{i}]: need start >= 0 and duration > 0 s, "
                                  f"got {(start, duration)}")
        for i, glitch in enumerate(self.scheduled_glitches):
            if not all(math.isfinite(v) for v in glitch) or glitch[0] < 0:
                raise ConfigError(f"{dotted_key(self, 'scheduled_glitches')}[{i}]: need finite (time >= 0, east, north), "
                                  f"got {glitch}")

    @property
    def fixed_sigma(self) -> float:
        """Per-axis horizontal 1-sigma of an RTK fixed position [m]."""
        return (self.fixed_cep_m + self.fixed_ppm * 1e-6 * self.baseline_m) * CEP_TO_SIGMA


@config_class
class SounderConfig:
    """Depth sounder model (Furuno 235DST-PWE defaults: 1 Hz, 7 deg beam, 100 m, 0.1 m)."""

    rate_hz: float = field(default=1.0, metadata=bounds(gt=0))
    beam_deg: float = field(default=7.0, metadata=bounds(gt=0, lt=90))
    max_range_m: float = field(default=100.0, metadata=bounds(gt=0))
    resolution_m: float = field(default=0.1, metadata=bounds(ge=0))
    noise_m: float = field(default=0.03, metadata=bounds(ge=0))
    sound_speed_water_m_s: float = field(default=1482.0, metadata=bounds(gt=0))
    sound_speed_assumed_m_s: float = field(default=1500.0, metadata=bounds(gt=0))
    draft_offset_m: float | None = None
    dropout_probability: float = field(default=0.02, metadata=bounds(ge=0, le=1))
    aeration_speed_m_s: float = field(default=2.0, metadata=bounds(ge=0))
    aeration_dropout_per_m_s: float = field(default=0.3, metadata=bounds(ge=0))
    rings: int = field(default=3, metadata=bounds(ge=1, le=20))
    march_step_m: float = field(default=0.5, metadata=bounds(gt=0))


@config_class
class ImuConfig:
    """IMU error model. Densities per sqrt(Hz); biases are 1-sigma Gauss-Markov with time constants."""

    rate_hz: float = field(default=100.0, metadata=bounds(gt=0))
    gyro_noise_density_deg_s_rthz: float = field(default=0.0035, metadata=bounds(ge=0))
    gyro_bias_sigma_deg_h: float = field(default=10.0, metadata=bounds(ge=0))
    gyro_bias_tau_s: float = field(default=300.0, metadata=bounds(gt=0))
    accel_noise_density_mg_rthz: float = field(default=0.14, metadata=bounds(ge=0))
    accel_bias_sigma_mg: float = field(default=0.04, metadata=bounds(ge=0))
    accel_bias_tau_s: float = field(default=300.0, metadata=bounds(gt=0))

    @property
    def gyro_noise_density(self) -> float:
        """Gyro white-noise density [rad/s/sqrt(Hz)]."""
        return math.radians(self.gyro_noise_density_deg_s_rthz)

    @property
    def gyro_bias_sigma(self) -> float:
        """Gyro bias standard deviation [rad/s]."""
        return math.radians(self.gyro_bias_sigma_deg_h) / 3600.0

    @property
    def accel_noise_density(self) -> float:
        """Accelerometer white-noise density [m/s^2/sqrt(Hz)]."""
        return self.accel_noise_density_mg_rthz * 1e-3 * G0

    @property
    def accel_bias_sigma(self) -> float:
        """Accelerometer bias standard deviation [m/s^2]."""
        return self.accel_bias_sigma_mg * 1e-3 * G0


@config_class
class HeadingConfig:
    """Heading source: rate, white noise and fixed offset (degrees at this edge)."""

    rate_hz: float = field(default=10.0, metadata=bounds(gt=0))
    noise_deg: float = field(default=1.0, metadata=bounds(ge=0))
    offset_deg: float = field(default=0.5, metadata=bounds(ge=-180, le=180))


@config_class
class SensorsConfig:
    """The sensor suite: IMU, heading source, RTK GNSS and the depth sounder."""

    imu: ImuConfig = field(default_factory=ImuConfig)
    heading: HeadingConfig = field(default_factory=HeadingConfig)
    gnss: GnssConfig = field(default_factory=GnssConfig)
    sounder: SounderConfig = field(default_factory=SounderConfig)
