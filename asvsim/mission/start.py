"""Where a trial starts: ``start_xy`` or the world's default, checked, plus the kinematic jitter.

``kinematic.start_jitter_m`` j > 0 moves the kinematic platform's start by a seeded offset,
uniform in [-j, j] m on each axis (stream ``kinematic.start_jitter``), drawn again while it
would put the start off the water (a shore start sits on the water's edge): uniform over the
water part of the square, and the same for a seed whose first draw is on water. The kinematic loop is
chaotic: a start moved by 1 mm changes the first soundings in their last digits, then which
re-estimations are accepted, then the routes; so for the planners that draw no random numbers
(informative, informative-path, the lawnmowers) the seeds then give independent realisations
of a trial on one world, as the noise does on the boat (docs/experiments.md, "Each planner
against itself"). j = 0 (the default) starts exactly where asked, whatever the seed.
"""

from __future__ import annotations

import numpy as np

from asvsim.core import rng
from asvsim.errors import WorldError


#: Draws of the jitter before giving up (a start with water on a quarter of its square fails
#: all of them with probability 0.75^64 ~ 1e-8).
JITTER_DRAWS = 64


def trial_start(cfg, world) -> np.ndarray:
    """The (2,) start [m, ENU] of trial ``cfg`` on ``world``; WorldError if on land or outside."""
    base = world.check_start(cfg.start_xy if cfg.start_xy is not None else world.default_start)
    jitter = cfg.kinematic.start_jitter_m
    if cfg.platform != "kinematic" or jitter == 0.0:
        return base
    draws = rng.stream(cfg.seed, "kinematic.start_jitter")
    for _ in range(JITTER_DRAWS):
        moved = base + draws.uniform(-jitter, jitter, 2)
        if bool(world.bathymetry.in_water(moved[0], moved[1])):
            return moved
    raise WorldError(f"kinematic.start_jitter_m = {jitter:g}: {JITTER_DRAWS} draws around the start "
                     f"({base[0]:g}, {base[1]:g}) m all fell off the water of world {world.name!r}")
