"""The paper's comparisons and issue 12's acceptance checks, computed from sweep folders.

A *family* is the trials of one kind of world (the lakes ``lake``, ``lake:0..9``; the
oceans ``ocean:0..9``) on the kinematic platform with one sample budget. Every figure is
computed per world first (a planner with several seeds, the random one, is reduced to
its median over seeds, sample by sample) and then summarised over the worlds by its
median and quartiles (:func:`asvsim.experiments.analysis.spread`) with the count of
worlds that reached what the figure needs. "At sample n" always reads metrics.csv's row
of that exact sample count. A world that does not reach a target within the budget is
kept as an interval (:class:`~asvsim.experiments.analysis.Bounded`), never dropped and
never given a made-up number.

What each trial must have recorded, beyond ``sample`` and ``nmse``: lawnmower trials
summary.json's ``sweep_end_sample`` (the sample at which the first pass ends; null if it
did not within the budget); informative trials metrics.csv's ``reestimated`` and
``coverage95`` and summary.json's ``flat_prior_nmse`` (the NMSE of the flat map of the
initial prior mean the trial starts from). A missing one is a SweepError naming the file
and the key; ``reestimations_attempted`` / ``reestimations_accepted`` are reported when
present.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from asvsim.core.io import atomic_write_csv, atomic_write_json, atomic_write_text
from asvsim.errors import SweepError
from asvsim.experiments.analysis import (UNKNOWN, Bounded, Spread, load_curve, load_results,
                                         samples_to_reach, spread)

INFORMATIVE, LAWNMOWER_HIGH, LAWNMOWER_LOW, RANDOM = (
    "informative", "lawnmower-high", "lawnmower-low", "random")
#: issue 13's planner, compared when a family has its trials
INFORMATIVE_PATH = "informative-path"
#: The paper's claim 1 fixes the target at informative's NMSE after this many samples.
CLAIM1_AT = 1000


# --------------------------------------------------------------------------- trials

@dataclass(frozen=True)
class Trial:
    """One finished trial: its axis values, metrics.csv columns and summary.json."""

    folder: Path
    world: str
    planner: str
    platform: str
    rho0: float
    seed: int
    curve: Mapping[str, np.ndarray] = field(repr=False)
    summary: Mapping[str, Any] = field(repr=False)

    def column(self, name: str) -> np.ndarray:
        """metrics.csv's column ``name``; SweepError naming it if the trial did not record it."""
        if name not in self.curve:
            raise SweepError(f"{self.folder / 'metrics.csv'}: no column {name!r} (the trial ran "
                             "on code that does not record it; rerun the sweep)")
        return self.curve[name]

    def key(self, name: str) -> Any:
        """summary.json's ``name``; SweepError naming it if the trial did not record it."""
        if name not in self.summary:
            raise SweepError(f"{self.folder / 'summary.json'}: no key {name!r} (the trial ran "
                             "on code that does not record it; rerun the sweep)")
        return self.summary[name]

    def sweep_end(self) -> int | None:
        """The sample at which this sweeping planner's first pass ends; None if it did not
        end within the trial's budget."""
        end = self.key("sweep_end_sample")
        if end is not None and (not isinstance(end, int) or isinstance(end, bool) or end < 1):
            raise SweepError(f"{self.folder / 'summary.json'}: sweep_end_sample = {end!r}, "
                             "expected a positive integer or null")
        return end


def load_trials(sweepdir: str | Path) -> list[Trial]:
    """Every trial of the sweep folder ``sweepdir``; SweepError if any is not finished (a
    table of part of a sweep would look like a table of all of it)."""
    sweepdir = Path(sweepdir)
    rows = load_results(sweepdir, done_only=False)
    pending = [r["trial_id"] for r in rows if r.get("status") != "done"]
    if pending:
        raise SweepError(f"{sweepdir}: {len(pending)} of {len(rows)} trials not finished "
                         f"(first: {pending[0]}); run or resume the sweep first")
    trials = []
    for r in rows:
        folder = sweepdir / r["trial_id"]
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        trials.append(Trial(folder, r["world"], r["planner"], r["platform"], float(r["rho0"]),
                            int(r["seed"]), load_curve(folder), summary))
    return trials


#: world -> planner -> its trials (one per seed), worlds and planners in first-seen order.
Family = dict[str, dict[str, list[Trial]]]


def group_family(trials: Iterable[Trial]) -> Family:
    """Trials by world and planner; SweepError if two share world, planner and seed."""
    family: Family = {}
    for t in trials:
        runs = family.setdefault(t.world, {}).setdefault(t.planner, [])
        if any(other.seed == t.seed for other in runs):
            raise SweepError(f"{t.world} / {t.planner} / seed {t.seed}: two trials "
                             f"({runs[0].folder.parent} and {t.folder.parent}); read each "
                             "configuration from one sweep only")
        runs.append(t)
    return family


def runs_of(family: Family, world: str, planner: str) -> list[Trial]:
    """The trials of ``planner`` on ``world``; SweepError if there are none."""
    runs = family.get(world, {}).get(planner)
    if not runs:
        raise SweepError(f"{world}: no {planner} trials in the sweeps read")
    return runs


def budget_of(family: Family) -> int:
    """The sample count every trial of the family ran; SweepError if they differ."""
    ends = {int(t.column("sample")[-1]): t for runs in family.values() for ts in runs.values()
            for t in ts}
    if len(ends) != 1:
        detail = ", ".join(f"{n} ({t.folder.name})" for n, t in sorted(ends.items()))
        raise SweepError(f"trials of one family ran different sample counts: {detail}")
    return next(iter(ends))


# --------------------------------------------------------------------------- curves

def at_sample(samples: np.ndarray, values: np.ndarray, n: int, what: str) -> float:
    """``values`` in the row whose sample count is exactly ``n``; SweepError naming ``what``
    if there is none."""
    hit = np.flatnonzero(samples == n)
    if hit.size == 0:
        raise SweepError(f"{what}: no row for sample {n} (samples {int(samples[0])}.."
                         f"{int(samples[-1])})")
    return float(values[hit[0]])


def median_curve(runs: Sequence[Trial], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(samples, per-sample median of column ``name`` over the trials); SweepError unless
    they all recorded the same sample counts."""
    samples = runs[0].column("sample")
    for t in runs[1:]:
        if not np.array_equal(t.column("sample"), samples):
            raise SweepError(f"{t.folder} and {runs[0].folder}: different sample counts, "
                             "cannot take their median sample by sample")
    return samples, np.median(np.vstack([t.column(name) for t in runs]), axis=0)


def first_reaching(samples: np.ndarray, values: np.ndarray, target: float,
                   budget: int) -> int | None:
    """The first sample count <= ``budget`` at which ``values`` <= ``target``; None if none."""
    keep = samples <= budget
    n = samples_to_reach(samples[keep], values[keep], target)
    return None if math.isnan(n) else int(n)


def first_not_below(samples: np.ndarray, values: np.ndarray, level: float,
                    start: int) -> int | None:
    """The first sample count >= ``start`` at which ``values`` is not below ``level`` (NaN,
    a diverged map, counts as not below); None if it stays below."""
    bad = np.flatnonzero((samples >= start) & ~(values < level))
    return int(samples[bad[0]]) if bad.size else None


def sweep_end_of(runs: Sequence[Trial]) -> int | None:
    """The sweep end of one sweeping planner on one world: the median over its seeds (the
    lower one of an even count; a seed whose pass did not end counts as later than any), None
    if that seed's pass did not end. Seeds of a jittered start (``kinematic.start_jitter_m``)
    may end their pass a ping apart; the figures read every seed's curve at this one sample."""
    ends = sorted((t.sweep_end() for t in runs), key=lambda end: math.inf if end is None else end)
    return ends[(len(ends) - 1) // 2]


# --------------------------------------------------------------------------- rows

@dataclass(frozen=True)
class Row:
    """One comparison over a family: what it measures, what the paper says, a figure per
    world, and per world the numbers it was computed from."""

    key: str
    what: str
    paper: str
    values: dict[str, Bounded]
    details: dict[str, dict[str, Any]]

    @property
    def spread(self) -> Spread:
        return spread(self.values.values())


def _row(key: str, what: str, paper: str, family: Family,
         per_world: Callable[[str], tuple[Bounded, dict]]) -> Row:
    values, details = {}, {}
    for world in family:
        values[world], details[world] = per_world(world)
    return Row(key, what, paper, values, details)


def _nmse_at(family: Family, world: str, planner: str, n: int) -> float:
    """``planner``'s NMSE on ``world`` at sample ``n`` (median over its seeds)."""
    return at_sample(*median_curve(runs_of(family, world, planner), "nmse"), n,
                     f"{world} / {planner}")


def claim1_against(target: float, high: Sequence[Trial], budget: int,
                   at: int = CLAIM1_AT) -> tuple[Bounded, dict]:
    """One world's claim 1 the paper's way for a planner whose NMSE at sample ``at`` is
    ``target``: ``at`` / the samples lawnmower-high's (``high``, median over seeds) curve needs
    to first reach <= target; not reached within ``budget``: <= at / (budget + 1)."""
    n = first_reaching(*median_curve(high, "nmse"), target, budget)
    value = Bounded.exact(at / n) if n else Bounded(-math.inf, at / (budget + 1))
    return value, {"target_nmse": target, "lawnmower_high_samples": n}


def claim1_paper(family: Family, at: int = CLAIM1_AT) -> Row:
    """Claim 1 as the paper measures it: T = informative's NMSE at sample ``at``; the figure
    is ``at`` / the samples lawnmower-high needs to first reach NMSE <= T. Not reached
    within the budget B: the ratio is <= at / (B + 1) (sample counts are whole)."""
    budget = budget_of(family)

    def per_world(world: str) -> tuple[Bounded, dict]:
        return claim1_against(_nmse_at(family, world, INFORMATIVE, at),
                              runs_of(family, world, LAWNMOWER_HIGH), budget, at)

    return _row("claim1_paper", f"claim 1, the paper's way: {at} / samples lawnmower-high needs "
                f"to reach informative's NMSE at sample {at}", "≈ 1000 / 1700 = 0.59",
                family, per_world)


def _suffix(planner: str) -> str:
    """Row-key suffix of a planner other than informative ("" for informative)."""
    return "" if planner == INFORMATIVE else "_" + planner.replace("-", "_")


def claim1_strict(family: Family, planner: str = INFORMATIVE) -> Row:
    """Claim 1 strict: ``planner``'s samples to first reach lawnmower-high's NMSE at its sweep
    end, over the sweep's samples. Not reached within the budget B: >= (B + 1) / sweep;
    unknown if lawnmower-high's sweep did not end within B."""
    budget = budget_of(family)
    name = planner.replace("-", "_")

    def per_world(world: str) -> tuple[Bounded, dict]:
        end = sweep_end_of(runs_of(family, world, LAWNMOWER_HIGH))
        if end is None:
            return UNKNOWN, {"sweep_end_sample": None}
        target = _nmse_at(family, world, LAWNMOWER_HIGH, end)
        n = first_reaching(*median_curve(runs_of(family, world, planner), "nmse"),
                           target, budget)
        value = Bounded.exact(n / end) if n else Bounded((budget + 1) / end, math.inf)
        return value, {"sweep_end_sample": end, "target_nmse": target, f"{name}_samples": n}

    return _row("claim1_strict" + _suffix(planner), f"claim 1, strict: samples {planner} needs to "
                f"reach lawnmower-high's NMSE at its sweep end (within {budget}) / the sweep's samples",
                "≈ 0.59" if planner == INFORMATIVE else "≤ 0.6 (issue 13)", family, per_world)


def claim2(family: Family, planner: str = INFORMATIVE) -> Row:
    """Claim 2: ``planner``'s NMSE over lawnmower-low's, both at the sample where
    lawnmower-low's first pass ends; unknown where it did not end within the budget."""
    name = planner.replace("-", "_")

    def per_world(world: str) -> tuple[Bounded, dict]:
        end = sweep_end_of(runs_of(family, world, LAWNMOWER_LOW))
        if end is None:
            return UNKNOWN, {"sweep_end_sample": None}
        ours = _nmse_at(family, world, planner, end)
        theirs = _nmse_at(family, world, LAWNMOWER_LOW, end)
        return Bounded.exact(ours / theirs), {"sweep_end_sample": end, f"{name}_nmse": ours,
                                              "lawnmower_low_nmse": theirs}

    return _row("claim2" + _suffix(planner), f"claim 2: {planner}'s NMSE / lawnmower-low's, at "
                "lawnmower-low's sweep end", "≈ 0.5 (lawnmower-low ≈ 2x)", family, per_world)


def own_sweep_end_nmse(family: Family, sweeper: str) -> Row:
    """A sweeping planner's NMSE at its own sweep end: is the baseline's learner healthy?"""

    def per_world(world: str) -> tuple[Bounded, dict]:
        end = sweep_end_of(runs_of(family, world, sweeper))
        if end is None:
            return UNKNOWN, {"sweep_end_sample": None}
        return Bounded.exact(_nmse_at(family, world, sweeper, end)), {"sweep_end_sample": end}

    return _row(f"{sweeper}_at_sweep_end", f"{sweeper}'s NMSE at its sweep end", "—",
                family, per_world)


def versus_random(family: Family, at: int) -> Row:
    """Informative's NMSE over random's (the median over random's seeds) at sample ``at``."""

    def per_world(world: str) -> tuple[Bounded, dict]:
        ours, theirs = _nmse_at(family, world, INFORMATIVE, at), _nmse_at(family, world, RANDOM, at)
        return Bounded.exact(ours / theirs), {"informative_nmse": ours, "random_nmse": theirs}

    return _row(f"vs_random_at_{at}", f"informative's NMSE / random's (median over seeds) at "
                f"sample {at}", "informative lower", family, per_world)


def versus_fixed(family: Family, fixed: Family) -> Row:
    """Informative's final NMSE with re-estimation over the same learner's with its initial
    hyperparameters kept (``fixed``: those trials, same worlds)."""
    n = budget_of(family)

    def per_world(world: str) -> tuple[Bounded, dict]:
        for t in runs_of(fixed, world, INFORMATIVE):
            if np.any(t.column("reestimated") != 0):
                raise SweepError(f"{t.folder}: re-estimated, so it is no trial with fixed "
                                 "hyperparameters")
        ours = _nmse_at(family, world, INFORMATIVE, n)
        theirs = _nmse_at(fixed, world, INFORMATIVE, n)
        return Bounded.exact(ours / theirs), {"reestimating_nmse": ours, "fixed_nmse": theirs}

    return _row("vs_fixed", f"informative's NMSE at sample {n}: re-estimating / fixed initial "
                "hyperparameters", "—", family, per_world)


# --------------------------------------------------------------------------- checks

#: Check.target of a figure reported without a threshold (issue 12 sets none for it).
NO_TARGET = "—"


@dataclass(frozen=True)
class Check:
    """One acceptance check of issue 12 over a family: whether it passed (None: what was run
    cannot decide it), the measured figure as text, and per-world details."""

    key: str
    what: str
    target: str
    passed: bool | None
    measured: str
    details: dict[str, dict[str, Any]] = field(default_factory=dict)


def check_below(family: Family, key: str, what: str, level: Callable[[Trial], float],
                start: int) -> Check:
    """Informative's NMSE below ``level(trial)`` at every sample >= ``start``, on every world
    (and every seed of it)."""
    details = {}
    for world in family:
        runs = runs_of(family, world, INFORMATIVE)
        firsts = [first_not_below(t.column("sample"), t.column("nmse"), float(level(t)), start)
                  for t in runs]
        bad = [f for f in firsts if f is not None]
        details[world] = {"level": float(level(runs[0])),
                          "first_not_below": min(bad) if bad else None}
    failing = [w for w, d in details.items() if d["first_not_below"] is not None]
    measured = f"{len(family) - len(failing)}/{len(family)} worlds"
    if failing:
        measured += "; not " + ", ".join(
            f"{w} (from sample {details[w]['first_not_below']})" for w in failing)
    return Check(key, what, f"from sample {start} on, every world", not failing, measured,
                 details)


def check_below_flat_prior(family: Family, start: int = 20) -> Check:
    """Informative below the flat map of its initial prior (summary.json ``flat_prior_nmse``)."""
    return check_below(family, "below_flat_prior", "informative below its flat prior map",
                       lambda t: t.key("flat_prior_nmse"), start)


def check_below_one(family: Family, start: int = 100) -> Check:
    """Informative below NMSE 1, the map of the true mean whatever the prior."""
    return check_below(family, "below_nmse_1", "informative below NMSE 1 (the true-mean map)",
                       lambda t: 1.0, start)


def median_over_worlds(family: Family, planner: str) -> tuple[np.ndarray, np.ndarray]:
    """(samples, the per-sample median over worlds of ``planner``'s NMSE curve, each world's
    the median over its seeds); SweepError if a world recorded other sample counts."""
    curves, samples = [], None
    for world in family:
        s, v = median_curve(runs_of(family, world, planner), "nmse")
        samples = s if samples is None else samples
        if not np.array_equal(s, samples):
            raise SweepError(f"{world} / {planner}: other sample counts than the family's")
        curves.append(v)
    return samples, np.median(curves, axis=0)


def check_below_random_median(family: Family, start: int = 100) -> Check:
    """The median over worlds of informative's NMSE below the median over worlds of random's
    (each world's random curve the median over its seeds) at every sample >= ``start``."""
    samples, ours = median_over_worlds(family, INFORMATIVE)
    theirs = median_over_worlds(family, RANDOM)[1]
    window = samples >= start
    bad = window & ~(ours < theirs)
    n_window, n_bad = int(np.count_nonzero(window)), int(np.count_nonzero(bad))
    measured = (f"at all {n_window} samples" if n_bad == 0 else
                f"not at {n_bad} of {n_window} samples (first: {int(samples[bad][0])})")
    return Check("below_random_median", "informative below random (medians over worlds)",
                 f"from sample {start} on", n_bad == 0 if n_window else None, measured)


def check_path_versus_informative(family: Family, after: int = 200, tolerance: float = 1.1) -> Check:
    """Issue 13: the median over worlds of informative-path's NMSE at most ``tolerance`` x
    informative's median at every sample > ``after``; measured: the largest ratio and where."""
    samples, ours = median_over_worlds(family, INFORMATIVE_PATH)
    theirs = median_over_worlds(family, INFORMATIVE)[1]
    window = samples > after
    if not window.any():
        return Check("path_vs_informative", "informative-path's median NMSE / informative's",
                     f"≤ {tolerance:g} after sample {after}", None, "no samples in the window")
    ratio = ours[window] / theirs[window]
    worst = int(np.nanargmax(np.where(np.isfinite(ratio), ratio, np.inf)))
    measured = (f"max {ratio[worst]:.3g} at sample {int(samples[window][worst])}; "
                f"{int(np.count_nonzero(~(ratio <= tolerance)))} of {ratio.size} samples above")
    return Check("path_vs_informative", "informative-path's median NMSE / informative's (medians "
                 "over worlds)", f"≤ {tolerance:g} at every sample after {after}",
                 bool(np.all(ratio <= tolerance)), measured)


def coverage_fraction(t: Trial, after: int, band: tuple[float, float], column: str = "coverage95") -> float:
    """The fraction of scored samples > ``after`` (``column`` not NaN: it is scored every
    ``uncertainty_every`` samples) whose ``column`` lies in ``band`` (inclusive); NaN if the
    trial has no scored sample after ``after``."""
    samples, cov = t.column("sample"), t.column(column)
    window = (samples > after) & np.isfinite(cov)  # coverage95 is scored at a cadence
    if not window.any():
        return math.nan
    return float(np.mean((cov[window] >= band[0]) & (cov[window] <= band[1])))


def coverage(family: Family, after: int = 200, band: tuple[float, float] = (0.85, 0.99),
             need: float = 0.9, column: str = "coverage95") -> tuple[Row, Check]:
    """Honest uncertainty: per world, the fraction of informative's samples after ``after``
    whose ``column`` (coverage95, or coverage95_nugget: with the model's nugget) lies in
    ``band`` (median over seeds); the check asks the median over worlds to be >= ``need``."""
    what = (f"informative: fraction of samples after {after} with {column} in "
            f"[{band[0]}, {band[1]}]")

    def per_world(world: str) -> tuple[Bounded, dict]:
        f = float(np.median([coverage_fraction(t, after, band, column)
                             for t in runs_of(family, world, INFORMATIVE)]))
        return (UNKNOWN if math.isnan(f) else Bounded.exact(f)), {}

    row = _row(column, what, "—", family, per_world)
    median = row.spread.median
    passed = median.lo >= need if median.is_exact else None
    return row, Check(column, f"{column} in [{band[0]}, {band[1]}]",
                      f"≥ {need:.0%} of samples after {after} (median over worlds)", passed,
                      f"median {row.spread.text()}")


def reestimation_spikes(t: Trial, window: int = 20, factor: float = 1.5) -> list[int]:
    """Samples s of the trial's re-estimations (metrics.csv ``reestimated`` != 0) after which
    NMSE rises above ``factor`` x its value before the fit, within ``window`` samples.

    Row s is scored after the fit made at sample s, so "before" is row s - 1 and the rise is
    looked for in rows s .. s + window (fewer at the end of the trial): a fit that breaks the
    map at once, or for a few samples only, is caught as well as one that drifts; a fit
    that lowers NMSE and is followed by a modest rise is not.
    """
    nmse, samples = t.column("nmse"), t.column("sample")
    flagged = []
    for i in np.flatnonzero(t.column("reestimated") != 0):
        before = nmse[i - 1] if i > 0 else nmse[i]
        if not np.all(nmse[i: i + window + 1] <= factor * before):  # NaN counts as a rise
            flagged.append(int(samples[i]))
    return flagged


def _summed(runs: Iterable[Trial], key: str) -> int | None:
    """The sum of summary.json's ``key`` over ``runs``; None unless every trial reports it."""
    values = [t.summary.get(key) for t in runs]
    return None if any(v is None for v in values) else int(sum(values))


def check_reestimations(family: Family, window: int = 20, factor: float = 1.5) -> Check:
    """No re-estimation that raises informative's NMSE by more than ``factor`` within
    ``window`` samples (:func:`reestimation_spikes`), with the attempted / accepted counts
    of summary.json when the trials report them."""
    details = {}
    for world in family:
        runs = runs_of(family, world, INFORMATIVE)
        spikes = sorted(s for t in runs for s in reestimation_spikes(t, window, factor))
        details[world] = {
            "reestimated_samples": int(sum(np.count_nonzero(t.column("reestimated"))
                                           for t in runs)),
            "spikes": len(spikes), "spike_samples": " ".join(map(str, spikes)),
            "attempted": _summed(runs, "reestimations_attempted"),
            "accepted": _summed(runs, "reestimations_accepted")}
    total = sum(d["spikes"] for d in details.values())
    marked = sum(d["reestimated_samples"] for d in details.values())
    measured = f"{total} of {marked} re-estimations"
    counts = {k: [d[k] for d in details.values()] for k in ("accepted", "attempted")}
    if all(None not in v for v in counts.values()):
        measured += (f"; accepted / attempted fits: {sum(counts['accepted'])} / "
                     f"{sum(counts['attempted'])}")
    return Check("reestimation_spikes", f"re-estimations raising NMSE by more than x{factor} "
                 f"within {window} samples", "0", total == 0, measured, details)


def check_claim1(row: Row, median_max: float, unreached_max: int) -> Check:
    """Claim 1 the paper's way holds: median ratio <= ``median_max`` with at most
    ``unreached_max`` worlds where lawnmower-high never reaches the target."""
    s = row.spread
    median_ok, unreached = s.median.at_most(median_max), s.n - s.reached
    passed = None if median_ok is None else (median_ok and unreached <= unreached_max)
    return Check("claim1_paper", "claim 1, the paper's way",
                 f"median ratio ≤ {median_max}, ≤ {unreached_max} worlds not reached", passed,
                 f"median {s.median.text()}, {unreached} not reached")


def check_claim1_strict(row: Row, reached_min: int | None) -> Check:
    """Claim 1 strict reached on at least ``reached_min`` worlds (None: reported, no target)."""
    s = row.spread
    return Check("claim1_strict", "claim 1, strict",
                 NO_TARGET if reached_min is None else f"reached on ≥ {reached_min} worlds",
                 None if reached_min is None else s.reached >= reached_min,
                 f"reached on {s.reached}/{s.n}")


def _all_of(*decisions: bool | None) -> bool | None:
    """False if any decision is False, True if all are True, else None (undecided)."""
    if any(d is False for d in decisions):
        return False
    return True if all(d is True for d in decisions) else None


def check_path_claim2(row: Row, below_min: int) -> Check:
    """Issue 13's goal: informative-path below lawnmower-low at its sweep end (ratio < 1) on at
    least ``below_min`` worlds, and its median there below lawnmower-low's (median ratio < 1).
    A world without a sweep end (unknown ratio) may count either way."""
    below = sum(v.hi < 1 for v in row.values.values())
    undecided = sum(v.lo < 1 <= v.hi for v in row.values.values())
    enough = True if below >= below_min else False if below + undecided < below_min else None
    med = row.spread.median
    median_below = True if med.hi < 1 else False if med.lo >= 1 else None
    return Check("path_claim2", "informative-path below lawnmower-low at its sweep end",
                 f"on ≥ {below_min} worlds, median ratio < 1", _all_of(enough, median_below),
                 f"below on {below} of {len(row.values)}; median {med.text()}", row.details)


def check_path_claim1(row: Row, median_max: float = 0.6) -> Check:
    """Issue 13: informative-path reaches lawnmower-high's NMSE at its sweep end in at most
    ``median_max`` x the sweep's samples (median over worlds)."""
    med = row.spread.median
    return Check("path_claim1", "informative-path reaches lawnmower-high's NMSE at its sweep end",
                 f"in ≤ {median_max:g} x its samples (median)", med.at_most(median_max),
                 f"median {med.text()}; {row.spread.reached}/{row.spread.n} reached", row.details)


def check_reestimation_earns_its_place(row: Row) -> Check:
    """Re-estimation beats fixed initial hyperparameters: over the worlds of ``row``
    (:func:`versus_fixed`), the median final NMSE with re-estimation below the one without."""
    ours = float(np.median([d["reestimating_nmse"] for d in row.details.values()]))
    theirs = float(np.median([d["fixed_nmse"] for d in row.details.values()]))
    return Check("reestimation_vs_fixed", "re-estimation beats fixed hyperparameters",
                 "median final NMSE lower", ours < theirs,
                 f"median final NMSE {ours:.3g} re-estimating, {theirs:.3g} fixed")


# --------------------------------------------------------------------------- families

@dataclass(frozen=True)
class FamilySpec:
    """A family of worlds and issue 12's thresholds for it."""

    name: str
    claim1_median_max: float
    claim1_unreached_max: int = 2
    strict_reached_min: int | None = None
    path_below_low_min: int = 8


LAKES = FamilySpec("lakes", claim1_median_max=0.55, strict_reached_min=8)
OCEANS = FamilySpec("oceans", claim1_median_max=0.65)


@dataclass(frozen=True)
class FamilyReport:
    """Every row and check of one family, keyed by their ``key``."""

    spec: FamilySpec
    worlds: tuple[str, ...]
    budget: int
    rows: dict[str, Row]
    checks: dict[str, Check]


def family_report(spec: FamilySpec, family: Family, fixed: Family | None = None,
                  at: int = CLAIM1_AT) -> FamilyReport:
    """All comparisons and checks of ``family``; ``fixed``: informative trials of the same
    worlds with re-estimation off (rho0 = 1), for the check that re-estimation earns its
    place (skipped when None); ``at``: claim 1's sample."""
    if not family:
        raise SweepError(f"{spec.name}: no trials")
    budget = budget_of(family)
    cover_row, cover_check = coverage(family)
    nugget_row, _ = coverage(family, column="coverage95_nugget")  # reported beside, not a check
    rows = [claim1_paper(family, at), claim1_strict(family), claim2(family),
            own_sweep_end_nmse(family, LAWNMOWER_HIGH), own_sweep_end_nmse(family, LAWNMOWER_LOW),
            versus_random(family, at), versus_random(family, budget), cover_row, nugget_row]
    checks = [check_claim1(rows[0], spec.claim1_median_max, spec.claim1_unreached_max),
              check_claim1_strict(rows[1], spec.strict_reached_min),
              check_below_flat_prior(family), check_below_one(family),
              check_below_random_median(family), cover_check, check_reestimations(family)]
    if fixed is not None:
        rows.append(versus_fixed(family, fixed))
        checks.append(check_reestimation_earns_its_place(rows[-1]))
    if any(INFORMATIVE_PATH in planners for planners in family.values()):
        rows += [claim2(family, INFORMATIVE_PATH), claim1_strict(family, INFORMATIVE_PATH)]
        checks += [check_path_claim2(rows[-2], spec.path_below_low_min), check_path_claim1(rows[-1]),
                   check_path_versus_informative(family)]
    return FamilyReport(spec, tuple(family), budget, {r.key: r for r in rows},
                        {c.key: c for c in checks})


# --------------------------------------------------------------------------- other sweeps

def _exact_row(key: str, what: str, paper: str, values: Mapping[str, float]) -> Row:
    """A row of figures that are all known exactly."""
    return Row(key, what, paper, {u: Bounded.exact(float(v)) for u, v in values.items()},
               {u: {} for u in values})


def _pairs(trials: Iterable[Trial], a: str, b: str) -> dict[str, dict[str, Trial]]:
    """"<world> seed <seed>" -> {planner: trial} for the units where ``a`` and ``b`` both ran."""
    by: dict[tuple, dict[str, Trial]] = {}
    for t in trials:
        by.setdefault((t.world, t.seed), {})[t.planner] = t
    pairs = {f"{w} seed {s}": v for (w, s), v in sorted(by.items()) if a in v and b in v}
    if not pairs:
        raise SweepError(f"no {a} and {b} trials of the same world and seed")
    return pairs


def paired(trials: Iterable[Trial], metric: str, label: str, papers: tuple[str, str, str],
           a: str = INFORMATIVE, b: str = RANDOM) -> list[Row]:
    """Planners ``a`` and ``b`` on the same world and seed: each one's summary ``metric``
    (called ``label`` in the table), and the paired difference b - a, with how many pairs
    ``a`` is lower in. ``papers``: what the paper says of a, b and the difference."""
    pairs = _pairs(trials, a, b)
    diff = {u: p[b].key(metric) - p[a].key(metric) for u, p in pairs.items()}
    wins = sum(d > 0 for d in diff.values())
    return [_exact_row(f"{a}_{metric}", f"{a}: {label}", papers[0],
                       {u: p[a].key(metric) for u, p in pairs.items()}),
            _exact_row(f"{b}_{metric}", f"{b}: {label}", papers[1],
                       {u: p[b].key(metric) for u, p in pairs.items()}),
            _exact_row(f"{b}_minus_{a}_{metric}", f"{label}, {b} − {a}, paired by seed ({a} "
                       f"lower in {wins}/{len(pairs)})", papers[2], diff)]


def boat_rows(trials: Iterable[Trial]) -> list[Row]:
    """The MuJoCo comparison (informative against random, paired by seed): final MSE, the
    paired difference, and the sample counts the boat took."""
    trials = list(trials)
    pairs = _pairs(trials, INFORMATIVE, RANDOM)
    return paired(trials, "final_mse", "final MSE [m²]",
                  ("1.40 m² (real lake)", "—", "informative lower")) + [
        _exact_row(f"{p}_samples", f"{p}: samples", "≈ 1128" if p == INFORMATIVE else "—",
                   {u: v[p].key("samples") for u, v in pairs.items()})
        for p in (INFORMATIVE, RANDOM)]


def path_boat_rows(trials: Iterable[Trial]) -> list[Row]:
    """Issue 13 on the boat: informative-path against informative, final MSE paired by seed."""
    return paired(trials, "final_mse", "final MSE [m²]", ("—", "1.40 m² (real lake)",
                  "informative-path lower on ≥ 4 of 5 seeds (issue 13)"), a=INFORMATIVE_PATH,
                  b=INFORMATIVE)


def platform_cost(boat: Iterable[Trial], kinematic: Iterable[Trial], label: str) -> list[Row]:
    """What the boat costs against the ideal platform, per planner: its final MSE over the
    kinematic trial's MSE (same world, seed, planner) at exactly the boat's sample count."""
    kin = {(t.world, t.seed, t.planner): t for t in kinematic}
    per_planner: dict[str, dict[str, float]] = {}
    for t in boat:
        k = kin.get((t.world, t.seed, t.planner))
        if k is None:
            continue
        n = int(t.key("samples"))
        at = at_sample(k.column("sample"), k.column("mse"), n, str(k.folder))
        per_planner.setdefault(t.planner, {})[f"{t.world} seed {t.seed}"] = t.key("final_mse") / at
    if not per_planner:
        raise SweepError(f"{label}: no boat trial has a kinematic twin (same world, seed, planner)")
    return [_exact_row(f"cost_{label}_{p}".replace(" ", "_"),
                       f"{label}, {p}: boat MSE / kinematic MSE at the boat's sample count", "—",
                       v) for p, v in sorted(per_planner.items())]


def rho0_rows(trials: Iterable[Trial]) -> list[Row]:
    """Informative's final NMSE per re-estimation threshold rho0, one figure per world (and
    seed), with the median number of re-estimations."""
    by: dict[float, dict[str, Trial]] = {}
    for t in trials:
        if t.planner == INFORMATIVE:
            by.setdefault(t.rho0, {})[f"{t.world} seed {t.seed}"] = t
    rows = []
    for rho0, units in sorted(by.items()):
        reest = float(np.median([len(t.key("reestimation_samples")) for t in units.values()]))
        rows.append(_exact_row(f"rho0_{rho0:g}", f"informative final NMSE, rho0 = {rho0:g} "
                               f"(median {reest:g} re-estimations)",
                               "rho0 = 0.6" if rho0 == 0.6 else "—",
                               {u: t.key("final_nmse") for u, t in units.items()}))
    return rows


def dynamic_rows(trials: Iterable[Trial]) -> list[Row]:
    """The piecewise-static field: informative against random, final NMSE, paired."""
    return paired(trials, "final_nmse", "final NMSE",
                  ("converges ≈ 0.1 above static", "does not converge", "informative lower"))


# --------------------------------------------------------------------------- output

@dataclass(frozen=True)
class Section:
    """A table of rows from other sweeps (the boat, rho0, the dynamic field): its key in the
    per-world files, its title, its rows."""

    key: str
    title: str
    rows: tuple[Row, ...]


def world_list(worlds: Iterable[str]) -> str:
    """World names with runs of three or more consecutive seeds abridged: "lake, lake:0..9"."""
    parts: list[list] = []  # [name] or [base, first seed, last seed]
    for w in worlds:
        base, sep, seed = w.partition(":")
        last = parts[-1] if parts else None
        if sep and seed.isdigit() and last and len(last) == 3 and last[0] == base \
                and int(seed) == last[2] + 1:
            last[2] = int(seed)
        elif sep and seed.isdigit():
            parts.append([base, int(seed), int(seed)])
        else:
            parts.append([w])
    return ", ".join(p[0] if len(p) == 1 else f"{p[0]}:{p[1]}..{p[2]}" if p[2] - p[1] >= 2
                     else ", ".join(f"{p[0]}:{i}" for i in range(p[1], p[2] + 1)) for p in parts)


def _cell(s: Spread) -> str:
    return f"**{s.median.text()}** [{s.q25.text()}, {s.q75.text()}]; {s.reached}/{s.n}"


def _verdict(c: Check) -> str:
    if c.target == NO_TARGET:
        return c.measured
    return {True: "✅", False: "❌", None: "❓"}[c.passed] + " " + c.measured


def _target(checks: Sequence[tuple[str, Check]]) -> str:
    """One target text if the families share it, else each family's."""
    targets = dict.fromkeys(c.target for _, c in checks)
    if len(targets) == 1:
        return next(iter(targets))
    return "; ".join(f"{name}: {c.target}" for name, c in checks)


def markdown(families: Sequence[FamilyReport], command: str,
             sections: Sequence[Section] = (), files: str | Path = ".") -> str:
    """The README's comparison section: rows with the families side by side, issue 12's
    acceptance checks, then one table per further section (e.g. the MuJoCo rows);
    ``files``: the folder of the per-world files, as the text names it."""
    files = Path(files)
    lines = [f"<!-- generated by `{command}`; edit the code, not this table -->", "",
             f"Regenerate with `{command}` (runs or resumes the sweeps of experiments/, then "
             f"tabulates them); per-world figures are in `{files / 'per_world.csv'}` and "
             f"`{files / 'per_world.json'}`.", ""]
    if families:
        lines += _family_tables(families)
    for section in sections:
        n = len({u for r in section.rows for u in r.values})
        lines += ["", f"{section.title} (n = {n}; median [IQR]):", "",
                  "| figure | paper | measured |", "|---|---|---|"]
        lines += [f"| {r.what} | {r.paper} | {r.spread.text()} |" for r in section.rows]
    return "\n".join(lines) + "\n"


def _family_tables(families: Sequence[FamilyReport]) -> list[str]:
    """The families' rows side by side, then their acceptance checks (Markdown lines)."""
    names = [f.spec.name for f in families]
    lines = [f"- {f.spec.name}: {len(f.worlds)} worlds ({world_list(f.worlds)}), kinematic "
              f"platform, {f.budget} samples per trial" for f in families]
    lines += ["", "Each figure is a distribution over worlds and seeds, not one trial: it is "
              "computed per world (the random planner's curve is the median over its seeds, "
              "sample by sample) and shown as **median** [interquartile range] over the worlds "
              "(linear interpolation between order statistics), then n reached / n worlds. "
              "Where a world does not reach a target within the budget its figure is a bound "
              "(≤, ≥) or unknown, and a quantile that depends on it is shown as such.", "",
              "| comparison | paper | " + " | ".join(f"{n}: median [IQR]; reached" for n in names)
              + " |", "|---|---|" + "---|" * len(families)]
    for key in dict.fromkeys(k for f in families for k in f.rows):
        row = next(f.rows[key] for f in families if key in f.rows)
        cells = [_cell(f.rows[key].spread) if key in f.rows else "not run" for f in families]
        lines.append(f"| {row.what} | {row.paper} | " + " | ".join(cells) + " |")
    lines += ["", "Acceptance checks (issues 12 and 13):", "",
              "| check | target | " + " | ".join(names) + " |",
              "|---|---|" + "---|" * len(families)]
    for key in dict.fromkeys(k for f in families for k in f.checks):
        present = [(f.spec.name, f.checks[key]) for f in families if key in f.checks]
        cells = [_verdict(f.checks[key]) if key in f.checks else "not run" for f in families]
        lines.append(f"| {present[0][1].what} | {_target(present)} | " + " | ".join(cells) + " |")
    return lines


def per_world_records(families: Sequence[FamilyReport],
                      sections: Sequence[Section] = ()) -> list[dict[str, Any]]:
    """One flat record per (family or section, world; "world seed s" where seeds pair): every row's
    figure (as text, and its interval ``.lo`` / ``.hi``, None where unbounded) and details,
    and every check's per-world details, under ``<key>`` and ``<key>.<field>``."""
    groups = [(f.spec.name, f.worlds, list(f.rows.values()), list(f.checks.values()))
              for f in families]
    groups += [(sec.key, tuple(dict.fromkeys(u for r in sec.rows for u in r.values)),
                list(sec.rows), []) for sec in sections]
    records = []
    for name, units, rows, checks in groups:
        for unit in units:
            rec: dict[str, Any] = {"family": name, "world": unit}
            for row in (r for r in rows if unit in r.values):
                v = row.values[unit]
                rec[row.key] = v.text(6)
                rec[f"{row.key}.lo"] = v.lo if math.isfinite(v.lo) else None
                rec[f"{row.key}.hi"] = v.hi if math.isfinite(v.hi) else None
                rec.update({f"{row.key}.{k}": x for k, x in row.details[unit].items()})
            for check in checks:
                rec.update({f"{check.key}.{k}": x for k, x in check.details.get(unit, {}).items()})
            records.append(rec)
    return records


def write_report(out_dir: str | Path, families: Sequence[FamilyReport], command: str,
                 sections: Sequence[Section] = ()) -> str:
    """Write table.md, per_world.csv and per_world.json into ``out_dir`` (atomically);
    returns the table."""
    out_dir = Path(out_dir)
    text = markdown(families, command, sections, out_dir)
    records = per_world_records(families, sections)
    columns = list(dict.fromkeys(k for r in records for k in r))
    atomic_write_csv(out_dir / "per_world.csv", columns,
                     ([r.get(c, "") if r.get(c) is not None else "" for c in columns]
                      for r in records))
    atomic_write_json(out_dir / "per_world.json", {"command": command, "records": records})
    atomic_write_text(out_dir / "table.md", text)
    return text


#: The lines between which :func:`splice_into` puts the table in a Markdown file (the README).
BEGIN_MARK, END_MARK = "<!-- paper-comparisons:begin -->", "<!-- paper-comparisons:end -->"


def splice_into(path: str | Path, table: str) -> None:
    """Replace what lies between the BEGIN_MARK and END_MARK lines of the Markdown file
    ``path`` by ``table`` (atomically); SweepError unless each mark is there exactly once,
    in that order."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    begins = [i for i, line in enumerate(lines) if line.strip() == BEGIN_MARK]
    ends = [i for i, line in enumerate(lines) if line.strip() == END_MARK]
    if len(begins) != 1 or len(ends) != 1 or begins[0] > ends[0]:
        raise SweepError(f"{path}: needs one line {BEGIN_MARK} and, after it, one line "
                         f"{END_MARK} (found {len(begins)} and {len(ends)})")
    kept = "".join(lines[: begins[0] + 1]) + table + "".join(lines[ends[0]:])
    atomic_write_text(path, kept)
