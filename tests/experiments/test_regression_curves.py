"""Regression tests on the error-vs-samples curves: kinematic trials on four lakes, and a
short run of the full MuJoCo boat.

The stored references are tests/reference/<set>.json; regenerate them with
``python scripts/update_reference_curves.py`` (it reports what changed) when a change is
meant to move the curves, and say why in the commit. The band: each sample window's
geometric-mean error over the set within a factor 1 + tolerance of the stored value
(asvsim.experiments.reference explains the choice, docs/experiments.md its calibration).
"""

from pathlib import Path

import pytest

from asvsim.experiments.executors import LocalExecutor
from asvsim.experiments.reference import REFERENCE_SETS, band_violations, load_reference, measure

pytestmark = pytest.mark.slow

REFERENCES = {name: load_reference(Path(__file__).resolve().parents[1] / "reference" / f"{name}.json")
              for name in REFERENCE_SETS}

#: The paper's ordering asserted per set: (window index, planners informative must beat).
#: Kinematic: over samples 301-800. Not over 1-300, where every planner is at NMSE about
#: 0.7 (the prior mean, the first sounding, dominates; random is level with informative),
#: nor over 801-1500, where lawnmower-low has finished its sweep and maps better
#: (docs/experiments.md). MuJoCo: no claim; that set runs the informative planner only.
#: The weakened learners (REFERENCE_SETS[...].weakened) the band must catch, per set. Kinematic:
#: the mildest ones calibrated (capacity 50 moves the last window x1.66, capacity 30 x2.4,
#: against a band of x1.45, now x1.35); MuJoCo: one weakened learner only, as each set costs ~4 boat trials.
# mujoco-short (session 4, identified controller model): capacity 10 x2.54, a 2 m start x3.2 and a
# 2 m lengthscale kept fixed x4.2 over samples 251-550, against a band of x2; the last is tested.
# kinematic-lake with the second issue-12 learner (tied mean term, stated noise floor), measured
# against its reference (each weakened variant of REFERENCE_SETS run through reference.measure, 2026-12-17):
# capacity 10 x1.11/2.66/11.7, capacity 30 x0.95/0.84/2.28, capacity 50 x0.99/0.71/1.36 over
# the three windows; capacity 50 stays about on the edge of the band (x1.45, since session 4
# x1.35: `--calibrate` measured capacity 50 at x1.36), so the mildest one tested is capacity 30.
WEAKENED_TESTED = {"kinematic-lake": ("capacity 30",),
                   "mujoco-short": ("lengthscale 2 m, fixed",)}

ORDERING = {"kinematic-lake": [(1, ("random", "lawnmower-high", "lawnmower-low"))]}


@pytest.fixture(scope="module", params=sorted(REFERENCE_SETS))
def case(request, tmp_path_factory):
    """(reference set, stored reference, freshly measured curves) for each set."""
    ref_set, stored = REFERENCE_SETS[request.param], REFERENCES[request.param]
    if stored is None:
        pytest.skip(f"no stored reference for {request.param}: run "
                    "python scripts/update_reference_curves.py")
    return ref_set, stored, measure(ref_set, tmp_path_factory.mktemp(request.param),
                                    LocalExecutor(2))


def test_reference_matches_its_definition(case):
    ref_set, stored, _ = case
    assert stored["windows"] == [list(w) for w in ref_set.windows]
    assert stored["trial"] == dict(ref_set.sweep.trial)
    assert stored["worlds"] == list(ref_set.sweep.worlds)
    assert stored["tolerance"] == dict(ref_set.tolerance)
    assert sorted(stored["curves"]) == sorted(ref_set.sweep.planners)


def test_every_planner_stays_within_its_band(case):
    ref_set, stored, measured = case
    for planner in ref_set.sweep.planners:
        assert band_violations(stored, measured, planner=planner) == []


@pytest.mark.parametrize("case", [n for n, r in REFERENCE_SETS.items()
                                  if "random" in r.sweep.planners], indirect=True)
def test_band_catches_random_in_place_of_informative(case):
    _, stored, measured = case
    assert band_violations(stored, measured, planner="random", as_planner="informative")


def test_band_catches_a_weakened_learner(case, tmp_path):
    ref_set, stored, _ = case
    for label in WEAKENED_TESTED[ref_set.name]:
        weak = measure(ref_set, tmp_path / label.replace(" ", "_"), LocalExecutor(2),
                       planners=("informative",), trial=ref_set.weakened[label])
        assert band_violations(stored, weak, planner="informative"), label


@pytest.mark.parametrize("case", [n for n, claims in ORDERING.items() if claims],
                         indirect=True)
def test_informative_maps_best_at_the_stated_sample_counts(case):
    """The paper's ordering over the set (geometric mean), and informative below random in
    all but at most one of the set's trials."""
    ref_set, _, measured = case
    curves = measured["curves"]
    for window, others in ORDERING[ref_set.name]:
        inf = curves["informative"]["geomean"][window]
        for other in others:
            assert inf < curves[other]["geomean"][window], (other, ref_set.windows[window])
        trials = curves["informative"]["per_trial"]
        wins = sum(trials[t][window] < curves["random"]["per_trial"][t][window] for t in trials)
        assert wins >= len(trials) - 1, ref_set.windows[window]
