"""Reference error curves for regression tests: measure them, compare within a band, report changes.

A :class:`ReferenceSet` is a small sweep (fixed worlds and seeds, short trials) plus the
sample counts ("checkpoints") at which its curves are kept. The stored reference (JSON,
under ``tests/reference/``) holds, per planner, the metric of each trial (world/seed) at
each checkpoint and their geometric mean over the trials.

The band is on that geometric mean: at every checkpoint the new value must lie within a
factor ``1 + tolerance`` of the stored one. The mean over the set is what is compared
because one trial's path can change a lot from a harmless change (a near-tie in the
planner's argmax flips), while a real regression moves the whole set; the
tolerance is sized from the measured gaps between planners (see docs/experiments.md),
so that swapping the informative planner for random, or shrinking the SOGP, breaks it.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from asvsim.io import atomic_write_json
from asvsim.sweep import DEFAULT_CONFIG_CLS, DEFAULT_RUNNER, run_sweep
from asvsim.sweep_analysis import load_curve, load_results, value_at
from asvsim.sweep_config import SweepConfig

REGENERATE = "python scripts/update_reference_curves.py"


@dataclass(frozen=True)
class ReferenceSet:
    """A regression sweep: what runs, where its curves are read, and the band's width.

    checkpoints: sample counts at which ``metric`` is compared.
    tolerance: allowed relative change of the seed-geometric-mean at each checkpoint.
    """

    name: str
    sweep: SweepConfig
    checkpoints: tuple[int, ...]
    tolerance: float
    metric: str = "nmse"


REFERENCE_SETS = {
    "kinematic-lake": ReferenceSet(
        name="kinematic-lake",
        # Three lakes, not three seeds: on one lake the informative and lawnmower planners
        # are deterministic on the kinematic platform, so seeds would repeat one trial.
        sweep=SweepConfig(worlds=("lake", "lake:1", "lake:2"),
                          planners=("informative", "lawnmower-high", "lawnmower-low", "random"),
                          platforms=("kinematic",), rho0=(0.6,), seeds=(0,),
                          trial={"samples": 300, "duration_s": 0.0}),
        checkpoints=(50, 100, 200, 300),
        tolerance=0.25),
    "mujoco-short": ReferenceSet(
        name="mujoco-short",
        sweep=SweepConfig(worlds=("lake",), planners=("informative",), platforms=("mujoco",),
                          rho0=(0.6,), seeds=(0,), trial={"duration_s": 120.0}),
        checkpoints=(30, 60, 90),
        tolerance=0.35,
        metric="mse"),
}


def geometric_mean(values: list[float]) -> float:
    """exp(mean(log v)) of positive values; NaN if any is missing or not positive."""
    v = np.asarray(values, dtype=float)
    if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        return math.nan
    return float(np.exp(np.mean(np.log(v))))


def measure(ref: ReferenceSet, workdir: str | Path, executor, *,
            planners: tuple[str, ...] | None = None, trial: dict | None = None,
            runner: str = DEFAULT_RUNNER, config_cls: Any = DEFAULT_CONFIG_CLS) -> dict:
    """Run ``ref``'s sweep (optionally only some planners, with extra trial overrides) under
    ``workdir`` and return its curves at the checkpoints, in the stored reference's form."""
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
        c = load_curve(workdir / row["trial_id"])
        entry = curves.setdefault(row["planner"], {"per_trial": {}})
        entry["per_trial"][f"{row['world']}/seed{row['seed']}"] = [
            value_at(c["sample"], c[ref.metric], n) for n in ref.checkpoints]
    for entry in curves.values():
        trials = list(entry["per_trial"].values())
        entry["geomean"] = [geometric_mean([t[i] for t in trials])
                            for i in range(len(ref.checkpoints))]
    return {"name": ref.name, "metric": ref.metric, "checkpoints": list(ref.checkpoints),
            "tolerance": ref.tolerance, "worlds": list(sweep.worlds), "seeds": list(sweep.seeds),
            "trial": dict(sweep.trial), "regenerate": REGENERATE,
            "curves": dict(sorted(curves.items()))}


def band_violations(reference: dict, measured: dict, *, planner: str,
                    as_planner: str | None = None) -> list[str]:
    """Checkpoints at which ``measured[planner]`` leaves the band around the reference curve of
    ``as_planner`` (default the same planner); empty if it stays inside."""
    ref_curve = reference["curves"][as_planner or planner]["geomean"]
    new_curve = measured["curves"][planner]["geomean"]
    factor = 1.0 + reference["tolerance"]
    out = []
    for n, old, new in zip(reference["checkpoints"], ref_curve, new_curve):
        if not (math.isfinite(new) and old / factor <= new <= old * factor):
            out.append(f"{planner} at {n} samples: {reference['metric']} {new:.4g} outside "
                       f"[{old / factor:.4g}, {old * factor:.4g}] (reference {old:.4g})")
    return out


def diff_report(old: dict | None, new: dict) -> list[str]:
    """Human-readable changes from the stored reference ``old`` to ``new`` (per planner and
    checkpoint, relative change of the geometric mean), flagging those outside the band."""
    if old is None:
        return [f"{new['name']}: new reference (no previous file)"] + [
            f"{new['name']}/{planner} @ {n}: {v:.4g}"
            for planner, entry in new["curves"].items()
            for n, v in zip(new["checkpoints"], entry["geomean"])]
    lines = []
    if old.get("checkpoints") != new["checkpoints"] or old.get("trial") != new["trial"]:
        lines.append(f"{new['name']}: set-up changed (checkpoints {old.get('checkpoints')} -> "
                     f"{new['checkpoints']}, trial {old.get('trial')} -> {new['trial']})")
    factor = 1.0 + new["tolerance"]
    for planner, entry in new["curves"].items():
        before = old.get("curves", {}).get(planner)
        if before is None:
            lines.append(f"{new['name']}/{planner}: new planner")
            continue
        for n, a, b in zip(new["checkpoints"], before["geomean"], entry["geomean"]):
            change = b / a - 1.0 if a else math.inf
            flag = "  OUTSIDE BAND" if not (a / factor <= b <= a * factor) else ""
            lines.append(f"{new['name']}/{planner} @ {n}: {a:.4g} -> {b:.4g} "
                         f"({change:+.1%}){flag}")
    return lines


def load_reference(path: str | Path) -> dict | None:
    """The stored reference at ``path``, or None if there is none yet."""
    path = Path(path)
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def save_reference(path: str | Path, data: dict) -> Path:
    """Store a reference (atomically)."""
    return atomic_write_json(path, data)
