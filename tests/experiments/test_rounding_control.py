"""A planner against itself (asvsim.experiments.rounding_control), on hand-made sweeps with known answers."""

import numpy as np
import pytest

from asvsim.errors import SweepError
from asvsim.experiments.rounding_control import rounding_control
from tests.experiments.test_sweep_compare import B, FakeSweep, family_of, step_curve

END = {"sweep_end_sample": 120}


def _sweep(folder, informative: dict) -> FakeSweep:
    """Two worlds, lawnmower-low ending its sweep at 120 (w2: not within the budget)."""
    sweep = FakeSweep(folder)
    sweep.add("w1", "lawnmower-low", step_curve(B, {1: 1.0, 120: 0.1}), summary=END)
    sweep.add("w2", "lawnmower-low", step_curve(B, {1: 1.0}), summary={"sweep_end_sample": None})
    for world, levels in informative.items():
        sweep.add(world, "informative", step_curve(B, levels))
    return sweep


def test_the_same_trials_agree_exactly(tmp_path):
    levels = {"w1": {1: 1.0, 50: 0.2}, "w2": {1: 0.8, 90: 0.3}}
    a, b = family_of(_sweep(tmp_path / "a", levels)), family_of(_sweep(tmp_path / "b", levels))
    got = rounding_control(a, b, "informative")
    assert got["at_sweep_end"]["ratios"] == {"w1": 1.0}  # w2 has no sweep end: left out
    assert (got["at_sweep_end"]["below"], got["at_sweep_end"]["n"]) == (0, 1)
    curve = got["curve"]
    assert curve["max"] == curve["min"] == 1.0 and curve["above"] == curve["under"] == 0
    assert curve["samples"] == B - 200


def test_ratios_at_the_sweep_end_and_of_the_medians_over_worlds(tmp_path):
    before = family_of(_sweep(tmp_path / "a", {"w1": {1: 1.0, 100: 0.2}, "w2": {1: 0.4}}))
    # w1 is 1.5x worse from sample 250 and w2 0.5x from 280: the median of two is their mean.
    after = family_of(_sweep(tmp_path / "b", {"w1": {1: 1.0, 100: 0.2, 250: 0.3}, "w2": {1: 0.4, 280: 0.2}}))
    got = rounding_control(before, after, "informative")
    assert got["at_sweep_end"]["ratios"] == {"w1": 1.0}  # at 120 both are 0.2
    ratio = np.ones(B - 200)
    s = np.arange(201, B + 1)
    ratio[(s >= 250) & (s < 280)] = (0.3 + 0.4) / (0.2 + 0.4)
    ratio[s >= 280] = (0.3 + 0.2) / (0.2 + 0.4)
    curve = got["curve"]
    assert curve["max"] == pytest.approx(ratio.max()) and curve["max_at"] == 250
    assert curve["min"] == pytest.approx(ratio.min()) and curve["min_at"] == 280
    assert curve["above"] == int(np.count_nonzero(ratio > 1.1)) == 30
    assert curve["under"] == int(np.count_nonzero(ratio < 1 / 1.1)) == B - 279


def test_other_worlds_are_refused(tmp_path):
    a = family_of(_sweep(tmp_path / "a", {"w1": {1: 1.0}, "w2": {1: 1.0}}))
    sweep = FakeSweep(tmp_path / "b")
    sweep.add("w1", "lawnmower-low", step_curve(B, {1: 1.0}), summary=END)
    sweep.add("w1", "informative", step_curve(B, {1: 1.0}))
    with pytest.raises(SweepError, match="other worlds"):
        rounding_control(a, family_of(sweep), "informative")
