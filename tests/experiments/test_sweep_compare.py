"""Issue 12's comparisons and acceptance checks, on hand-made trial folders with known answers.

Every trial here is a metrics.csv and a summary.json written by the test (no simulation),
so each figure can be stated in advance or computed independently (numpy's percentile for
the quartiles, plain loops for first crossings and medians over worlds).
"""

import csv
import json
import math
import runpy
from pathlib import Path

import numpy as np
import pytest

from asvsim.core.io import atomic_write_csv, atomic_write_json
from asvsim.errors import SweepError
from asvsim.experiments.analysis import UNKNOWN, Bounded, bounded_quantile, quantile, spread
from asvsim.experiments.compare import (BEGIN_MARK, END_MARK, LAKES, budget_of, check_below_flat_prior,
                                        check_below_one, check_below_random_median,
                                        check_reestimations, claim1_paper, claim1_strict, claim2,
                                        coverage, family_report, group_family, load_trials,
                                        own_sweep_end_nmse, per_world_records, platform_cost,
                                        reestimation_spikes, rho0_rows, boat_rows, dynamic_rows,
                                        versus_fixed,
                                        versus_random, world_list, write_report)

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "paper_comparisons.py"
DROP = object()  # a summary key or metrics column the trial did not record


class FakeSweep:
    """A sweep folder of hand-made trials: ``add`` writes one, ``close`` writes results.csv."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.rows = []

    def add(self, world, planner, nmse, seed=0, rho0=0.6, platform="kinematic", columns=None,
            summary=None, status="done"):
        nmse = np.asarray(nmse, dtype=float)
        tid = f"{world.replace(':', '-')}__{planner}__{platform}__rho{rho0:g}__seed{seed}"
        cols = {"sample": np.arange(1, nmse.size + 1), "mse": 4 * nmse, "nmse": nmse,
                "reestimated": np.zeros(nmse.size, dtype=int),
                "coverage95": np.full(nmse.size, 0.95), "coverage95_nugget": np.full(nmse.size, 0.97)}
        cols.update(columns or {})
        cols = {k: v for k, v in cols.items() if v is not DROP}
        atomic_write_csv(self.folder / tid / "metrics.csv", list(cols), zip(*cols.values()))
        info = {"samples": int(nmse.size), "final_nmse": float(nmse[-1]),
                "final_mse": float(4 * nmse[-1]), "flat_prior_nmse": 2.0,
                "sweep_end_sample": None}
        info.update(summary or {})
        atomic_write_json(self.folder / tid / "summary.json",
                          {k: v for k, v in info.items() if v is not DROP})
        self.rows.append([tid, world, planner, platform, rho0, seed, status])
        return self

    def close(self):
        atomic_write_csv(self.folder / "results.csv",
                         ["trial_id", "world", "planner", "platform", "rho0", "seed", "status"],
                         self.rows)
        return self.folder


def family_of(*sweeps):
    return group_family(t for s in sweeps for t in load_trials(s.close()))


def step_curve(n, levels):
    """NMSE per sample 1..n: ``levels`` maps a first sample to the value from there on."""
    out = np.empty(n)
    for start, value in sorted(levels.items()):
        out[start - 1:] = value
    return out


# ------------------------------------------------------------------ statistics


def test_quantile_matches_numpys_linear_percentile():
    rng = np.random.default_rng(1)
    for size in (1, 2, 5, 10, 11):
        x = rng.normal(size=size)
        for q in (0.0, 0.1, 0.25, 0.5, 0.75, 1.0):
            assert quantile(x, q) == pytest.approx(np.percentile(x, 100 * q), rel=1e-12)


def test_spread_of_exact_values_is_numpys_quartiles():
    rng = np.random.default_rng(2)
    x = rng.lognormal(size=11)
    s = spread(Bounded.exact(v) for v in x)
    q25, q50, q75 = np.percentile(x, [25, 50, 75])
    assert (s.q25.lo, s.median.lo, s.q75.lo) == pytest.approx((q25, q50, q75), rel=1e-12)
    assert all(q.is_exact for q in (s.q25, s.median, s.q75)) and (s.reached, s.n) == (11, 11)


@pytest.mark.parametrize("n_censored", [0, 1, 3, 6, 11])
def test_censored_quantiles_bracket_every_completion(n_censored):
    """Worlds that never reached the target have ratio <= bound: each quantile's interval is
    [numpy's quantile with those set arbitrarily low, numpy's with them at their bound], and
    exact when the two agree (it does not depend on the censored worlds)."""
    rng = np.random.default_rng(n_censored)
    bound = 0.5
    reached = rng.uniform(0.5, 1.2, 11 - n_censored)
    values = [Bounded.exact(v) for v in reached] + [Bounded(-math.inf, bound)] * n_censored
    s = spread(values)
    assert (s.reached, s.n) == (11 - n_censored, 11)
    for q, got in ((25, s.q25), (50, s.median), (75, s.q75)):
        low = np.percentile(np.r_[reached, [-1e9] * n_censored], q)
        lower = np.percentile(np.r_[reached, [-1e12] * n_censored], q)
        high = np.percentile(np.r_[reached, [bound] * n_censored], q)
        assert got.hi == pytest.approx(high, rel=1e-12)
        if low == lower:  # the quantile does not depend on the censored values
            assert got.is_exact and got.lo == pytest.approx(low, rel=1e-12)
        else:
            assert got.lo == -math.inf and got.text(2) == f"≤ {high:.2g}"


def test_bounded_texts_and_decisions():
    assert Bounded.exact(0.625).text() == "0.625"
    assert Bounded(-math.inf, 0.49975).text() == "≤ 0.5"
    assert Bounded(1.675, math.inf).text() == "≥ 1.68"
    assert UNKNOWN.text() == "unknown"
    assert Bounded(-math.inf, 0.5).at_most(0.55) is True
    assert Bounded(0.6, math.inf).at_most(0.55) is False
    assert Bounded(0.5, 0.6).at_most(0.55) is None
    assert bounded_quantile([UNKNOWN, Bounded.exact(1.0), Bounded.exact(2.0)], 0.5).lo == 1.0
    with pytest.raises(ValueError, match="lo <= hi"):
        Bounded(2.0, 1.0)


# ------------------------------------------------------------------ claims

B = 300  # every hand-made trial's sample budget
AT = 100  # claim 1's sample in these tests (the paper's 1000 of 2000)


def test_claim1_paper_ratio_and_a_world_not_reached(tmp_path):
    sweep = FakeSweep(tmp_path)
    # w1: informative's NMSE at sample 100 is 0.1; lawnmower-high first gets to <= 0.1 at 160
    # (0.1 exactly counts), so the ratio is 100 / 160. The row just before 100 differs, so
    # reading a neighbouring sample would give another target.
    sweep.add("w1", "informative", step_curve(B, {1: 1.0, 100: 0.1, 101: 0.05}))
    sweep.add("w1", "lawnmower-high", step_curve(B, {1: 1.0, 120: 0.2, 160: 0.1, 200: 0.01}))
    # w2: lawnmower-high never gets to informative's 0.02 within the 300 samples.
    sweep.add("w2", "informative", step_curve(B, {1: 1.0, 90: 0.02}))
    sweep.add("w2", "lawnmower-high", step_curve(B, {1: 1.0, 100: 0.03}))
    row = claim1_paper(family_of(sweep), at=AT)
    assert row.values["w1"] == Bounded.exact(100 / 160)
    assert row.details["w1"] == {"target_nmse": 0.1, "lawnmower_high_samples": 160}
    # Not reached: counted, shown, and bounded by 100 / (300 + 1), not dropped.
    assert row.values["w2"] == Bounded(-math.inf, 100 / 301)
    assert row.details["w2"]["lawnmower_high_samples"] is None
    s = row.spread
    assert (s.reached, s.n) == (1, 2)
    assert s.median.text() == "≤ 0.479"  # (0.625 + 0.3322) / 2 at most


def test_claim1_strict_reads_the_sweep_end_and_states_the_budget(tmp_path):
    sweep = FakeSweep(tmp_path)
    end = {"sweep_end_sample": 120}
    sweep.add("w1", "lawnmower-high", step_curve(B, {1: 1.0, 119: 0.3, 120: 0.2, 121: 0.1}),
              summary=end)
    sweep.add("w1", "informative", step_curve(B, {1: 1.0, 60: 0.2, 61: 0.15}))
    sweep.add("w2", "lawnmower-high", step_curve(B, {1: 1.0, 120: 0.01}), summary=end)
    sweep.add("w2", "informative", step_curve(B, {1: 1.0, 50: 0.02}))
    sweep.add("w3", "lawnmower-high", step_curve(B, {1: 1.0}), summary={"sweep_end_sample": None})
    sweep.add("w3", "informative", step_curve(B, {1: 0.1}))
    row = claim1_strict(family_of(sweep))
    assert row.values["w1"] == Bounded.exact(60 / 120)
    assert row.details["w1"]["target_nmse"] == 0.2 and row.details["w1"]["informative_samples"] == 60
    assert row.values["w2"] == Bounded(301 / 120, math.inf)  # never within the budget
    assert row.values["w3"] == UNKNOWN  # no sweep end, no target
    assert (row.spread.reached, row.spread.n) == (1, 3)
    assert "within 300" in row.what


def test_claim2_and_the_baselines_nmse_at_their_sweep_end(tmp_path):
    sweep = FakeSweep(tmp_path)
    sweep.add("w1", "lawnmower-low", step_curve(B, {1: 1.0, 80: 0.06, 81: 0.5}),
              summary={"sweep_end_sample": 80})
    sweep.add("w1", "informative", step_curve(B, {1: 1.0, 79: 0.5, 80: 0.03, 81: 0.001}))
    family = family_of(sweep)
    row = claim2(family)
    assert row.values["w1"] == Bounded.exact(0.5)
    assert row.details["w1"] == {"sweep_end_sample": 80, "informative_nmse": 0.03,
                                 "lawnmower_low_nmse": 0.06}
    assert own_sweep_end_nmse(family, "lawnmower-low").values["w1"] == Bounded.exact(0.06)


def test_the_sweep_end_of_jittered_seeds_is_their_median(tmp_path):
    # Three seeds of a jittered start may end their pass a ping apart; a pass that did not
    # end counts as the latest. The figures read the median-over-seeds curves there.
    from asvsim.experiments.compare import runs_of, sweep_end_of

    sweep = FakeSweep(tmp_path)
    for seed, end in enumerate([81, 79, None]):
        sweep.add("w1", "lawnmower-low", step_curve(B, {1: 1.0, 80: 0.06}), seed=seed,
                  summary={"sweep_end_sample": end})
    for seed, end in enumerate([None, 200, None]):
        sweep.add("w2", "lawnmower-low", step_curve(B, {1: 1.0}), seed=seed, summary={"sweep_end_sample": end})
    for seed, end in enumerate([90, 95]):
        sweep.add("w3", "lawnmower-low", step_curve(B, {1: 1.0}), seed=seed, summary={"sweep_end_sample": end})
    family = family_of(sweep)
    assert sweep_end_of(runs_of(family, "w1", "lawnmower-low")) == 81
    assert sweep_end_of(runs_of(family, "w2", "lawnmower-low")) is None  # the median seed never ended
    assert sweep_end_of(runs_of(family, "w3", "lawnmower-low")) == 90  # the lower of an even count


def test_versus_random_takes_the_median_over_seeds_first(tmp_path):
    sweep = FakeSweep(tmp_path)
    sweep.add("w1", "informative", np.full(B, 0.05))
    for seed, level in enumerate([0.1, 0.4, 0.2, 9.0, 0.3]):
        sweep.add("w1", "random", np.full(B, level), seed=seed)
    row = versus_random(family_of(sweep), AT)
    assert row.values["w1"] == Bounded.exact(0.05 / 0.3)  # median of the five seeds: 0.3


def test_versus_fixed_refuses_a_fixed_trial_that_reestimated(tmp_path):
    main, fixed = FakeSweep(tmp_path / "a"), FakeSweep(tmp_path / "b")
    main.add("w1", "informative", np.full(B, 0.01))
    marks = np.zeros(B, dtype=int)
    marks[150] = 1
    fixed.add("w1", "informative", np.full(B, 0.02), rho0=1.0, columns={"reestimated": marks})
    with pytest.raises(SweepError, match="re-estimated"):
        versus_fixed(family_of(main), family_of(fixed))


# ------------------------------------------------------------------ checks


def test_below_flat_prior_and_below_one_report_the_first_sample_they_fail(tmp_path):
    sweep = FakeSweep(tmp_path)
    # Above the flat prior (1.6) before sample 20 is allowed; at 35 it is not.
    sweep.add("w1", "informative", step_curve(B, {1: 1.9, 20: 1.2, 35: 1.6, 36: 0.5}),
              summary={"flat_prior_nmse": 1.6})
    sweep.add("w2", "informative", step_curve(B, {1: 1.9, 20: 0.5, 150: 1.0, 151: 0.2}),
              summary={"flat_prior_nmse": 1.6})
    family = family_of(sweep)
    flat = check_below_flat_prior(family)
    assert flat.passed is False and flat.details["w1"]["first_not_below"] == 35
    assert flat.details["w2"] == {"level": 1.6, "first_not_below": None}
    one = check_below_one(family)  # 1.0 at sample 150 is not below 1
    assert one.passed is False and one.details["w2"]["first_not_below"] == 150
    assert one.details["w1"]["first_not_below"] is None
    assert one.measured == "1/2 worlds; not w2 (from sample 150)"


def test_below_random_median_compares_medians_over_worlds_per_sample(tmp_path):
    rng = np.random.default_rng(7)
    sweep = FakeSweep(tmp_path)
    inf, rnd = {}, {}
    for w in ("w1", "w2", "w3"):
        inf[w] = rng.uniform(0.1, 1.0, B)
        sweep.add(w, "informative", inf[w])
        seeds = [rng.uniform(0.1, 1.2, B) for _ in range(3)]
        for seed, curve in enumerate(seeds):
            sweep.add(w, "random", curve, seed=seed)
        rnd[w] = seeds
    got = check_below_random_median(family_of(sweep))
    bad = []
    for s in range(100, B + 1):
        ours = sorted(inf[w][s - 1] for w in inf)[1]
        theirs = sorted(sorted(c[s - 1] for c in rnd[w])[1] for w in rnd)[1]
        if not ours < theirs:
            bad.append(s)
    assert bad  # the random draws make it fail somewhere: the count is the test
    assert got.passed is False
    assert got.measured == f"not at {len(bad)} of {B - 99} samples (first: {bad[0]})"


def test_coverage_fraction_after_200_with_inclusive_band(tmp_path):
    sweep = FakeSweep(tmp_path)
    cov = np.full(B, 0.5)  # before sample 201: does not count
    cov[200:] = 0.95
    cov[200:205] = [0.85, 0.99, 0.84, 0.995, 0.9]  # edges count; 2 of 100 outside
    sweep.add("w1", "informative", np.full(B, 0.1), columns={"coverage95": cov})
    cov2 = cov.copy()
    cov2[210:230] = 0.7  # 22 of 100 outside
    sweep.add("w2", "informative", np.full(B, 0.1), columns={"coverage95": cov2})
    row, check = coverage(family_of(sweep))
    assert row.values["w1"] == Bounded.exact(0.98) and row.values["w2"] == Bounded.exact(0.78)
    assert check.passed is False  # median over worlds 0.88 < 0.9
    assert row.spread.median.lo == pytest.approx(0.88)
    # The nugget column is read as its own: 0.97 everywhere, so every sample after 200 is in.
    nugget, _ = coverage(family_of(sweep), column="coverage95_nugget")
    assert nugget.key == "coverage95_nugget" and nugget.values["w1"] == Bounded.exact(1.0)


def test_reestimation_rule_on_a_synthetic_curve(tmp_path):
    """Flag a re-estimation at s when NMSE in rows s .. s+20 exceeds 1.5 x row s-1."""
    nmse = np.full(400, 0.1)
    marks = np.zeros(400, dtype=int)

    def fit(s, after):  # a re-estimation at sample s, then NMSE ``after`` (rows s, s+1, ...)
        marks[s - 1] = 1
        nmse[s - 1: s - 1 + len(after)] = after

    fit(50, [0.2])                      # breaks the map at once: flagged
    fit(100, [0.05] + [0.12] * 20)      # lowers NMSE, then a modest rise to 0.12: not flagged
    fit(150, np.linspace(0.1, 0.16, 21))  # drifts above 0.15 by s + 20: flagged
    fit(200, [0.1] * 21 + [0.16])       # rises only at s + 21, outside the window: not flagged
    fit(250, [0.1] * 5 + [math.nan])    # the map diverges: flagged
    fit(300, [0.15] * 21)               # exactly x1.5 is not more than x1.5: not flagged
    fit(395, [0.1, 0.1, 0.1, 0.1, 0.2, 0.2])  # near the end: the window is what is left
    sweep = FakeSweep(tmp_path)
    sweep.add("w1", "informative", nmse, columns={"reestimated": marks},
              summary={"reestimations_attempted": 9, "reestimations_accepted": 7})
    sweep.add("w2", "informative", np.full(400, 0.1))
    family = family_of(sweep)
    trial = family["w1"]["informative"][0]
    assert reestimation_spikes(trial) == [50, 150, 250, 395]
    check = check_reestimations(family)
    assert check.passed is False
    assert check.details["w1"]["spikes"] == 4 and check.details["w1"]["spike_samples"] == "50 150 250 395"
    # w2 does not report its fit counts: the total is not claimed.
    assert check.measured == "4 of 7 re-estimations"
    assert check.details["w1"]["accepted"] == 7 and check.details["w2"]["accepted"] is None


def test_reestimation_counts_are_reported_when_every_trial_has_them(tmp_path):
    sweep = FakeSweep(tmp_path)
    for w, (att, acc) in {"w1": (5, 2), "w2": (3, 3)}.items():
        sweep.add(w, "informative", np.full(B, 0.1),
                  summary={"reestimations_attempted": att, "reestimations_accepted": acc})
    check = check_reestimations(family_of(sweep))
    assert check.passed is True
    assert check.measured == "0 of 0 re-estimations; accepted / attempted fits: 5 / 8"


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize("planner, where, key, call", [
    ("informative", "columns", "coverage95", lambda f: coverage(f)),
    ("informative", "columns", "reestimated", lambda f: check_reestimations(f)),
    ("informative", "summary", "flat_prior_nmse", lambda f: check_below_flat_prior(f)),
    ("lawnmower-low", "summary", "sweep_end_sample", lambda f: claim2(f)),
])
def test_a_missing_key_is_an_error_naming_it_and_the_file(tmp_path, planner, where, key, call):
    sweep = FakeSweep(tmp_path)
    sweep.add("w1", "informative", np.full(B, 0.1),
              **({where: {key: DROP}} if planner == "informative" else {}))
    if planner != "informative":
        sweep.add("w1", planner, np.full(B, 0.1), summary={key: DROP})
    family = family_of(sweep)
    filename = "metrics.csv" if where == "columns" else "summary.json"
    with pytest.raises(SweepError, match=rf"{filename}: no \w+ '{key}'"):
        call(family)


def test_unfinished_duplicated_or_mismatched_trials_are_refused(tmp_path):
    pending = FakeSweep(tmp_path / "p").add("w1", "informative", np.full(B, 0.1))
    pending.add("w1", "random", np.full(B, 0.1), status="pending")
    with pytest.raises(SweepError, match="1 of 2 trials not finished"):
        load_trials(pending.close())
    a = FakeSweep(tmp_path / "a").add("w1", "informative", np.full(B, 0.1))
    b = FakeSweep(tmp_path / "b").add("w1", "informative", np.full(B, 0.1))
    with pytest.raises(SweepError, match="two trials"):
        family_of(a, b)
    short = FakeSweep(tmp_path / "s").add("w1", "informative", np.full(B, 0.1))
    short.add("w1", "lawnmower-high", np.full(B - 1, 0.1))
    with pytest.raises(SweepError, match="different sample counts"):
        budget_of(family_of(short))
    # Claim 1's sample beyond what was recorded: the row that is not there is named.
    with pytest.raises(SweepError, match="no row for sample 1000"):
        claim1_paper(family_of(FakeSweep(tmp_path / "c").add("w1", "informative",
                                                             np.full(B, 0.1))))
    bad = FakeSweep(tmp_path / "e").add("w1", "lawnmower-low", np.full(B, 0.1),
                                        summary={"sweep_end_sample": 12.5})
    with pytest.raises(SweepError, match="sweep_end_sample = 12.5"):
        claim2(family_of(bad.add("w1", "informative", np.full(B, 0.1))))


# ------------------------------------------------------------------ reports


def test_world_list_abridges_runs_of_seeds():
    assert world_list(["lake"] + [f"lake:{i}" for i in range(10)]) == "lake, lake:0..9"
    assert world_list(["ocean:0", "ocean:2", "ocean:3"]) == "ocean:0, ocean:2, ocean:3"
    assert world_list(["ocean:0", "ocean:1", "ocean:2"]) == "ocean:0..2"


def test_boat_rows_pair_by_seed(tmp_path):
    sweep = FakeSweep(tmp_path)
    inf, rnd = [0.3, 0.7, 0.3, 0.2, 0.3], [0.6, 0.5, 3.0, 5.7, 0.6]
    for seed, (a, b) in enumerate(zip(inf, rnd)):
        sweep.add("lake", "informative", [1.0, a / 4], seed=seed, platform="mujoco")
        sweep.add("lake", "random", [1.0, b / 4, b / 4], seed=seed, platform="mujoco")
    sweep.add("lake", "random", [1.0, 9.0], seed=7, platform="mujoco")  # no partner: left out
    rows = {r.key: r for r in boat_rows(load_trials(sweep.close()))}
    diff = rows["random_minus_informative_final_mse"]
    expected = np.subtract(rnd, inf)
    assert list(diff.values) == [f"lake seed {s}" for s in range(5)]
    assert [v.lo for v in diff.values.values()] == pytest.approx(expected)
    q25, q50, q75 = np.percentile(expected, [25, 50, 75])
    assert (diff.spread.q25.lo, diff.spread.median.lo, diff.spread.q75.lo) == pytest.approx(
        (q25, q50, q75))
    assert "informative lower in 4/5" in diff.what
    assert rows["informative_final_mse"].spread.median.lo == pytest.approx(0.3)
    assert rows["random_samples"].spread.median == Bounded.exact(3)


def test_platform_cost_reads_the_kinematic_mse_at_the_boats_sample_count(tmp_path):
    boat, kin = FakeSweep(tmp_path / "boat"), FakeSweep(tmp_path / "kin")
    kin_nmse = np.linspace(1.0, 0.1, 10)  # mse = 4 nmse; the boat took 6 samples
    for seed in (0, 1):
        boat.add("lake", "informative", [1.0, 0.9, 0.8, 0.7, 0.6, 0.5 + seed], seed=seed,
                 platform="mujoco")
        kin.add("lake", "informative", kin_nmse, seed=seed)
    rows = platform_cost(load_trials(boat.close()), load_trials(kin.close()), "full boat")
    assert [r.what for r in rows] == ["full boat, informative: boat MSE / kinematic MSE at the "
                                      "boat's sample count"]
    got = rows[0].values
    assert got["lake seed 0"] == Bounded.exact(0.5 / kin_nmse[5])
    assert got["lake seed 1"] == Bounded.exact(1.5 / kin_nmse[5])


def test_rho0_rows_and_dynamic_rows(tmp_path):
    sweep = FakeSweep(tmp_path)
    for k, world in enumerate(("dynamic:1", "dynamic:2", "dynamic:3")):
        for rho0 in (0.6, 1.0):
            sweep.add(world, "informative", [1.0, 0.1 * (k + 1) * rho0], rho0=rho0,
                      summary={"reestimation_samples": list(range(k + int(10 * rho0)))})
        sweep.add(world, "random", [1.0, 0.5], rho0=0.6)
    trials = load_trials(sweep.close())
    rows = rho0_rows(trials)
    assert [r.key for r in rows] == ["rho0_0.6", "rho0_1"]
    assert rows[0].spread.median == Bounded.exact(0.12)  # 0.06, 0.12, 0.18
    assert "median 7 re-estimations" in rows[0].what and rows[0].paper == "rho0 = 0.6"
    diff = next(r for r in dynamic_rows([t for t in trials if t.rho0 == 0.6])
                if r.key == "random_minus_informative_final_nmse")
    assert [v.lo for v in diff.values.values()] == pytest.approx([0.44, 0.38, 0.32])


def _family_sweeps(root: Path, worlds=("lake", "lake:0")):
    """The sweep folders the script reads, with hand-made trials: on lake:0 lawnmower-high
    never reaches claim 1's target."""
    main, rnd = FakeSweep(root / "paper_lakes"), FakeSweep(root / "paper_lakes_random")
    fixed = FakeSweep(root / "paper_lakes_fixed")
    end = {"sweep_end_sample": 250}
    for k, world in enumerate(worlds):
        s = np.arange(1, B + 1)
        main.add(world, "informative", 0.01 + np.exp(-s / 20))
        lh_floor = 0.005 if k == 0 else 0.5
        main.add(world, "lawnmower-high", lh_floor + np.exp(-s / 60), summary=end)
        main.add(world, "lawnmower-low", 0.03 + np.exp(-s / 40), summary=end)
        fixed.add(world, "informative", 0.02 + np.exp(-s / 20), rho0=1.0)
        for seed in range(3):
            rnd.add(world, "random", 0.05 + (1 + seed) * np.exp(-s / 50), seed=seed)
    for sweep in (main, rnd, fixed):
        sweep.close()


def test_report_writes_the_table_and_per_world_files(tmp_path):
    _family_sweeps(tmp_path)
    family = group_family(t for name in ("paper_lakes", "paper_lakes_random")
                          for t in load_trials(tmp_path / name))
    fixed = group_family(load_trials(tmp_path / "paper_lakes_fixed"))
    report = family_report(LAKES, family, fixed, at=AT)
    assert report.budget == B and report.worlds == ("lake", "lake:0")
    # lake:0 is not reached: shown as a bound and counted, in the table and the files.
    assert report.rows["claim1_paper"].values["lake:0"].text() == "≤ 0.332"
    assert report.checks["claim1_paper"].measured.endswith("1 not reached")
    assert report.checks["reestimation_vs_fixed"].passed is True
    text = write_report(tmp_path / "out", [report], "python scripts/paper_comparisons.py --run")
    assert (tmp_path / "out" / "table.md").read_text() == text
    assert "Regenerate with `python scripts/paper_comparisons.py --run`" in text
    assert f"`{tmp_path / 'out' / 'per_world.csv'}`" in text
    assert "distribution over worlds and seeds" in text
    assert "| 1/2 |" not in text and "; 1/2 |" in text  # the claim-1 cell says 1 of 2 reached
    with open(tmp_path / "out" / "per_world.csv", newline="") as fh:
        rows = {r["world"]: r for r in csv.DictReader(fh)}
    assert rows["lake:0"]["claim1_paper"] == "≤ 0.332226"
    assert rows["lake:0"]["claim1_paper.lawnmower_high_samples"] == ""
    assert rows["lake:0"]["claim1_paper.lo"] == ""  # no lower bound
    assert float(rows["lake:0"]["claim1_paper.hi"]) == pytest.approx(100 / 301)
    assert float(rows["lake"]["claim1_paper.lo"]) == report.rows["claim1_paper"].values["lake"].lo
    # Strict JSON (no Infinity): an unbounded end is null.
    records = json.loads((tmp_path / "out" / "per_world.json").read_text(),
                         parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))["records"]
    assert records == json.loads(json.dumps(per_world_records([report])))


def test_script_tabulates_existing_sweeps_and_leaves_missing_families_out(tmp_path, capsys):
    _family_sweeps(tmp_path)
    mujoco, kin = FakeSweep(tmp_path / "paper_mujoco"), FakeSweep(tmp_path / "paper_mujoco_kinematic")
    for seed in range(2):
        for planner, final in (("informative", 0.1), ("random", 0.2)):
            mujoco.add("lake", planner, [1.0, final], seed=seed, platform="mujoco")
            kin.add("lake", planner, [1.0, final / 2, 0.01], seed=seed)
    mujoco.close()
    kin.close()
    main = runpy.run_path(str(SCRIPT))["main"]
    assert main(["--runs", str(tmp_path), "--at", str(AT)]) == 0
    out = capsys.readouterr()
    assert "oceans: no sweeps" in out.err
    table = (tmp_path / "table.md").read_text()
    assert table == out.out
    assert f"--run --runs {tmp_path} --at {AT}" in table
    assert "| lakes |" in table and "MuJoCo boat" in table
    assert "| full boat, random: boat MSE / kinematic MSE at the boat's sample count | — | 2 [2, 2] |" in table
    records = json.loads((tmp_path / "per_world.json").read_text())["records"]
    assert {(r["family"], r["world"]) for r in records} == {
        ("lakes", "lake"), ("lakes", "lake:0"), ("mujoco", "lake seed 0"), ("mujoco", "lake seed 1")}
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n{BEGIN_MARK}\nold table\n{END_MARK}\nafter\n")
    main(["--runs", str(tmp_path), "--at", str(AT), "--readme", str(readme)])
    table = (tmp_path / "table.md").read_text()
    assert f"--readme {readme}" in table
    assert readme.read_text() == f"# x\n\nbefore\n{BEGIN_MARK}\n{table}{END_MARK}\nafter\n"
    readme.write_text("no marks\n")
    with pytest.raises(SweepError, match="found 0 and 0"):
        main(["--runs", str(tmp_path), "--at", str(AT), "--readme", str(readme)])
    assert readme.read_text() == "no marks\n"
    # A family with one of its sweeps missing is an error, not a smaller table.
    (tmp_path / "paper_lakes_random" / "results.csv").unlink()
    with pytest.raises(SweepError, match="paper_lakes_random missing"):
        main(["--runs", str(tmp_path), "--at", str(AT)])



def test_the_scripts_sweeps_are_valid_and_pair_up():
    """Every sweep the script runs expands to valid trials; a family's sweeps share worlds
    and budget (so trials pair by world), as issue 12 asks."""
    from asvsim.core.config import load_toml
    from asvsim.experiments.config import SweepConfig, expand
    from asvsim.mission.config import TrialConfig

    script = runpy.run_path(str(SCRIPT))
    sweeps = {}
    for name in script["ALL_EXPERIMENTS"]:
        sweeps[name] = load_toml(SweepConfig, SCRIPT.parents[1] / "experiments" / f"{name}.toml")
        expand(sweeps[name], TrialConfig)  # raises ConfigError naming a bad key
    expected = {"lakes": ("lake",) + tuple(f"lake:{i}" for i in range(10)),
                "oceans": tuple(f"ocean:{i}" for i in range(10))}
    for spec, (names, fixed) in script["FAMILIES"].items():
        main, rnd, fix = (sweeps[n] for n in (*names, fixed))
        for s in (main, rnd, fix):
            assert s.worlds == expected[spec.name] and s.platforms == ("kinematic",)
            assert (s.trial["samples"], s.trial["duration_s"]) == (2000, 0.0)
        assert set(main.planners) == {"informative", "lawnmower-high", "lawnmower-low"}
        assert rnd.planners == ("random",) and rnd.seeds == (0, 1, 2)  # three seeds per world
        assert fix.planners == ("informative",) and fix.rho0 == (1.0,)
    boat = sweeps["paper_mujoco"]
    assert boat.seeds == (0, 1, 2, 3, 4) and boat.trial["duration_s"] == 1200.0
    assert boat.platforms == ("mujoco",) and set(boat.planners) == {"informative", "random"}
