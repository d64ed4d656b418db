"""Where a trial starts: ``start_xy`` or the world's default, checked, plus the kinematic jitter.

``kinematic.start_jitter_m`` j > 0 moves the kinematic platform's start by a seeded offset,
uniform in [-j, j] m on each axis (stream ``kinematic.start_jitter``). The kinematic loop is
chaotic: a start moved by 1 mm changes the first soundings in their last digits, then which
re-estimations are accepted, then the routes; so for the planners that draw no random numbers
(informative, informative-path, the lawnmowers) the seeds then give independent realisations
of a trial on one world, as the noise does on the boat (docs/experiments.md, "Each planner
against itself"). j = 0 (the default) starts exactly where asked, whatever the seed.
"""

from __future__ import annotations

import numpy as np

from asvsim.core import rng


def trial_start(cfg, world) -> np.ndarray:
    """The (2,) start [m, ENU] of trial ``cfg`` on ``world``; WorldError if on land or outside."""
    base = np.asarray(cfg.start_xy if cfg.start_xy is not None else world.default_start, dtype=float)
    jitter = cfg.kinematic.start_jitter_m
    if cfg.platform == "kinematic" and jitter > 0.0:
        base = base + rng.stream(cfg.seed, "kinematic.start_jitter").uniform(-jitter, jitter, 2)
    return world.check_start(base)
