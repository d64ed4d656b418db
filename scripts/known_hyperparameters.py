"""What a learner that knew the hyperparameters would reach on claim 1 (issue 12).

    python scripts/known_hyperparameters.py --runs runs/paper [--family lakes|oceans]

For every world of the family's comparison sweep (``paper_lakes`` / ``paper_oceans``, which
``scripts/paper_comparisons.py --run`` writes), runs the informative trial again with its
hyperparameters fixed from sample 1 at the values lawnmower-high's learner ended with on that
world and re-estimation off (rho0 = 1 and a minimum BV count above the capacity, as
``experiments/paper_lakes_fixed.toml``), everything else as in the comparison's own informative
trial, into ``RUNS/known_hyperparameters/<world>/`` (a finished trial is kept). It prints one
JSON object: per world, claim 1 the paper's way by design (an exact GP on the new trial's
samples, asvsim.experiments.design.claim1_of) and with its own SOGP (its metrics.csv against
lawnmower-high's curve), and their medians [q25, q75] over the worlds. Lakes ~10 min, oceans
~15 min on two free cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from asvsim.core.io import atomic_write_json
from asvsim.experiments.analysis import Bounded, load_curve, spread
from asvsim.experiments.compare import (CLAIM1_AT, INFORMATIVE, LAWNMOWER_HIGH, Trial, at_sample,
                                        budget_of, first_reaching, group_family, load_trials,
                                        runs_of)
from asvsim.experiments.design import claim1_of
from asvsim.mission.config import load_config
from asvsim.mission.run import run_trial

SWEEPS = {"lakes": "paper_lakes", "oceans": "paper_oceans"}
#: A minimum BV count for re-estimation that no capacity reaches: re-estimation off.
NEVER = 10 ** 6


def known_trial(informative: Trial, high: Trial, out: Path) -> Trial:
    """``informative``'s trial rerun into ``out`` with ``high``'s final hyperparameters fixed."""
    if not (out / "summary.json").is_file():
        cfg = load_config(informative.folder / "config.toml")
        hp = high.key("hyperparameters")
        gp = dataclasses.replace(cfg.gp, signal_var=hp["signal_var"], noise_var=hp["noise_var"],
                                 lengthscales_m=tuple(hp["lengthscales_m"]), min_refit_bv=NEVER)
        run_trial(dataclasses.replace(cfg, gp=gp, rho0=1.0), out, progress=False, figures=False)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return dataclasses.replace(informative, folder=out, rho0=1.0, curve=load_curve(out), summary=summary)


def learner_claim1(high: Trial, mine: Trial, budget: int) -> Bounded:
    """Claim 1 the paper's way from the two trials' own NMSE curves."""
    target = at_sample(mine.column("sample"), mine.column("nmse"), CLAIM1_AT, str(mine.folder))
    n = first_reaching(high.column("sample"), high.column("nmse"), target, budget)
    return Bounded.exact(CLAIM1_AT / n) if n else Bounded(-float("inf"), CLAIM1_AT / (budget + 1))


def family_report(runs: Path, name: str) -> dict:
    family = group_family(t for t in load_trials(runs / SWEEPS[name])
                          if t.planner in (INFORMATIVE, LAWNMOWER_HIGH))
    budget = budget_of(family)
    per_world, design, learner = {}, [], []
    for world in family:
        high = runs_of(family, world, LAWNMOWER_HIGH)[0]
        mine = known_trial(runs_of(family, world, INFORMATIVE)[0], high,
                           runs / "known_hyperparameters" / world.replace(":", "-"))
        d, details = claim1_of(high, mine, budget)
        s = learner_claim1(high, mine, budget)
        design.append(d)
        learner.append(s)
        per_world[world] = {"by_design": d.text(), "with_sogp": s.text(), **details}
        print(f"{world}: by design {d.text()}, with its SOGP {s.text()}", file=sys.stderr)
    return {"claim1_by_design": spread(design).text(), "claim1_with_sogp": spread(learner).text(),
            "per_world": per_world}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("runs/paper"), help="the comparisons' runs folder")
    ap.add_argument("--family", choices=sorted(SWEEPS), action="append",
                    help="only this family (repeatable; default both)")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    args = ap.parse_args(argv)
    report = {name: family_report(args.runs, name) for name in (args.family or sorted(SWEEPS))}
    print(json.dumps(report, indent=2, default=str))
    if args.out:
        atomic_write_json(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
