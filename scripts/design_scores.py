"""Claims 1 and 2 by sampling design alone (asvsim.experiments.design), from the comparisons' runs.

    python scripts/design_scores.py --runs runs/paper

reads the kinematic sweeps ``scripts/paper_comparisons.py --run`` wrote (the lakes' and the
oceans' informative/lawnmower trials, and informative-path's when present), scores every
planner's samples with an exact GP and the baseline's final hyperparameters, and prints one
JSON object: per family and row, the median [q25, q75] over worlds, how many reached, and
every world's figure with what it was computed from. ``--sweep-variants`` adds, for the
lakes (all-water boxes, where the sweeps' straight legs are the kinematic platform's route),
how 20 other sweeps (spacing x0.8-1.25, margin 5 or 2 m, heading east or north) cut at
lawnmower-low's sweep end compare with its own design (asvsim.experiments.design.sweep_variants).
``--out FILE`` also writes it (atomically). Takes several minutes (an exact GP per scored
sample count).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from asvsim.core.io import atomic_write_json
import numpy as np

from asvsim.experiments.compare import (INFORMATIVE, INFORMATIVE_PATH, LAWNMOWER_LOW, group_family,
                                        load_trials, runs_of)
from asvsim.experiments.design import design_claim1, design_claim2, sweep_variants

#: family -> the sweeps of its deterministic planners (informative-path's is optional)
SWEEPS = {"lakes": ("paper_lakes", "paper_lakes_path"), "oceans": ("paper_oceans", "paper_oceans_path")}


def family_rows(runs: Path, name: str) -> dict:
    main, path = (runs / s for s in SWEEPS[name])
    trials = [t for t in load_trials(main) if t.planner != "random"]
    planners = [INFORMATIVE]
    if path.is_dir():
        trials += load_trials(path)
        planners.append(INFORMATIVE_PATH)
    family = group_family(trials)
    out = {}
    for planner in planners:
        for row in (design_claim1(family, planner), design_claim2(family, planner)):
            s = row.spread
            out[row.key] = {"what": row.what, "median": s.median.text(), "q25": s.q25.text(),
                            "q75": s.q75.text(), "reached": s.reached, "worlds": s.n,
                            "per_world": {w: {"value": row.values[w].text(), **row.details[w]}
                                          for w in row.values}}
    return out


def variant_rows(runs: Path) -> dict:
    """Per lake, every sweep variant's design NMSE / lawnmower-low's own; per variant the
    median over lakes and how many lakes it beats lawnmower-low on."""
    family = group_family(t for t in load_trials(runs / SWEEPS["lakes"][0]) if t.planner == LAWNMOWER_LOW)
    per_world = {w: sweep_variants(runs_of(family, w, LAWNMOWER_LOW)[0]) for w in family}
    names = [k for k in next(iter(per_world.values())) if k != "own"]
    # Below by more than round-off: lawnmower-low's own variant scores 1 +- 1e-15.
    summary = {k: {"median_ratio": float(np.median([v[k] for v in per_world.values()])),
                   "lakes_below": sum(v[k] < 1 - 1e-9 for v in per_world.values()),
                   "lakes": len(per_world)}
               for k in names}
    best = {w: min((v[k], k) for k in names) for w, v in per_world.items()}
    return {"variants": summary, "best_per_lake": {w: {"ratio": r, "variant": k} for w, (r, k) in best.items()},
            "per_world": per_world}


def runs_parser(doc: str) -> argparse.ArgumentParser:
    """The options these scripts share: --runs, --family (repeatable), --out."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("runs/paper"), help="the comparisons' runs folder")
    ap.add_argument("--family", choices=sorted(SWEEPS), action="append",
                    help="only this family (repeatable; default both)")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    return ap


def emit(report: dict, out: Path | None) -> int:
    """Print ``report`` as JSON and, with ``out``, also write it there (atomically)."""
    print(json.dumps(report, indent=2, default=str))
    if out:
        atomic_write_json(out, report)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = runs_parser(__doc__)
    ap.add_argument("--sweep-variants", action="store_true",
                    help="also compare 20 other sweeps with lawnmower-low's on the lakes")
    args = ap.parse_args(argv)
    report = {name: family_rows(args.runs, name) for name in (args.family or sorted(SWEEPS))}
    if args.sweep_variants:
        report["lake_sweep_variants"] = variant_rows(args.runs)
    return emit(report, args.out)


if __name__ == "__main__":
    sys.exit(main())
