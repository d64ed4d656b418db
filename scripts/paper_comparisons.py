"""The README's comparisons table (issue 12): run the sweeps of experiments/, tabulate them.

    python scripts/paper_comparisons.py --run --runs runs/paper

runs (or resumes: finished trials are kept) the sweeps of experiments/ the table reads
(issue 12's lakes and oceans: informative and the lawnmowers, random's seeds, fixed
hyperparameters; issue 13's informative-path on the same worlds and on the boat; the boat
and its decomposition; rho0; the dynamic field) into
``runs/paper/<name>/`` (``--only NAME`` for some), then writes ``table.md`` (the README
section, verbatim), ``per_world.csv`` and ``per_world.json`` into ``--out`` (default: the
``--runs`` folder) and prints the table; ``--readme README.md`` also puts it into the README
between its marker lines. Without ``--run`` it only reads the sweep folders already there;
a family none of whose sweeps exist is left out (said on stderr). Every figure is computed
by asvsim.experiments.compare; this script only runs the sweeps and names the folders.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from asvsim.core.config import load_toml
from asvsim.errors import SweepError
from asvsim.experiments.compare import (BEGIN_MARK, CLAIM1_AT, END_MARK, LAKES, OCEANS, Section,
                                        boat_rows, dynamic_rows, family_report, group_family,
                                        load_trials, path_boat_rows, platform_cost, rho0_rows,
                                        splice_into, write_report)
from asvsim.experiments.config import SweepConfig
from asvsim.experiments.executors import LocalExecutor, default_workers
from asvsim.experiments.sweep import run_sweep

EXPERIMENTS = Path(__file__).resolve().parent.parent / "experiments"
#: family -> (its sweeps, the sweep of its informative trials with fixed hyperparameters)
FAMILIES = {LAKES: (("paper_lakes", "paper_lakes_random"), "paper_lakes_fixed"),
            OCEANS: (("paper_oceans", "paper_oceans_random"), "paper_oceans_fixed")}
#: family -> issue 13's informative-path sweep of its worlds (optional: rows when present)
PATH_SWEEPS = {LAKES: "paper_lakes_path", OCEANS: "paper_oceans_path"}
MUJOCO = "paper_mujoco"
#: informative-path on the boat, paired by seed with MUJOCO's informative trials
MUJOCO_PATH = "paper_mujoco_path"
#: the boat's decomposition: (label, sweep), and the kinematic twin of the boat's sweeps
BOAT_VARIANTS = (("full boat", MUJOCO), ("ideal sounder", "paper_mujoco_ideal_sounder"),
                 ("ideal position", "paper_mujoco_ideal_position"))
BOAT_KINEMATIC = "paper_mujoco_kinematic"
RHO0, DYNAMIC = "paper_rho0", "paper_dynamic"
#: every sweep the table reads, in the order --run runs them (issue 12's first)
ALL_EXPERIMENTS = tuple(n for sweeps, fixed in FAMILIES.values() for n in (*sweeps, fixed)) \
    + tuple(n for _, n in BOAT_VARIANTS) + (BOAT_KINEMATIC, RHO0, DYNAMIC) \
    + tuple(PATH_SWEEPS.values()) + (MUJOCO_PATH,)


def run_experiments(runs: Path, workers: int, names: list[str]) -> None:
    """Run (or resume) the sweeps of experiments/<name>.toml into runs/<name>/."""
    failed = []
    for name in names:  # every sweep runs, so one failed trial costs no other sweep its run
        sweep = load_toml(SweepConfig, EXPERIMENTS / f"{name}.toml")
        print(f"== {name}: {sweep.n_trials} trials", file=sys.stderr)
        outcome = run_sweep(sweep, runs / name, LocalExecutor(workers))
        if outcome.failed:
            failed.append(f"{name}: {outcome.failed} trial(s) failed; see {runs / name}")
    if failed:
        raise SystemExit("; ".join(failed))


def read_family(runs: Path, names: tuple[str, ...], optional: tuple[str, ...] = ()):
    """The family grouped from the sweeps ``names`` under ``runs`` and those of ``optional``
    that exist; None if none of ``names`` exists, SweepError if only some do."""
    found = [runs / n for n in names if (runs / n / "results.csv").is_file()]
    if not found:
        return None
    if len(found) < len(names):
        missing = sorted(set(names) - {p.name for p in found})
        raise SweepError(f"{runs}: sweep(s) {', '.join(missing)} missing beside "
                         f"{', '.join(p.name for p in found)}; run them (--run)")
    found += [runs / n for n in optional if (runs / n / "results.csv").is_file()]
    return group_family(t for folder in found for t in load_trials(folder))


def other_sections(runs: Path) -> list[Section]:
    """The tables of the other sweeps found under ``runs``: the boat (and what it costs
    against the kinematic platform), rho0, the dynamic field."""
    def have(name: str) -> bool:
        return (runs / name / "results.csv").is_file()

    sections = []
    if have(MUJOCO):
        rows = boat_rows(load_trials(runs / MUJOCO))
        if have(MUJOCO_PATH):
            rows += path_boat_rows(load_trials(runs / MUJOCO) + load_trials(runs / MUJOCO_PATH))
        if have(BOAT_KINEMATIC):
            kinematic = load_trials(runs / BOAT_KINEMATIC)
            for label, name in BOAT_VARIANTS:
                if have(name):
                    rows += platform_cost(load_trials(runs / name), kinematic, label)
        sections.append(Section("mujoco", "MuJoCo boat on `lake`, 1200 s per trial, informative "
                                "paired by seed with random (and informative-path)", tuple(rows)))
    if have(RHO0):
        sections.append(Section("rho0", "Re-estimation threshold rho0, kinematic, 2000 samples, "
                                "one figure per world", tuple(rho0_rows(load_trials(runs / RHO0)))))
    if have(DYNAMIC):
        sections.append(Section("dynamic", "Dynamic field (a new frame every 200 samples), "
                                "kinematic, 2000 samples, paired by world",
                                tuple(dynamic_rows(load_trials(runs / DYNAMIC)))))
    return sections


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/paper"),
                        help="folder with one sweep folder per experiments/<name>.toml")
    parser.add_argument("--run", action="store_true",
                        help="run (or resume) the sweeps first; otherwise only tabulate")
    parser.add_argument("--only", action="append", choices=ALL_EXPERIMENTS,
                        help="with --run: only these sweeps (repeatable; default: all)")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--out", type=Path, help="where table.md, per_world.csv and "
                                                 "per_world.json go (default: --runs)")
    parser.add_argument("--readme", type=Path,
                        help="also put the table into this Markdown file, between its lines "
                             f"{BEGIN_MARK} and {END_MARK}")
    parser.add_argument("--at", type=int, default=CLAIM1_AT,
                        help=f"claim 1's sample (default {CLAIM1_AT}, the paper's)")
    args = parser.parse_args(argv)
    if args.run:
        run_experiments(args.runs, args.workers, args.only or list(ALL_EXPERIMENTS))

    command = ["python", "scripts/paper_comparisons.py", "--run", "--runs", str(args.runs)]
    if args.out is not None:
        command += ["--out", str(args.out)]
    if args.readme is not None:
        command += ["--readme", str(args.readme)]
    if args.at != CLAIM1_AT:
        command += ["--at", str(args.at)]
    reports = []
    for spec, (sweeps, fixed_name) in FAMILIES.items():
        family = read_family(args.runs, sweeps, (PATH_SWEEPS[spec],))
        if family is None:
            print(f"{spec.name}: no sweeps ({', '.join(sweeps)}) under {args.runs}; left out",
                  file=sys.stderr)
            continue
        fixed = read_family(args.runs, (fixed_name,))
        if fixed is None:
            print(f"{spec.name}: no {fixed_name} sweep; the fixed-hyperparameter check is "
                  "left out", file=sys.stderr)
        reports.append(family_report(spec, family, fixed, at=args.at))
    sections = other_sections(args.runs)
    if not reports and not sections:
        raise SystemExit(f"{args.runs}: no sweep folders to tabulate (run with --run)")
    text = write_report(args.out or args.runs, reports, shlex.join(command), sections)
    if args.readme is not None:
        splice_into(args.readme, text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except SweepError as exc:
        sys.exit(f"paper_comparisons: {exc}")
