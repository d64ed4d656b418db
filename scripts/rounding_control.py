"""Each planner against itself: two sets of the comparisons' runs that differ immaterially.

    python scripts/rounding_control.py --runs runs/paper --after runs/s6

reads the lakes' and oceans' kinematic sweeps (``scripts/paper_comparisons.py --run`` wrote
them) from both folders and prints, per family and planner, how far the second set sits from
the first under issue 13's criteria (asvsim.experiments.rounding_control): the per-world NMSE
ratio at lawnmower-low's sweep end and the ratio of the medians over worlds after sample 200.
Use it for two runs that differ immaterially: other rounding (before and after a change that
keeps the maths) or the 1 mm start of experiments/control_start_lakes.toml (its sweep folder
holds every planner; the script reads the planners both folders have). It says nothing when
the algorithms differ.
"""

from __future__ import annotations

import sys
from pathlib import Path

from design_scores import SWEEPS, emit, runs_parser  # this folder's sibling: the shared options

from asvsim.experiments.compare import group_family, load_trials
from asvsim.experiments.rounding_control import rounding_control


def _family(runs: Path, name: str):
    trials = [t for sweep in SWEEPS[name] if (runs / sweep).is_dir()
              for t in load_trials(runs / sweep) if t.planner != "random"]
    return group_family(trials)


def main(argv: list[str] | None = None) -> int:
    ap = runs_parser(__doc__)
    ap.add_argument("--after", type=Path, required=True, help="the second runs folder")
    args = ap.parse_args(argv)
    report = {}
    for name in args.family or sorted(SWEEPS):
        before, after = _family(args.runs, name), _family(args.after, name)
        planners = [p for p in next(iter(before.values())) if p in next(iter(after.values()))]
        report[name] = {p: rounding_control(before, after, p) for p in planners}
    return emit(report, args.out)


if __name__ == "__main__":
    sys.exit(main())
