"""The Helm environment's configuration (light: no gymnasium, numpy or MuJoCo at import).

:func:`with_keys` applies the keyword arguments of ``gymnasium.make`` to either. The Survey
environment is configured by a :class:`~asvsim.mission.config.TrialConfig` (it is
the trial's mission), so only ``asvsim/Helm-v0`` has a table of its own.
"""

from __future__ import annotations

from dataclasses import field, replace

import asvsim.mission.config  # noqa: F401  (registers TrialConfig first: its paths name the shared classes)
from asvsim.control.config import ControllerConfig
from asvsim.core.config import bounds, config_class, dotted_key
from asvsim.errors import ConfigError


def with_keys(config, cls: type, overrides: dict):
    """``config`` (an instance of the config class ``cls``) with the top-level keys ``overrides``
    replaced, checked as the class checks itself; an unknown key is a ConfigError naming it."""
    if not isinstance(config, cls):
        raise TypeError(f"config must be a {cls.__name__}, got {type(config).__name__}")
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(f"{unknown[0]}: not a {cls.__name__} key (known: {', '.join(sorted(known))})")
    return replace(config, **overrides)


@config_class(root=True)
class HelmConfig:
    """One ``asvsim/Helm-v0`` episode: the course, the weather draw, the limits and the reward.

    Course: the closed-loop benchmark's lawnmower (``asvsim.platforms.control_eval.lawnmower_course``)
    from the boat's start: ``course_rows`` legs of ``course_length_m`` [m] alternately east and
    west, ``course_spacing_m`` [m] apart northwards. A waypoint is reached when the EKF's position
    is within ``controller.hit_radius`` [m] of it, as for the waypoint controller.

    Weather, drawn from the episode's seed (``asvsim.platforms.tuning.draw_scenarios``): a uniform
    current of up to ``current_max_mps`` [m/s] and a mean wind in ``wind_range_mps`` [m/s] with
    gusts, both toward uniform directions.

    Ends: terminated when the course is done, when the true position leaves the course's bounding
    box grown by ``fence_margin_m`` [m], or when |roll| or |pitch| exceeds ``capsize_deg`` [deg];
    truncated after ``time_limit_s`` [s] of simulated time.

    Reward per step of dt [s] (true position, leg from the previous waypoint or the start to the
    current one): ``w_progress`` x (metres gained along the leg) - ``w_xte`` x |cross-track
    error| [m] x dt - ``w_effort`` x (left^2 + right^2) / 2 x dt.

    controller: the LOS reference policy's gains; its ``speed`` and ``hit_radius`` are the
    course's too. boat: the MJCF model ("asv" or "otter").
    """

    course_length_m: float = field(default=80.0, metadata=bounds(gt=0))
    course_spacing_m: float = field(default=20.0, metadata=bounds(gt=0))
    course_rows: int = field(default=3, metadata=bounds(ge=1))
    current_max_mps: float = field(default=0.4, metadata=bounds(ge=0, le=2))
    wind_range_mps: tuple[float, float] = field(default=(2.0, 7.0), metadata=bounds(ge=0, le=30))
    fence_margin_m: float = field(default=30.0, metadata=bounds(gt=0))
    capsize_deg: float = field(default=60.0, metadata=bounds(gt=0, le=180))
    time_limit_s: float = field(default=400.0, metadata=bounds(gt=0))
    w_progress: float = field(default=1.0, metadata=bounds(ge=0))
    w_xte: float = field(default=1.0, metadata=bounds(ge=0))
    w_effort: float = field(default=0.2, metadata=bounds(ge=0))
    controller: ControllerConfig = field(default_factory=ControllerConfig)  # ILOS by default
    boat: str = field(default="asv", metadata=bounds(choices=("asv", "otter")))

    def __post_init__(self) -> None:
        low, high = self.wind_range_mps
        if low > high:
            raise ConfigError(f"{dotted_key(self, 'wind_range_mps')}: need low <= high, got {self.wind_range_mps}")
