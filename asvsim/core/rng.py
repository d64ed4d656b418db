"""Per-component random streams spawned from one trial seed.

Every stochastic component (a sensor's noise, the wind gusts, a random planner)
draws from its own ``numpy.random.Generator``. The stream is keyed by the
component's *name*, not by creation order, so adding or removing a component
never changes another's noise: same seed and config, identical outputs.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of component ``name`` (e.g. ``"sensors.imu"``) for trial ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if not name:
        raise ValueError("stream name must be a non-empty string")
    key = zlib.crc32(name.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(key,)))
