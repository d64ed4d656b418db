"""The MuJoCo platform's configuration: the physical loop and the waypoint controller.

Plain config classes, so a TrialConfig can be built and checked without importing
MuJoCo, filterpy or casadi.
"""

from __future__ import annotations

from dataclasses import field, replace

from asvsim.control.config import ControllerConfig
from asvsim.core.config import bounds, config_class
from asvsim.navigation.config import EkfConfig
from asvsim.physics.config import VesselConfig
from asvsim.platforms.controller_model import resolve
from asvsim.sensors.config import SensorsConfig


@config_class
class PhysicalLoopConfig:
    """The physical loop: the boat, its sensors, the EKF and the controller's rate."""

    vessel: VesselConfig = field(default_factory=VesselConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    ekf: EkfConfig = field(default_factory=EkfConfig)
    control_rate_hz: float = field(default=10.0, metadata=bounds(gt=0))


@config_class
class MujocoConfig:
    """The full boat: the physical loop (vessel, sensors, EKF) and the waypoint controller.

    The trial's ``speed_mps`` and ``ping_hz`` replace ``controller.speed`` and
    ``loop.sensors.sounder.rate_hz``, and the start replaces
    ``loop.vessel.initial_xy``, so each figure has one source. step_s: how often
    [s] pings are collected and the route's progress checked (also the
    odometer's chord length in time). leg_timeout_factor, leg_timeout_margin_s:
    a waypoint not hit within factor x (straight-line time at the commanded
    speed) + margin seconds is skipped with a warning, so an unreachable
    waypoint (a current too strong, a hit radius too small) cannot stall a trial.
    The controller's ``model`` is held resolved for the boat (``asvsim.platforms.controller_model``).
    """

    loop: PhysicalLoopConfig = field(default_factory=PhysicalLoopConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    step_s: float = field(default=0.1, metadata=bounds(gt=0, le=1))
    leg_timeout_factor: float = field(default=3.0, metadata=bounds(ge=1))
    leg_timeout_margin_s: float = field(default=60.0, metadata=bounds(ge=0))

    def __post_init__(self) -> None:
        # The controllers' model is resolved for this boat here, so config.toml records the model
        # the trial used (source "physics", or "identified" with its values), not "boat".
        model = resolve(self.controller.model, self.loop.vessel.model)
        if model is not self.controller.model:
            object.__setattr__(self, "controller", replace(self.controller, model=model))
