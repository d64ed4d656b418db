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

import dataclasses
import json
import sys
from pathlib import Path

from design_scores import SWEEPS, emit, runs_parser  # this folder's sibling: the shared options

from asvsim.experiments.analysis import load_curve, spread
from asvsim.experiments.compare import (CLAIM1_AT, INFORMATIVE, LAWNMOWER_HIGH, Trial, at_sample,
                                        budget_of, claim1_against, group_family, load_trials,
                                        runs_of)
from asvsim.experiments.design import claim1_of
from asvsim.mission.config import load_config
from asvsim.mission.run import run_trial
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


def family_report(runs: Path, name: str) -> dict:
    family = group_family(t for t in load_trials(runs / SWEEPS[name][0])
                          if t.planner in (INFORMATIVE, LAWNMOWER_HIGH))
    budget = budget_of(family)
    per_world, design, learner = {}, [], []
    for world in family:
        high = runs_of(family, world, LAWNMOWER_HIGH)[0]
        mine = known_trial(runs_of(family, world, INFORMATIVE)[0], high,
                           runs / "known_hyperparameters" / world.replace(":", "-"))
        d, details = claim1_of(high, mine, budget)
        target = at_sample(mine.column("sample"), mine.column("nmse"), CLAIM1_AT, str(mine.folder))
        s, _ = claim1_against(target, [high], budget)
        design.append(d)
        learner.append(s)
        per_world[world] = {"by_design": d.text(), "with_sogp": s.text(), **details}
        print(f"{world}: by design {d.text()}, with its SOGP {s.text()}", file=sys.stderr)
    return {"claim1_by_design": spread(design).text(), "claim1_with_sogp": spread(learner).text(),
            "per_world": per_world}


def main(argv: list[str] | None = None) -> int:
    args = runs_parser(__doc__).parse_args(argv)
    return emit({name: family_report(args.runs, name) for name in (args.family or sorted(SWEEPS))},
                args.out)


if __name__ == "__main__":
    sys.exit(main())
