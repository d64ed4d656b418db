"""The README's table of the paper's comparisons, from finished sweep directories.

    python scripts/paper_comparisons.py --static runs/paper_static \\
        --static-long runs/paper_informative_long --variants runs/paper_static_variants \\
        --variants-long runs/paper_informative_long_variants --rho runs/paper_rho0 \\
        --dynamic runs/paper_dynamic --mujoco runs/paper_mujoco \\
        --mujoco-kinematic runs/paper_mujoco_kinematic --out runs/paper_table.md

Each option is optional; the table has a row for each sweep given. The sweeps are the
TOML files under experiments/ (see docs/experiments.md for the commands). The figures are
computed by asvsim.sweep_compare; this script only lays them out as Markdown.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asvsim.io import atomic_write_text
from asvsim.sweep_compare import (final_by, fmt, nmse_at_lawnmower_low_end, platform_cost,
                                  samples_ratio_vs_lawnmower_high, samples_to_reach_by_planner)

PLANNERS = ("informative", "lawnmower-high", "lawnmower-low", "random")
TARGETS = (0.5, 0.1, 0.05, 0.02)


def static_rows(label: str, sweepdir: Path, long_dir: Path | None) -> list[str]:
    r1 = samples_ratio_vs_lawnmower_high(sweepdir, informative_dir=long_dir)
    r2 = nmse_at_lawnmower_low_end(sweepdir)
    reach = samples_to_reach_by_planner(sweepdir, TARGETS)
    reach_cells = "; ".join(
        f"{p}: " + ", ".join(f"{t:g} → {fmt(stat, 4) if k else 'never'}"
                             + (f" [{k}/{n}]" if 0 < k < n else "")
                             for t, (stat, k, n) in reach[p].items())
        for p in PLANNERS if p in reach)
    return [
        f"| 1 ({label}) | samples informative needs to reach the NMSE at which lawnmower-high "
        "ends its sweep, as a ratio to lawnmower-high's samples | about 1000 / 1700 = 0.59 | "
        f"{fmt(r1['ratio'])}: informative {fmt(r1['informative_samples'], 4)} vs "
        f"lawnmower-high {fmt(r1['lh_samples'], 4)} samples (target NMSE "
        f"{fmt(r1['lh_final_nmse'])}); reached in {r1['reached']} of {r1['trials']} trials "
        f"within {fmt(r1['informative_budget'], 4)} samples |",
        f"| 1b ({label}) | samples to reach NMSE 0.5 / 0.1 / 0.05 / 0.02 (mean over the trials "
        "that do [how many of all, if not all]) | — | " + reach_cells + " |",
        f"| 2 ({label}) | NMSE at the sample count where lawnmower-low finishes "
        f"({fmt(r2['samples'], 4)} samples) | informative lowest; lawnmower-low about twice "
        "informative's error (MSE 0.4 vs 0.2 in the paper's units) | "
        + "; ".join(f"{p} {fmt(r2[p])}" for p in PLANNERS if p in r2) + " |",
    ]


def rho_rows(sweepdir: Path) -> list[str]:
    stats = final_by(sweepdir, "rho0", planner="informative", platform="kinematic")
    cells = "; ".join(f"{rho:g}: {fmt(s['final_nmse'])}, {s['reestimations'][0]:.3g} re-est."
                      for rho, s in stats.items())
    return ["| 3 | informative, final NMSE (and mean re-estimations) per rho0 | "
            "rho0 = 0.6 used; no sweep reported | " + cells + " |"]


def dynamic_rows(sweepdir: Path) -> list[str]:
    stats = final_by(sweepdir, "planner", world=None)
    cells = "; ".join(f"{p} {fmt(stats[p]['final_nmse'])}" for p in ("informative", "random")
                      if p in stats)
    return ["| 4 | dynamic field (new frame every 200 samples), final NMSE | informative "
            "converges (about 0.1 above its static error), random does not | " + cells + " |"]


def mujoco_rows(sweepdir: Path, kinematic: Path | None) -> list[str]:
    stats = final_by(sweepdir, "planner", metric="final_mse", platform="mujoco")
    cells = "; ".join(f"{p} {fmt(stats[p]['final_mse'])} m² after "
                      f"{fmt(stats[p]['samples'], 4)} samples"
                      for p in ("informative", "random") if p in stats)
    rows = ["| 5a | mujoco platform, 1200 s, final MSE | informative field run: 1.40 m² "
            "after about 1128 samples | " + cells + " |"]
    if kinematic is not None:
        cost = platform_cost(sweepdir, kinematic)
        cells = "; ".join(f"{p}: mujoco {fmt(c['physical'])} vs kinematic {fmt(c['kinematic'])} m²,"
                          f" ratio {fmt(c['ratio'])}" for p, c in cost.items())
        rows.append("| 5b | cost of the physical boat (dynamics, EKF error, sounder footprint) "
                    "against the ideal kinematic platform: MSE at the same sample count, same "
                    "world and seed | not reported | " + cells + " |")
    return rows


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--static", type=Path, help="sweep of the four planners (kinematic)")
    parser.add_argument("--static-long", type=Path,
                        help="longer informative trials of the --static worlds and seeds")
    parser.add_argument("--variants", type=Path,
                        help="sweep of the four planners on seeded lake variants")
    parser.add_argument("--variants-long", type=Path,
                        help="longer informative trials of the --variants worlds")
    parser.add_argument("--rho", type=Path, help="sweep of rho0 for the informative planner")
    parser.add_argument("--dynamic", type=Path, help="sweep on the dynamic world")
    parser.add_argument("--mujoco", type=Path, help="sweep on the mujoco platform")
    parser.add_argument("--mujoco-kinematic", type=Path,
                        help="kinematic sweep of the --mujoco worlds, seeds and planners "
                             "(at least as many samples)")
    parser.add_argument("--out", type=Path, help="also write the table here (Markdown)")
    args = parser.parse_args(argv)
    lines = ["| # | comparison | paper | measured here: mean ± s.d. (n = seeds) |",
             "|---|---|---|---|"]
    if args.static:
        lines += static_rows("default lake", args.static, args.static_long)
    if args.variants:
        lines += static_rows("lake variants", args.variants, args.variants_long)
    if args.rho:
        lines += rho_rows(args.rho)
    if args.dynamic:
        lines += dynamic_rows(args.dynamic)
    if args.mujoco:
        lines += mujoco_rows(args.mujoco, args.mujoco_kinematic)
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        atomic_write_text(args.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
