"""Reference-curve machinery on fake trials: window means, the band, the change report."""

import math

import numpy as np
import pytest
from tests.experiments.test_sweep_run import RUNNER, FakeTrialConfig, fake_curve

from asvsim.experiments.executors import LocalExecutor
from asvsim.experiments.config import SweepConfig
from asvsim.experiments.reference import (ReferenceSet, band_violations, calibrate, diff_report,
                                    geometric_mean, load_reference, measure, save_reference,
                                    window_means)

REF = ReferenceSet(name="fake", sweep=SweepConfig(planners=("informative", "random"),
                                                  seeds=(0, 1, 2), trial={"samples": 60}),
                   windows=((1, 10), (11, 30), (31, 60)),
                   tolerance={"informative": 0.2, "random": 0.2},
                   weakened={"capacity 10": {"capacity": 10}})


def _measure(tmp_path, sub, **kw):
    return measure(REF, tmp_path / sub, LocalExecutor(in_process=True), runner=RUNNER,
                   config_cls=FakeTrialConfig, **kw)


def test_geometric_mean_and_window_means():
    assert geometric_mean([1.0, 4.0]) == pytest.approx(2.0)
    assert math.isnan(geometric_mean([1.0, math.nan]))
    assert math.isnan(geometric_mean([]))
    curve = {"sample": np.arange(1.0, 7.0), "nmse": np.array([1, 2, 4, 8, 16, np.inf])}
    got = window_means(curve, "nmse", ((1, 3), (4, 5), (5, 6), (7, 9)))
    assert got[0] == pytest.approx(2.0) and got[1] == pytest.approx(math.sqrt(128))
    assert math.isnan(got[2]) and math.isnan(got[3])  # a diverged value; an empty window


def test_measure_summarises_each_trial_per_window(tmp_path):
    got = _measure(tmp_path, "a")
    for planner in ("informative", "random"):
        curves = [fake_curve(FakeTrialConfig(planner=planner, seed=s, samples=60))
                  for s in (0, 1, 2)]
        for i, (a, b) in enumerate(REF.windows):
            per_trial = [np.exp(np.mean(np.log(c[a - 1:b]))) for c in curves]
            assert got["curves"][planner]["per_trial"]["lake/seed1"][i] == \
                pytest.approx(per_trial[1])
            assert got["curves"][planner]["geomean"][i] == pytest.approx(
                np.exp(np.mean(np.log(per_trial))))


def test_band_passes_itself_and_catches_weaker_runs(tmp_path):
    ref = _measure(tmp_path, "ref")
    again = _measure(tmp_path, "again")
    assert band_violations(ref, again, planner="informative") == []
    # A weakened informative planner (random in its place) leaves the band...
    assert band_violations(ref, ref, planner="random", as_planner="informative")
    # ...and so does a smaller learner.
    small = _measure(tmp_path, "small", planners=("informative",), trial={"capacity": 10})
    assert small["trial"]["capacity"] == 10
    assert band_violations(ref, small, planner="informative")


def test_diff_report_and_storage(tmp_path):
    new = _measure(tmp_path, "a")
    first = diff_report(None, new)
    assert first[0] == "fake: new reference (no previous file)"
    value = new["curves"]["informative"]["geomean"][0]
    assert first[1] == f"fake/informative samples 1-10: {value:.4g}"
    assert len(first) == 1 + 2 * len(REF.windows)
    path = save_reference(tmp_path / "ref" / "fake.json", new)
    assert load_reference(path) == new
    assert load_reference(tmp_path / "missing.json") is None
    old = load_reference(path)
    old["curves"]["random"]["geomean"][0] *= 2.0
    lines = diff_report(old, new)
    flagged = [line for line in lines if "OUTSIDE BAND" in line]
    assert len(flagged) == 1 and flagged[0].startswith("fake/random samples 1-10:")
    assert "-50.0%" in flagged[0]


def test_calibration_tolerates_a_harmless_change_and_catches_regressions(tmp_path):
    lines = calibrate(REF, tmp_path, LocalExecutor(in_process=True), runner=RUNNER,
                      config_cls=FakeTrialConfig,
                      perturbations={"ignored start": {"start_xy": [1.0, 1.0]}})
    assert len(lines) == 2 + 1 + 1  # both planners perturbed; random-as-informative; capacity
    perturbed = [line for line in lines if line.startswith("perturbation")]
    assert all(line.endswith("tolerated") and "1.000  " in line for line in perturbed)
    assert all(line.endswith("caught") for line in lines if line.startswith("regression"))
