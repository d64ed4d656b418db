"""What a sweep runs: the product worlds x planners x platforms x rho0 x seeds.

A :class:`SweepConfig` is a frozen dataclass loadable from TOML::

    worlds    = ["lake"]
    planners  = ["informative", "lawnmower-high", "lawnmower-low", "random"]
    platforms = ["kinematic"]
    rho0      = [0.6]
    seeds     = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
    figures   = false           # per-trial figures (slow; the sweep plots do not need them)

    [trial]                     # shared overrides of every trial's configuration
    samples = 2000

:func:`expand` turns it into one :class:`TrialSpec` per trial, each with a
stable folder name and a fully validated trial configuration, so that a typo
in ``[trial]``, a duplicate entry or an empty list is an error naming the key
before any trial starts; :func:`check_trials` does the same for worlds and the trials' own
checks (``run_sweep`` and ``asvsim sweep`` call it before making any folder).
"""

from __future__ import annotations

import hashlib
import itertools
import re
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import Any, Mapping

from asvsim.errors import ConfigError
from asvsim.core.config import bounds, config_class, from_mapping

#: The trial key each axis of the sweep sets -> the axis's name in the sweep file.
AXIS_KEYS = {"world": "worlds", "planner": "planners", "platform": "platforms", "rho0": "rho0",
             "seed": "seeds"}
#: The trial-configuration keys a sweep varies; ``[trial]`` may not set them.
SWEPT_KEYS = tuple(AXIS_KEYS)


@config_class(root=True)
class SweepConfig:
    """The axes of a sweep and the overrides every trial shares.

    worlds: world names as ``asvsim trial --world`` takes them ("lake", "lake:3", a file, ...).
    planners: planner names ("informative", "informative-path", "lawnmower-high", "lawnmower-low", "random").
    platforms: "kinematic" and/or "mujoco".
    rho0: re-estimation thresholds (fraction of BV entries replaced, 0 < rho0 <= 1).
    seeds: trial seeds (non-negative integers).
    figures: whether each trial draws its own figures (the sweep's plots do not need them).
    trial: overrides of the trial configuration shared by every trial (e.g. samples, duration_s).
    """

    worlds: tuple[str, ...] = ("lake",)
    planners: tuple[str, ...] = ("informative", "lawnmower-high", "lawnmower-low", "random")
    platforms: tuple[str, ...] = ("kinematic",)
    rho0: tuple[float, ...] = field(default=(0.6,), metadata=bounds(gt=0.0, le=1.0))
    seeds: tuple[int, ...] = field(default=(0,), metadata=bounds(ge=0))
    figures: bool = False
    trial: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("worlds", "planners", "platforms", "rho0", "seeds"):
            values = getattr(self, name)
            if len(values) == 0:
                raise ConfigError(f"{name}: empty list, so the sweep has no trials")
            dupes = sorted({repr(v) for v in values if values.count(v) > 1})
            if dupes:
                raise ConfigError(f"{name}: duplicate entries {', '.join(dupes)}")
        if not isinstance(self.trial, Mapping):
            raise ConfigError(f"trial: expected a table, got {type(self.trial).__name__}")
        swept = sorted(set(self.trial) & set(SWEPT_KEYS))
        if swept:
            raise ConfigError(f"trial.{swept[0]}: set by the sweep's axes "
                              f"({', '.join(SWEPT_KEYS)}), not in [trial]")
        # A plain dict would make the frozen config mutable and unhashable.
        object.__setattr__(self, "trial", dict(sorted(self.trial.items())))

    @property
    def n_trials(self) -> int:
        """Size of the product."""
        return (len(self.worlds) * len(self.planners) * len(self.platforms)
                * len(self.rho0) * len(self.seeds))


@dataclass(frozen=True)
class TrialSpec:
    """One trial of a sweep: its folder name, its axis values, and its resolved configuration."""

    trial_id: str
    world: str
    planner: str
    platform: str
    rho0: float
    seed: int
    config: Any  # an instance of the trial-configuration dataclass


def slug(text: str) -> str:
    """A filesystem-safe token for a world name; file paths keep their stem plus a short hash."""
    if "/" in text or "\\" in text or "." in PurePath(text).suffix:
        digest = hashlib.sha1(text.encode("utf-8")).hexdigest()[:6]
        text = f"{PurePath(text).stem}-{digest}"
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-") or "world"


def trial_id(world: str, planner: str, platform: str, rho0: float, seed: int) -> str:
    """Stable folder name of a trial; depends only on its axis values, not on list order."""
    return f"{slug(world)}__{planner}__{platform}__rho{rho0:g}__seed{seed}"


def check_trials(specs: list[TrialSpec]) -> tuple[str, ...]:
    """Check every trial of a sweep as ``asvsim trial`` would before it starts
    (asvsim.mission.run.prepare_trial: the world loads, the water can be sounded, the planner's
    settings give a route); returns the distinct warnings. ConfigError names the first world
    that does not load (``worlds: ...``) or the first trial that cannot work (``trial ID:
    ...``, naming the setting). Each world is loaded once, and trials differing only in seed
    and rho0 are checked once (neither changes what the checks see). Trials of another
    configuration class than TrialConfig (a custom runner's) have only their world loaded."""
    from asvsim.core.config import dumps_toml, to_mapping
    from asvsim.errors import WorldError
    from asvsim.mission.config import TrialConfig
    from asvsim.mission.run import load_trial_world, prepare_trial
    from asvsim.world.catalogue import load_world

    worlds, seen, warnings = {}, set(), {}
    for spec in specs:
        cfg = spec.config
        trial = isinstance(cfg, TrialConfig)
        where = (cfg.world, cfg.eval_max_nodes, cfg.dynamic_period_samples, cfg.site) if trial else spec.world
        if where not in worlds:
            try:
                worlds[where] = load_trial_world(cfg) if trial else load_world(spec.world)
            except (WorldError, OSError, ValueError) as exc:
                raise ConfigError(f"worlds: {exc}") from None
        if not trial:
            continue
        settings = {k: v for k, v in to_mapping(cfg).items() if k not in ("seed", "rho0")}
        key = dumps_toml(settings)
        if key in seen:
            continue
        seen.add(key)
        try:
            _, _, checked = prepare_trial(cfg, worlds[where])
        except (ConfigError, WorldError) as exc:
            raise ConfigError(f"trial {spec.trial_id}: {exc}") from None
        warnings.update(dict.fromkeys(checked.warnings))
    return tuple(warnings)


def _named_by_axis(exc: ConfigError) -> ConfigError:
    """``exc`` with a swept key ("trial.planner: ...") named as the sweep file's axis
    ("planners: ...") that holds the bad value; any other error unchanged."""
    text = str(exc)
    for key, axis in AXIS_KEYS.items():
        if text.startswith(f"trial.{key}: "):
            return ConfigError(f"{axis}: {text[len(key) + 8:]}")
    return exc


def expand(sweep: SweepConfig, config_cls: type) -> list[TrialSpec]:
    """Every trial of ``sweep`` in a fixed order, each config built and validated as ``config_cls``.

    Raises ConfigError if the shared overrides (naming the key, prefixed ``trial.``) or an axis
    value (naming the axis: ``planners``, ``worlds``, ...) are not valid for the trial configuration.
    """
    specs = []
    for world, planner, platform, rho0, seed in itertools.product(
            sweep.worlds, sweep.planners, sweep.platforms, sweep.rho0, sweep.seeds):
        data = dict(sweep.trial, world=world, planner=planner, platform=platform,
                    rho0=rho0, seed=seed)
        try:
            cfg = from_mapping(config_cls, data, prefix="trial")
        except ConfigError as exc:
            raise _named_by_axis(exc) from None
        specs.append(TrialSpec(trial_id(world, planner, platform, rho0, seed),
                               world, planner, platform, float(rho0), int(seed), cfg))
    ids = [s.trial_id for s in specs]
    if len(set(ids)) != len(ids):
        clash = next(i for i in ids if ids.count(i) > 1)
        raise ConfigError(f"worlds: two worlds map to the same folder name {clash!r}")
    return specs

