"""The boat simulator's configuration: VesselConfig with its wind and current tables.

Plain config classes (no MuJoCo, no numpy), so a TrialConfig can be built and checked
without importing the simulator; :mod:`asvsim.physics.vessel` and
:mod:`asvsim.physics.environment` use them.
"""

from __future__ import annotations

from dataclasses import field

from asvsim.core.config import bounds, config_class


@config_class
class WindConfig:
    """Wind at the boat: mean + Ornstein-Uhlenbeck gusts (TOML table ``[vessel.wind]``)."""

    mean_speed: float = field(default=0.0, metadata=bounds(ge=0, le=40))      # [m/s]
    toward_deg: float = 0.0                                                   # ENU, toward
    gust_std: float = field(default=0.0, metadata=bounds(ge=0, le=20))        # K [m/s]
    gust_time_constant_s: float = field(default=2.0, metadata=bounds(gt=0))   # tau [s]
    direction_std_deg: float = field(default=0.0, metadata=bounds(ge=0, le=90))
    direction_time_constant_s: float = field(default=30.0, metadata=bounds(gt=0))
    update_period_s: float = field(default=0.1, metadata=bounds(gt=0, le=10))  # gust sampling [s]


@config_class
class CurrentConfig:
    """Water current: uniform + gyre + optional grid, slowly modulated in time (TOML ``[vessel.current]``)."""

    speed: float = field(default=0.0, metadata=bounds(ge=0, le=5))            # [m/s]
    toward_deg: float = 0.0                                                   # ENU, toward
    gyre_speed: float = field(default=0.0, metadata=bounds(ge=-5, le=5))      # [m/s], + = CCW
    gyre_center: tuple[float, float] = (0.0, 0.0)                             # [m] ENU
    gyre_radius: float = field(default=50.0, metadata=bounds(gt=0))           # [m]
    grid_file: str = ""                                                       # npz path, "" = none
    variation_amplitude: float = field(default=0.0, metadata=bounds(ge=0, le=1))
    variation_period_s: float = field(default=600.0, metadata=bounds(gt=0))
    update_period_s: float = field(default=0.1, metadata=bounds(gt=0, le=10))  # lookup rate [s]


@config_class
class VesselConfig:
    """Simulator configuration (TOML table ``[vessel]``); checked when built, also in Python
    (non-finite or out-of-range values raise ConfigError naming ``vessel.<key>``)."""

    model: str = "asv"                                                     # "asv", "otter" or an MJCF path
    timestep: float = field(default=0.01, metadata=bounds(gt=0, le=0.05))  # physics step [s]
    wind: WindConfig = WindConfig()
    current: CurrentConfig = CurrentConfig()
    initial_xy: tuple[float, float] = (0.0, 0.0)                           # body origin, ENU [m]
    initial_yaw: float = 0.0                                               # [rad], 0 = east, CCW
    capsize_tilt_deg: float = field(default=75.0, metadata=bounds(gt=0, le=85))
