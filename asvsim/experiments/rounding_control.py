"""The noise floor of a comparison: one planner against itself, rerun with an immaterial change.

The closed loop is chaotic: a change in the last bits of the learner's arithmetic (same
maths, another order of operations), or a start moved by 1 mm, changes which
re-estimations are accepted, so the routes and the curves that follow. Two sweeps of the
same planner on the same worlds that differ only so (``before`` and ``after``: e.g. the
comparison runs before and after a change that keeps the algorithm's maths, or
experiments/control_start_lakes.toml) show how far apart the issue-13 criteria put a
planner and itself:

* at lawnmower-low's sweep end (read from ``before``): the per-world NMSE ratio
  after / before, and on how many worlds it is below 1 (the form of "below lawnmower-low
  on >= 8 of 11");
* after sample ``after_sample``: the per-sample ratio of the medians over worlds (the form
  of "never worse than informative by 10 %"), its largest and smallest values and how many
  samples lie beyond ``tolerance`` either way.

A criterion that a planner fails against itself cannot separate two planners.
"""

from __future__ import annotations

import numpy as np

from asvsim.errors import SweepError
from asvsim.experiments.compare import (LAWNMOWER_LOW, Family, at_sample, median_curve,
                                        median_over_worlds, runs_of, sweep_end_of)


def _nmse(family: Family, world: str, planner: str, n: int) -> float:
    return at_sample(*median_curve(runs_of(family, world, planner), "nmse"), n, f"{world} / {planner}")


def rounding_control(before: Family, after: Family, planner: str, after_sample: int = 200,
                     tolerance: float = 1.1) -> dict:
    """How ``planner``'s trials in ``after`` compare with its trials in ``before`` (same worlds).

    Returns {"planner", "worlds", "at_sweep_end": {world: ratio, ...} with "below" (count of
    ratios < 1), "n" and "median", and "curve": "max", "max_at", "min", "min_at" of the ratio
    of the medians over worlds after ``after_sample``, "above" (> ``tolerance``), "under"
    (< 1 / ``tolerance``), "samples"}. SweepError if the worlds differ.
    """
    if list(before) != list(after):
        raise SweepError(f"{planner}: the two sweeps have other worlds ({list(before)} against "
                         f"{list(after)})")
    at_end = {}
    for world in before:
        end = sweep_end_of(runs_of(before, world, LAWNMOWER_LOW))
        if end is not None:
            at_end[world] = _nmse(after, world, planner, end) / _nmse(before, world, planner, end)
    samples, ours = median_over_worlds(after, planner)
    theirs = median_over_worlds(before, planner)[1]
    if not np.array_equal(samples, median_over_worlds(before, planner)[0]):
        raise SweepError(f"{planner}: the two sweeps recorded other sample counts")
    window = samples > after_sample
    if not window.any():
        raise SweepError(f"{planner}: no samples after {after_sample}")
    ratio, where = ours[window] / theirs[window], samples[window]
    ratios = np.array(list(at_end.values()))
    return {
        "planner": planner,
        "worlds": len(before),
        "at_sweep_end": {"ratios": at_end, "below": int(np.count_nonzero(ratios < 1.0)), "n": ratios.size,
                         "median": float(np.median(ratios)) if ratios.size else float("nan")},
        "curve": {"max": float(ratio.max()), "max_at": int(where[ratio.argmax()]),
                  "min": float(ratio.min()), "min_at": int(where[ratio.argmin()]),
                  "above": int(np.count_nonzero(ratio > tolerance)),
                  "under": int(np.count_nonzero(ratio < 1.0 / tolerance)), "samples": int(ratio.size),
                  "after_sample": after_sample, "tolerance": tolerance},
    }
