"""Boustrophedon (lawnmower) sweeps of the feasible area: the paper's non-adaptive baseline.

Sweep lines run along ``heading`` (ENU, 0 = east, counter-clockwise) and are
``spacing`` apart. Across the box's extent C (its width measured along the line
normal) there are N = ceil(C / spacing) lines, centred on the box, so the outer
lines sit at most spacing/2 inside its edges and every point of the box is
within spacing/2 of a line. Where a run ends at a slanting shore (or a corner
cut by a slanted line) the sliver beyond is reached only by the neighbouring
line, within one spacing (see docs/planning.md). Each line is sampled every ``resolution`` metres and
clipped to its feasible (water) runs; a run is shortened by ``margin`` at both
ends and dropped if nothing is left. Waypoints are the run end points, alternate
lines traversed in opposite directions. Waypoints are always feasible; the
straight transit between two runs (across a bay, or to the next line) is not
checked against land.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import finite, positive_int
from .area import Area, MaskLike, check_point
from .tsp import polyline_length

#: Samples to finish the sweep for the presets: the paper's high-resolution
#: lawnmower took 1812 sampling operations, the low-resolution one about 1000.
PRESET_SAMPLES = {"high": 1812, "low": 1000}


class NoSweepError(ValueError):
    """No sweep line at the requested spacing crosses the feasible area."""


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of the maximal runs of True in a 1-D bool array."""
    padded = np.concatenate([[False], flags, [False]]).astype(np.int8)
    edges = np.diff(padded)
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1))


class LawnmowerPlanner:
    """Sweep the area once along parallel lines ``spacing`` [m] apart, heading ``heading`` [rad].

    bounds/mask: the feasible area (see :mod:`planning.area`).
    resolution: step [m] at which lines are tested for water (default min(1, spacing/4)).
    margin: distance [m] each water run is shortened at both ends (shore clearance).

    Attributes: ``segments`` list of (2, 2) arrays, the clipped sweep runs in
    traversal order; ``waypoints`` (w, 2) their end points. ``plan`` returns the
    whole sweep once (oriented to begin near the start) and then the planner is
    ``exhausted``; ``reset()`` re-arms it.
    """

    def __init__(self, spacing: float, heading: float = 0.0, *, bounds, mask: MaskLike = None,
                 resolution: float | None = None, margin: float = 0.0):
        self.spacing = finite(spacing, "spacing", gt=0, unit="m")
        self.heading = finite(heading, "heading", unit="rad")
        self.resolution = (min(1.0, self.spacing / 4) if resolution is None
                           else finite(resolution, "resolution", gt=0, unit="m"))
        self.margin = finite(margin, "margin", ge=0, unit="m")
        self.area = Area(bounds, mask)
        self._lines = self._sweep()
        self.segments = [seg for line in self._lines for seg in line]
        if not self.segments:
            raise NoSweepError(f"no sweep line at spacing {spacing} m crosses the feasible area "
                               f"(margin {margin} m)")
        self.waypoints = np.vstack(self.segments)
        self.waypoints.setflags(write=False)
        self._used = False

    @classmethod
    def preset(cls, level: str, bounds, mask: MaskLike = None, heading: float = 0.0,
               speed: float = 1.5, ping_rate: float = 1.0, max_lines: int = 1000,
               **kwargs) -> "LawnmowerPlanner":
        """The "high" or "low" resolution sweep: the spacing whose sweep takes
        PRESET_SAMPLES[level] pings to finish at ``speed`` [m/s] and ``ping_rate`` [Hz].

        The sweep length L(N) is measured for N = 1, 2, ... lines (spacing = C/N)
        on the actual area; the N whose L(N) ping_rate / speed is closest to the
        target is chosen. The 1812 : 1000 ratio is the paper's.

        When a sweep misses the water, the densest one (``max_lines`` lines) is
        tried once, so an area no sweep crosses (water runs no longer than twice
        the margin) is refused at once with NoSweepError instead of after trying
        every count: its lines lie closer together than the rows of any grid of
        up to ``max_lines`` rows, so a run that they all miss, no sparser sweep finds.
        """
        if level not in PRESET_SAMPLES:
            raise ValueError(f"level must be one of {sorted(PRESET_SAMPLES)}, got {level!r}")
        heading = finite(heading, "heading", unit="rad")
        finite(speed, "speed", gt=0, unit="m/s")
        finite(ping_rate, "ping_rate", gt=0, unit="Hz")
        max_lines = positive_int(max_lines, "max_lines")
        target = PRESET_SAMPLES[level]
        extent = _across_extent(Area(bounds, mask).bounds, heading)
        best, best_err, densest_tried = None, math.inf, False
        for lines in range(1, max_lines + 1):
            try:
                planner = cls(extent / lines, heading, bounds=bounds, mask=mask, **kwargs)
            except NoSweepError:
                if not densest_tried:  # too few lines to hit any water yet, or no sweep ever will
                    cls._densest(extent, max_lines, heading, bounds, mask, kwargs)
                    densest_tried = True
                continue
            samples = planner.sweep_samples(speed, ping_rate)
            if abs(samples - target) < best_err:
                best, best_err = planner, abs(samples - target)
            elif samples > target:
                break                 # past the target: more lines only lengthen the sweep
        return best

    @classmethod
    def _densest(cls, extent: float, max_lines: int, heading: float, bounds, mask, kwargs) -> None:
        """NoSweepError unless the sweep of ``max_lines`` lines across ``extent`` [m] hits water."""
        try:
            cls(extent / max_lines, heading, bounds=bounds, mask=mask, **kwargs)
        except NoSweepError:
            raise NoSweepError(f"no sweep of up to {max_lines} lines crosses the feasible area "
                               f"(margin {kwargs.get('margin', 0.0)} m)") from None

    @property
    def exhausted(self) -> bool:
        """True once the sweep has been handed out by :meth:`plan`."""
        return self._used

    def reset(self) -> None:
        """Make the sweep available again."""
        self._used = False

    def sweep_length(self) -> float:
        """Length [m] of the sweep from its first to its last waypoint, transits included."""
        return polyline_length(self.waypoints)

    def sweep_samples(self, speed: float = 1.5, ping_rate: float = 1.0) -> float:
        """Pings taken along the sweep at ``speed`` [m/s] and ``ping_rate`` [Hz]."""
        return self.sweep_length() * ping_rate / speed

    def plan(self, model, start_xy) -> np.ndarray:
        """The whole sweep (w, 2) [m], oriented to suit ``start_xy``; then exhausted.

        Of the four orientations (line order forwards or backwards, first line
        either way) the one with the shortest route start -> sweep end is used.
        ``model`` is ignored. An exhausted planner returns a (0, 2) array.
        """
        start = check_point("start_xy", start_xy, self.area)
        if self._used:
            return np.empty((0, 2))
        self._used = True
        # Running the first line the other way mirrors every line, runs in reverse.
        mirrored = np.vstack([seg[::-1] for line in self._lines for seg in line[::-1]])
        variants = [self.waypoints, self.waypoints[::-1], mirrored, mirrored[::-1]]
        cost = [polyline_length(np.vstack([start, v])) for v in variants]
        return np.array(variants[int(np.argmin(cost))])

    def _sweep(self) -> list[list[np.ndarray]]:
        """Per line, its clipped runs as (2, 2) [start; end] arrays in traversal order."""
        xmin, xmax, ymin, ymax = self.area.bounds
        along = np.array([math.cos(self.heading), math.sin(self.heading)])
        normal = np.array([-along[1], along[0]])
        corners = np.array([[xmin, ymin], [xmax, ymin], [xmin, ymax], [xmax, ymax]])
        centre = corners.mean(axis=0)
        t_half = np.max(np.abs((corners - centre) @ along))
        extent = _across_extent(self.area.bounds, self.heading)
        lines = max(1, math.ceil(extent / self.spacing - 1e-9))
        offsets = (np.arange(lines) - (lines - 1) / 2) * self.spacing
        steps = max(2, math.ceil(2 * t_half / self.resolution) + 1)
        t = np.linspace(-t_half, t_half, steps)
        dt = t[1] - t[0]
        trim = math.ceil(self.margin / dt - 1e-9)
        lines_runs = []
        for offset in offsets:
            pts = centre + offset * normal + t[:, None] * along
            runs = []
            for first, last in _runs(self.area.contains(pts[:, 0], pts[:, 1])):
                first, last = first + trim, last - trim
                if last > first:
                    runs.append(np.array([pts[first], pts[last]]))
            if not runs:
                continue                  # all land: skipped, so the next line still alternates
            if len(lines_runs) % 2:
                runs = [seg[::-1] for seg in runs[::-1]]
            lines_runs.append(runs)
        return lines_runs


def _across_extent(bounds, heading: float) -> float:
    """Width [m] of the box measured across lines of direction ``heading``."""
    xmin, xmax, ymin, ymax = bounds
    return abs(math.sin(heading)) * (xmax - xmin) + abs(math.cos(heading)) * (ymax - ymin)
