"""Reference error curves for regression tests: measure them, compare within a band, report changes.

A :class:`ReferenceSet` is a small sweep (fixed worlds and seeds) plus sample *windows*
over which its curves are summarised. The stored reference (JSON, under
``tests/reference/``) holds, per planner, each trial's geometric-mean NMSE over each
window and the geometric mean of those over the trials.

Why windows, and why the mean over a set: the curves of this loop are chaotic. Moving
the start by 1.5 m, or a harmless change that flips one near-tie in the planner's
argmax or shifts one hyperparameter re-estimation, changes a single trial's NMSE at a
given sample by large factors (up to 7 with an earlier learner; docs/experiments.md).
Averaging log error over a window of samples and over a set of trials brings the swing
of harmless changes down to at most about x1.8 (kinematic; x1.34 for the informative
planner) / x1.9 (MuJoCo), while the regressions tried (the random planner in informative's
place, a 10-, 30- or 50-BV learner, a novelty threshold of 1e-2, 2 m lengthscales) move a
window by x1.65 to x27. The band: every window's value within a
factor ``1 + tolerance[planner]`` of the stored one.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from asvsim.core.io import atomic_write_json
from asvsim.experiments.sweep import DEFAULT_CONFIG_CLS, DEFAULT_RUNNER, run_sweep
from asvsim.experiments.analysis import load_curve, load_results
from asvsim.experiments.config import SweepConfig

REGENERATE = "python scripts/update_reference_curves.py"


@dataclass(frozen=True)
class ReferenceSet:
    """A regression sweep: what runs, the windows its curves are summarised over, the band.

    windows: (first, last) sample counts, inclusive, over which ``metric`` is averaged
    (geometric mean). tolerance: per planner, the allowed relative change of each window's
    value (geometric mean over the set's trials). weakened: deliberately weaker learners
    (label -> trial overrides, informative planner) that the band must catch; the tests
    use some (tests/test_regression_curves.py: WEAKENED_TESTED), ``--calibrate`` all.
    """

    name: str
    sweep: SweepConfig
    windows: tuple[tuple[int, int], ...]
    tolerance: Mapping[str, float]
    weakened: Mapping[str, dict]
    metric: str = "nmse"


#: The reference trials score on a stride of the lake grid (~1600 of its 13,764 water nodes)
#: and the uncertainty once, at the end: a regression band compares a curve with itself, so
#: it needs the same grid each time, not the finest one, and this halves the tests' cost.
REGRESSION_SCORING = {"eval_max_nodes": 1600, "uncertainty_every": 100000}

REFERENCE_SETS = {
    "kinematic-lake": ReferenceSet(
        name="kinematic-lake",
        # Four lakes, not four seeds: on one lake the informative and lawnmower planners
        # are deterministic on the kinematic platform, so seeds would repeat one trial.
        sweep=SweepConfig(worlds=("lake", "lake:1", "lake:2", "lake:3"),
                          planners=("informative", "lawnmower-high", "lawnmower-low", "random"),
                          platforms=("kinematic",), rho0=(0.6,), seeds=(0,),
                          trial={"samples": 1500, "duration_s": 0.0, **REGRESSION_SCORING}),
        windows=((1, 300), (301, 800), (801, 1500)),
        # Sized from ``update_reference_curves.py --calibrate`` (docs/experiments.md), last run
        # with the issue-12 learner on 2026-12-17 (session 4): harmless perturbations (start
        # moved 1.5 m, novelty threshold x10) swing informative's windows up to x1.25, the
        # lawnmowers' x1.66 and random's x1.61 (down); random in informative's place moves the
        # informative windows x2.8-4.2 (after sample 300), capacity 10 x2.7-11.7, capacity 30
        # x2.3, novelty threshold 1e-2 x1.88, capacity 50 x1.36 (last window). Informative's
        # band, x1.35, is the largest harmless swing plus about 8 % (as before, when it was
        # x1.45 over a swing of x1.34), so capacity 50 now sits on its edge.
        tolerance={"informative": 0.35, "random": 1.5, "lawnmower-high": 1.0,
                   "lawnmower-low": 1.0},
        weakened={"capacity 10": {"capacity": 10}, "capacity 30": {"capacity": 30},
                  "capacity 50": {"capacity": 50},
                  "novelty threshold 1e-2": {"gp": {"novelty_tol": 1e-2}}}),
    "mujoco-short": ReferenceSet(
        name="mujoco-short",
        # The full boat for 600 s (about 570 samples), four seeds (sensor noise and gusts
        # differ). MSE, since that is what the field trial reports.
        # Shorter runs do not work as a reference: over the first 200 s the map error is
        # dominated by the unvisited water, and a weaker learner that stays nearer the
        # prior mean there scores *better* (measured; docs/experiments.md).
        sweep=SweepConfig(worlds=("lake",), planners=("informative",),
                          platforms=("mujoco",), rho0=(0.6,), seeds=(0, 1, 2, 3),
                          trial={"duration_s": 600.0, **REGRESSION_SCORING}),
        windows=((1, 250), (251, 550)),
        # Calibrated as above. With the identified controller model (issue 16) and the issue-12
        # learner (session 4): harmless perturbations x1.11 (start moved 1.5 m) and x1.13
        # (novelty threshold x10); capacity 10 x2.54, a 2 m start x3.2, a 2 m lengthscale
        # kept fixed x4.2 (samples 251-550). The band, x2, keeps the largest harmless swing
        # ever measured on this set (x1.91, with the physical model) inside and catches all three.
        tolerance={"informative": 1.0},
        weakened={"capacity 10": {"capacity": 10},
                  "lengthscale 2 m": {"gp": {"lengthscales_m": [2.0, 2.0]}},
                  "lengthscale 2 m, fixed": {"gp": {"lengthscales_m": [2.0, 2.0], "min_refit_bv": 1000000}}},
        metric="mse"),
}


def geometric_mean(values) -> float:
    """exp(mean(log v)) of positive values; NaN if there are none or any is not positive/finite."""
    v = np.asarray(values, dtype=float)
    if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        return math.nan
    return float(np.exp(np.mean(np.log(v))))


def window_means(curve: dict[str, np.ndarray], metric: str,
                 windows: tuple[tuple[int, int], ...]) -> list[float]:
    """The geometric mean of ``curve[metric]`` over the samples of each window (NaN if the
    window holds no sample, or a diverged value)."""
    out = []
    for first, last in windows:
        inside = (curve["sample"] >= first) & (curve["sample"] <= last)
        out.append(geometric_mean(curve[metric][inside]))
    return out


def measure(ref: ReferenceSet, workdir: str | Path, executor, *,
            planners: tuple[str, ...] | None = None, trial: dict | None = None,
            runner: str = DEFAULT_RUNNER, config_cls: Any = DEFAULT_CONFIG_CLS) -> dict:
    """Run ``ref``'s sweep (optionally only some planners, with extra trial overrides) under
    ``workdir`` and return its window values, in the stored reference's form."""
    sweep = ref.sweep
    if planners is not None:
        sweep = dataclasses.replace(sweep, planners=tuple(planners))
    if trial:
        sweep = dataclasses.replace(sweep, trial={**sweep.trial, **trial})
    workdir = Path(workdir)
    outcome = run_sweep(sweep, workdir, executor, runner=runner, config_cls=config_cls,
                        progress=False)
    if outcome.failed:
        errors = "; ".join(r["error"] for r in outcome.rows if r["status"] == "failed")
        raise RuntimeError(f"reference set {ref.name}: {outcome.failed} trial(s) failed: {errors}")
    curves: dict[str, dict] = {}
    for row in load_results(workdir):
        entry = curves.setdefault(row["planner"], {"per_trial": {}})
        entry["per_trial"][f"{row['world']}/seed{row['seed']}"] = window_means(
            load_curve(workdir / row["trial_id"]), ref.metric, ref.windows)
    for entry in curves.values():
        trials = list(entry["per_trial"].values())
        entry["geomean"] = [geometric_mean([t[i] for t in trials])
                            for i in range(len(ref.windows))]
    return {"name": ref.name, "metric": ref.metric, "windows": [list(w) for w in ref.windows],
            "tolerance": dict(ref.tolerance), "worlds": list(sweep.worlds),
            "seeds": list(sweep.seeds), "trial": dict(sweep.trial), "regenerate": REGENERATE,
            "curves": dict(sorted(curves.items()))}


def _window_name(window) -> str:
    return f"samples {window[0]}-{window[1]}"


def band_violations(reference: dict, measured: dict, *, planner: str,
                    as_planner: str | None = None) -> list[str]:
    """Windows in which ``measured[planner]`` leaves the band around the reference of
    ``as_planner`` (default the same planner); empty if it stays inside."""
    target = as_planner or planner
    ref_curve = reference["curves"][target]["geomean"]
    new_curve = measured["curves"][planner]["geomean"]
    factor = 1.0 + reference["tolerance"][target]
    out = []
    for window, old, new in zip(reference["windows"], ref_curve, new_curve):
        if not (math.isfinite(new) and old / factor <= new <= old * factor):
            out.append(f"{planner} over {_window_name(window)}: {reference['metric']} {new:.4g} "
                       f"outside [{old / factor:.4g}, {old * factor:.4g}] (reference {old:.4g})")
    return out


def diff_report(old: dict | None, new: dict) -> list[str]:
    """Human-readable changes from the stored reference ``old`` to ``new`` (per planner and
    window, relative change), flagging those outside the band."""
    if old is None:
        return [f"{new['name']}: new reference (no previous file)"] + [
            f"{new['name']}/{planner} {_window_name(w)}: {v:.4g}"
            for planner, entry in new["curves"].items()
            for w, v in zip(new["windows"], entry["geomean"])]
    lines = []
    if old.get("windows") != new["windows"] or old.get("trial") != new["trial"] \
            or old.get("worlds") != new["worlds"]:
        lines.append(f"{new['name']}: set-up changed (windows {old.get('windows')} -> "
                     f"{new['windows']}, worlds {old.get('worlds')} -> {new['worlds']}, "
                     f"trial {old.get('trial')} -> {new['trial']})")
    for planner, entry in new["curves"].items():
        before = old.get("curves", {}).get(planner)
        if before is None:
            lines.append(f"{new['name']}/{planner}: new planner")
            continue
        factor = 1.0 + new["tolerance"][planner]
        for w, a, b in zip(new["windows"], before["geomean"], entry["geomean"]):
            change = b / a - 1.0 if a else math.inf
            flag = "" if a / factor <= b <= a * factor else "  OUTSIDE BAND"
            lines.append(f"{new['name']}/{planner} {_window_name(w)}: {a:.4g} -> {b:.4g} "
                         f"({change:+.1%}){flag}")
    return lines


#: Changes that should not count as regressions (trial overrides): the swing they cause is
#: the noise floor the band must tolerate. The lakes' default start is their centre (0, 0).
PERTURBATIONS = {"start moved 1.5 m": {"start_xy": [1.5, 1.5]},
                 "novelty threshold x10": {"gp": {"novelty_tol": 1e-5}}}
def calibrate(ref: ReferenceSet, workdir: str | Path, executor, *,
              perturbations: Mapping[str, dict] = PERTURBATIONS, **kw) -> list[str]:
    """Measure how far harmless perturbations and the set's deliberately weakened learners
    (and, if the set has it, the random planner in informative's place) move each window
    (as a factor of the unperturbed value), and say whether the band tolerates them.

    A good band tolerates every perturbation and catches every regression; these lines
    are what to look at before changing ``ref.tolerance``. ``kw`` goes to :func:`measure`.
    """
    workdir = Path(workdir)
    base = measure(ref, workdir / "base", executor, **kw)
    lines = []

    def compare(label: str, new: dict, planner: str, as_planner: str | None = None) -> None:
        target = as_planner or planner
        factors = [b / a for a, b in zip(base["curves"][target]["geomean"],
                                         new["curves"][planner]["geomean"])]
        caught = bool(band_violations(base, new, planner=planner, as_planner=as_planner))
        lines.append(f"{label:<28} {planner:<15} x " + " ".join(f"{f:6.3f}" for f in factors)
                     + f"  band x{1 + ref.tolerance[target]:.2f}: "
                     + ("caught" if caught else "tolerated"))

    for i, (label, trial) in enumerate(perturbations.items()):
        new = measure(ref, workdir / f"perturbation{i}", executor, trial=trial, **kw)
        for planner in new["curves"]:
            compare(f"perturbation: {label}", new, planner)
    if "random" in base["curves"]:
        compare("regression: random planner", base, "random", as_planner="informative")
    for i, (label, trial) in enumerate(ref.weakened.items()):
        new = measure(ref, workdir / f"regression{i}", executor, planners=("informative",),
                      trial=trial, **kw)
        compare(f"regression: {label}", new, "informative")
    return lines


def load_reference(path: str | Path) -> dict | None:
    """The stored reference at ``path``, or None if there is none yet."""
    path = Path(path)
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def save_reference(path: str | Path, data: dict) -> Path:
    """Store a reference (atomically)."""
    return atomic_write_json(path, data)
