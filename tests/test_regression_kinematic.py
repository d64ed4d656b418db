"""Regression tests on the NMSE-vs-samples curves of kinematic trials on four lakes.

The stored reference is tests/reference/kinematic-lake.json; regenerate it with
``python scripts/update_reference_curves.py`` (it reports what changed) when a change is
meant to move the curves, and say why in the commit. The band: each sample window's
geometric-mean NMSE over the lake set within a factor 1 + tolerance of the stored value
(asvsim.sweep_reference explains the choice and docs/experiments.md its calibration).
"""

from pathlib import Path

import pytest

from asvsim.executors import LocalExecutor
from asvsim.sweep_reference import REFERENCE_SETS, band_violations, load_reference, measure

REF_SET = REFERENCE_SETS["kinematic-lake"]
REFERENCE = load_reference(Path(__file__).parent / "reference" / f"{REF_SET.name}.json")
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(REFERENCE is None, reason="no stored reference: run "
                                 "python scripts/update_reference_curves.py")]


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    return measure(REF_SET, tmp_path_factory.mktemp("kin"), LocalExecutor(2))


def test_reference_matches_its_definition():
    assert REFERENCE["windows"] == [list(w) for w in REF_SET.windows]
    assert REFERENCE["trial"] == dict(REF_SET.sweep.trial)
    assert REFERENCE["worlds"] == list(REF_SET.sweep.worlds)
    assert sorted(REFERENCE["curves"]) == sorted(REF_SET.sweep.planners)


@pytest.mark.parametrize("planner", REF_SET.sweep.planners)
def test_curves_stay_within_the_band(measured, planner):
    assert band_violations(REFERENCE, measured, planner=planner) == []


def test_band_catches_random_in_place_of_informative(measured):
    assert band_violations(REFERENCE, measured, planner="random", as_planner="informative")


def test_band_catches_a_tiny_learner(tmp_path):
    weak = measure(REF_SET, tmp_path, LocalExecutor(2), planners=("informative",),
                   trial={"capacity": 10})
    assert band_violations(REFERENCE, weak, planner="informative")


@pytest.mark.parametrize("window", [0, 1])
def test_informative_maps_best_over_the_first_800_samples(measured, window):
    """The paper's ordering at a fixed budget (samples 1-300 and 301-800), over the lake set;
    and informative below random on at least three of the four lakes. (Later, lawnmower-low
    finishes its sweep and beats informative on some lakes: docs/experiments.md.)"""
    curves = measured["curves"]
    inf = curves["informative"]["geomean"][window]
    for other in ("random", "lawnmower-high", "lawnmower-low"):
        assert inf < curves[other]["geomean"][window], other
    trials = curves["informative"]["per_trial"]
    wins = sum(trials[t][window] < curves["random"]["per_trial"][t][window] for t in trials)
    assert wins >= len(trials) - 1
