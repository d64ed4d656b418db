"""Truth fields over time: static bathymetry, or piecewise-static frames (the paper's dynamic case).

A field maps the mission's sample count to the frame in force: the paper
changes its environment every K sampling operations (K = 200), static in
between. Frames are Bathymetry grids on one common grid, made on demand and
cached (a trial visits each frame once, in order).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from asvsim.world.bathymetry import Bathymetry


class StaticField:
    """One frame for the whole trial."""

    def __init__(self, bathymetry: Bathymetry):
        self.bathymetry = bathymetry
        self.period_samples: int | None = None

    def frame_index(self, sample: int) -> int:
        """Always frame 0."""
        return 0

    def frame(self, index: int) -> Bathymetry:
        """The bathymetry (``index`` must be 0)."""
        if index != 0:
            raise ValueError(f"a static field has only frame 0, asked for {index}")
        return self.bathymetry


class PiecewiseStaticField:
    """Frame ``k = sample // period_samples`` of ``make_frame(k)``; frames share frame 0's grid."""

    def __init__(self, make_frame: Callable[[int], Bathymetry], period_samples: int):
        if isinstance(period_samples, bool) or not isinstance(period_samples, (int, np.integer)) \
                or period_samples < 1:
            raise ValueError(f"period_samples must be a positive integer, got {period_samples!r}")
        self._make_frame = make_frame
        self.period_samples = int(period_samples)
        self._cache: dict[int, Bathymetry] = {}
        self.bathymetry = self.frame(0)

    def frame_index(self, sample: int) -> int:
        """The frame in force once ``sample`` samples have been taken."""
        if sample < 0:
            raise ValueError(f"sample must be >= 0, got {sample}")
        return sample // self.period_samples

    def frame(self, index: int) -> Bathymetry:
        """Frame ``index`` (made on first use, then cached)."""
        if index not in self._cache:
            frame = self._make_frame(index)
            if index and (frame.x.shape != self.bathymetry.x.shape or frame.y.shape != self.bathymetry.y.shape):
                raise ValueError(f"frame {index} is not on frame 0's grid")
            self._cache[index] = frame
        return self._cache[index]
