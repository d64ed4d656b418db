"""Issue 13's rows and checks (informative-path), on hand-made trial folders with known answers."""

import runpy

import numpy as np
import pytest

from asvsim.experiments.analysis import UNKNOWN, Bounded
from asvsim.experiments.compare import (
    LAKES,
    FamilySpec,
    Row,
    check_path_claim1,
    check_path_claim2,
    check_path_versus_informative,
    claim1_strict,
    claim2,
    family_report,
    load_trials,
    path_boat_rows,
)
from tests.experiments.test_sweep_compare import (
    AT,
    SCRIPT,
    B,
    FakeSweep,
    _family_sweeps,
    family_of,
    step_curve,
)

PATH = "informative-path"


def test_claim_rows_for_informative_path_read_its_own_curve(tmp_path):
    sweep = FakeSweep(tmp_path)
    end = {"sweep_end_sample": 120}
    sweep.add("w1", "lawnmower-low", step_curve(B, {1: 1.0, 120: 0.08}), summary=end)
    sweep.add("w1", "lawnmower-high", step_curve(B, {1: 1.0, 120: 0.02}), summary=end)
    sweep.add("w1", "informative", step_curve(B, {1: 0.5}))
    sweep.add("w1", PATH, step_curve(B, {1: 1.0, 60: 0.04, 72: 0.02}))
    sweep.add("w2", "lawnmower-low", step_curve(B, {1: 1.0}), summary={"sweep_end_sample": None})
    sweep.add("w2", "lawnmower-high", step_curve(B, {1: 1.0}), summary={"sweep_end_sample": None})
    sweep.add("w2", "informative", step_curve(B, {1: 0.5}))
    sweep.add("w2", PATH, step_curve(B, {1: 0.1}))
    family = family_of(sweep)
    row = claim2(family, PATH)
    assert row.key == "claim2_informative_path" and "informative-path's NMSE" in row.what
    assert row.values["w1"] == Bounded.exact(0.02 / 0.08)      # both at sample 120
    assert row.details["w1"]["informative_path_nmse"] == 0.02
    assert row.values["w2"] == UNKNOWN                          # no sweep end
    strict = claim1_strict(family, PATH)
    assert strict.values["w1"] == Bounded.exact(72 / 120)
    assert strict.values["w2"] == UNKNOWN
    assert claim2(family).key == "claim2"                      # informative's row keeps its key


def test_claim2_check_counts_worlds_below_and_the_median():
    def row_of(ratios):
        return Row("claim2_informative_path", "x", "y", dict(ratios), {w: {} for w in ratios})

    ok = check_path_claim2(row_of({"a": Bounded.exact(0.5), "b": Bounded.exact(0.9),
                                   "c": Bounded.exact(1.2)}), below_min=2)
    assert ok.passed is True and ok.measured.startswith("below on 2 of 3")
    assert check_path_claim2(row_of({"a": Bounded.exact(0.5), "b": Bounded.exact(1.1),
                                     "c": Bounded.exact(1.2)}), below_min=2).passed is False
    # An unknown world could go either way: undecided.
    assert check_path_claim2(row_of({"a": Bounded.exact(0.5), "b": UNKNOWN,
                                     "c": Bounded.exact(0.7)}), below_min=3).passed is None
    # Enough worlds below but the median above 1 fails (two of five below, median 1.3).
    five = {w: Bounded.exact(v) for w, v in zip("abcde", (0.2, 0.3, 1.3, 1.4, 1.5))}
    assert check_path_claim2(row_of(five), below_min=2).passed is False
    claim1 = check_path_claim1(row_of({"a": Bounded.exact(0.5), "b": Bounded.exact(0.55),
                                       "c": Bounded.exact(0.9)}))
    assert claim1.passed is True and "median 0.55" in claim1.measured


def test_versus_informative_takes_medians_over_worlds_sample_by_sample(tmp_path):
    sweep = FakeSweep(tmp_path)
    s = np.arange(1, B + 1)
    base = 0.01 + np.exp(-s / 30)
    for world, factor in (("w1", 1.05), ("w2", 1.08), ("w3", 40.0)):   # w3: an outlier world
        sweep.add(world, "informative", base)
        path = factor * base
        path[249] = 1.3 * base[249] if world != "w3" else path[249]    # sample 250
        sweep.add(world, PATH, path)
    check = check_path_versus_informative(family_of(sweep))
    # The median over worlds is w1/w2's: 1.08 x everywhere but 1.3 x at sample 250.
    assert check.passed is False
    assert check.measured.startswith("max 1.3 at sample 250; 1 of 100 samples above")
    assert check_path_versus_informative(family_of(sweep), tolerance=1.31).passed is True


def test_family_report_adds_path_rows_only_with_path_trials(tmp_path):
    _family_sweeps(tmp_path)
    runs = runpy.run_path(str(SCRIPT))
    read_family = runs["read_family"]
    plain = read_family(tmp_path, ("paper_lakes", "paper_lakes_random"), ("paper_lakes_path",))
    assert "claim2_informative_path" not in family_report(LAKES, plain, at=AT).rows
    path = FakeSweep(tmp_path / "paper_lakes_path")
    s = np.arange(1, B + 1)
    for world in ("lake", "lake:0"):
        path.add(world, PATH, 0.005 + np.exp(-s / 20))
    path.close()
    family = read_family(tmp_path, ("paper_lakes", "paper_lakes_random"), ("paper_lakes_path",))
    report = family_report(FamilySpec("lakes", 0.55, path_below_low_min=2), family, at=AT)
    assert {"claim2_informative_path", "claim1_strict_informative_path"} <= set(report.rows)
    assert report.checks["path_claim2"].passed is True           # 0.005 + ... < 0.03 + ... at 250
    assert report.checks["path_vs_informative"].passed is True   # always below informative
    main = runs["main"]
    assert main(["--runs", str(tmp_path), "--at", str(AT)]) == 0
    table = (tmp_path / "table.md").read_text()
    assert "claim 2: informative-path's NMSE / lawnmower-low's" in table
    assert "informative-path below lawnmower-low at its sweep end" in table


def test_path_boat_rows_pair_informative_path_with_informative(tmp_path):
    sweep = FakeSweep(tmp_path)
    for seed, (ours, theirs) in enumerate(((0.1, 0.2), (0.3, 0.2), (0.1, 0.4))):
        sweep.add("lake", PATH, [1.0, ours], seed=seed, platform="mujoco")
        sweep.add("lake", "informative", [1.0, theirs], seed=seed, platform="mujoco")
    rows = path_boat_rows(load_trials(sweep.close()))
    diff = rows[2]
    assert "informative-path lower in 2/3" in diff.what
    assert diff.values["lake seed 1"].lo == pytest.approx(4 * 0.2 - 4 * 0.3)   # final MSE = 4 NMSE
