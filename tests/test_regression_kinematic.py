"""Regression tests on the MSE-vs-samples curves of short kinematic trials.

The stored reference is tests/reference/kinematic-lake.json; regenerate it with
``python scripts/update_reference_curves.py`` (it reports what changed) when a change is
meant to move the curves, and say why in the commit. The band is the seed-set geometric
mean within a factor 1 + tolerance at each checkpoint (asvsim.sweep_reference).
"""

from pathlib import Path

import pytest

from asvsim.executors import LocalExecutor
from asvsim.sweep_reference import REFERENCE_SETS, band_violations, load_reference, measure

REF_SET = REFERENCE_SETS["kinematic-lake"]
REFERENCE = load_reference(Path(__file__).parent / "reference" / f"{REF_SET.name}.json")
pytestmark = pytest.mark.skipif(REFERENCE is None, reason="no stored reference: run "
                                "python scripts/update_reference_curves.py")


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    return measure(REF_SET, tmp_path_factory.mktemp("kin"), LocalExecutor(2))


def _at(curves, planner, n):
    return curves["curves"][planner]["geomean"][curves["checkpoints"].index(n)]


def test_reference_matches_its_definition():
    assert REFERENCE["checkpoints"] == list(REF_SET.checkpoints)
    assert REFERENCE["trial"] == dict(REF_SET.sweep.trial)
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


@pytest.mark.parametrize("n", [200, 300])
def test_informative_maps_best_at_fixed_sample_counts(measured, n):
    """The paper's ordering at a fixed budget, over the lake set (geometric mean) and in
    most of its trials."""
    inf = _at(measured, "informative", n)
    for other in ("random", "lawnmower-high", "lawnmower-low"):
        assert inf < _at(measured, other, n), other
    i = measured["checkpoints"].index(n)
    trials = measured["curves"]["informative"]["per_trial"]
    wins = sum(trials[t][i] < measured["curves"]["random"]["per_trial"][t][i] for t in trials)
    assert wins >= len(trials) - 1
