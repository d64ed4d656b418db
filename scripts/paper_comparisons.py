"""The README's table of the paper's comparisons: run the sweeps of experiments/, tabulate.

    python scripts/paper_comparisons.py --run --runs runs/paper --out runs/paper/table.md

runs (or resumes: finished trials are kept) every sweep of ``experiments/paper_*.toml``
into ``runs/paper/<name>/`` and prints the Markdown table; without ``--run`` it only
tabulates the sweep folders already there (a row per sweep found). The figures are
computed by asvsim.experiments.compare; this script only runs the sweeps and lays them out.
See docs/experiments.md for what each sweep is for and what it costs.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from asvsim.core.config import load_toml
from asvsim.experiments.executors import LocalExecutor, default_workers
from asvsim.core.io import atomic_write_text
from asvsim.experiments.sweep import run_sweep
from asvsim.experiments.compare import (final_by, fmt, nmse_at_lawnmower_low_end, ping_errors,
                                  platform_cost,
                                  samples_ratio_vs_lawnmower_high, samples_to_reach_by_planner)
from asvsim.experiments.config import SweepConfig

EXPERIMENTS = Path(__file__).resolve().parent.parent / "experiments"
#: The sweeps the table reads, by the stem of their experiments/ file (run in this order).
ALL_EXPERIMENTS = ("paper_static", "paper_informative_long", "paper_static_variants",
                   "paper_informative_long_variants", "paper_rho0", "paper_dynamic",
                   "paper_mujoco", "paper_mujoco_kinematic", "paper_mujoco_ideal_sounder",
                   "paper_mujoco_ideal_position")

PLANNERS = ("informative", "lawnmower-high", "lawnmower-low", "random")
TARGETS = (0.5, 0.1, 0.05, 0.02)


def _ms(stat: tuple[float, float, int], digits: int = 3) -> str:
    """mean ± s.d. without the count (the table's n column has it)."""
    return fmt(stat, digits).rsplit(" (n=", 1)[0]


def _samples(stat: tuple[float, float, int]) -> str:
    """A sample count's mean ± s.d., rounded to whole samples."""
    mean, sd, n = stat
    if n == 0:
        return "n/a"
    return f"{mean:.0f}" + (f" ± {sd:.0f}" if math.isfinite(sd) else "")


def _n(stats: dict, key: str) -> str:
    """The trial counts behind ``stats[planner][key]`` (one number if all planners agree)."""
    return "/".join(str(c) for c in sorted({v[key][2] for v in stats.values()}))


def _row(number: str, what: str, paper: str, measured: str, n: str) -> str:
    return f"| {number} | {what} | {paper} | {measured} | {n} |"


def static_rows(label: str, sweepdir: Path, long_dir: Path | None) -> list[str]:
    r1 = samples_ratio_vs_lawnmower_high(sweepdir, informative_dir=long_dir)
    r2 = nmse_at_lawnmower_low_end(sweepdir)
    reach = samples_to_reach_by_planner(sweepdir, TARGETS)
    n = str(r1["trials"])

    def reached(planner: str) -> str:
        return " / ".join((_samples(stat) if k else "never") + (f" [{k}/{m}]" if 0 < k < m else "")
                          for stat, k, m in reach[planner].values())

    return [
        _row(f"1 ({label})", "samples informative needs to reach the NMSE at which "
             "lawnmower-high ends its sweep / lawnmower-high's samples", "≈ 1000 / 1700 = 0.59",
             f"**{_ms(r1['ratio'])}** = {_samples(r1['informative_samples'])} / "
             f"{_samples(r1['lh_samples'])} (target NMSE {_ms(r1['lh_final_nmse'])}; reached in "
             f"{r1['reached']}/{r1['trials']} within {_samples(r1['informative_budget'])})", n),
        _row(f"1b ({label})", "samples to reach NMSE " + " / ".join(f"{t:g}" for t in TARGETS),
             "—", "; ".join(f"{p}: {reached(p)}" for p in PLANNERS if p in reach), n),
        _row(f"2 ({label})", f"NMSE where lawnmower-low ends its sweep "
             f"({_samples(r2['samples'])} samples)", "informative lowest; lawnmower-low ≈ 2x",
             "; ".join(f"{p} {_ms(r2[p])}" for p in PLANNERS if p in r2), n),
    ]


def no_reestimation_row(static: Path, rho_dir: Path) -> list[str]:
    """Comparison 1 again with informative trials that never re-estimate (rho0 = 1.0)."""
    r = samples_ratio_vs_lawnmower_high(static, informative_dir=rho_dir, informative_rho0=1.0)
    return [_row("1c (default lake)", "as 1, informative at rho0 = 1.0 (no re-estimation; "
                 "from the rho0 sweep)", "≈ 0.59",
                 f"**{_ms(r['ratio'])}** = {_samples(r['informative_samples'])} / "
                 f"{_samples(r['lh_samples'])} (reached in {r['reached']}/{r['trials']} within "
                 f"{_samples(r['informative_budget'])})", str(r["trials"]))]


def rho_rows(sweepdir: Path) -> list[str]:
    stats = final_by(sweepdir, "rho0", planner="informative", platform="kinematic")
    cells = "; ".join(f"{rho:g}: {_ms(s['final_nmse'])} ({s['reestimations'][0]:.3g})"
                      for rho, s in stats.items())
    return [_row("3", "informative, final NMSE (mean re-estimations) per rho0",
                 "rho0 = 0.6; no sweep", cells, _n(stats, "final_nmse"))]


def dynamic_rows(sweepdir: Path, static: Path | None) -> list[str]:
    stats = final_by(sweepdir, "planner")
    cells = "; ".join(f"{p} {_ms(stats[p]['final_nmse'])}" for p in ("informative", "random")
                      if p in stats)
    if static is not None:  # the same planners on the static lake variants, for the offset
        still = final_by(static, "planner")
        cells += " (static lake variants: " + "; ".join(
            f"{p} {_ms(still[p]['final_nmse'])}" for p in ("informative", "random")
            if p in still) + ")"
    return [_row("4", "dynamic field (new frame every 200 samples), final NMSE after 2000",
                 "informative converges (≈ 0.1 above static); random does not", cells,
                 _n(stats, "final_nmse"))]


def mujoco_rows(sweepdir: Path, kinematic: Path | None, variants: dict[str, Path]) -> list[str]:
    stats = final_by(sweepdir, "planner", metric="final_mse", platform="mujoco")
    cells = "; ".join(f"{p} {_ms(stats[p]['final_mse'])} m² ({_samples(stats[p]['samples'])} "
                      "samples)" for p in ("informative", "random") if p in stats)
    rows = [_row("5a", "mujoco boat, 1200 s, final MSE", "informative 1.40 m² (≈ 1128 samples)",
                 cells, _n(stats, "final_mse"))]
    if kinematic is None:
        return rows
    for label, boat in {"full boat": sweepdir, **variants}.items():
        cost = platform_cost(boat, kinematic)
        cells = "; ".join(f"{p}: {_ms(c['physical'])} vs {_ms(c['kinematic'])} m², ratio "
                          f"{_ms(c['ratio'])}" for p, c in cost.items())
        rows.append(_row(f"5b ({label})", "boat MSE vs kinematic MSE at the boat's sample "
                         "count (same world, seed, planner)", "—", cells,
                         _n(cost, "ratio")))
    for label, boat in {"full boat": sweepdir, **variants}.items():
        err = ping_errors(boat)
        cells = "; ".join(f"{p}: position {_ms(e['position_rms_m'], 2)} m, depth "
                          f"{_ms(e['depth_rms_m'], 2)} m" for p, e in err.items())
        rows.append(_row(f"5c ({label})", "RMS error of the pings the SOGP learns from: EKF "
                         "position vs true; sounding vs true depth under the transducer", "—",
                         cells, _n(err, "position_rms_m")))
    return rows


def run_experiments(runs: Path, workers: int, names: list[str]) -> None:
    """Run (or resume: finished trials are kept) the sweeps of experiments/<name>.toml."""
    for name in names:
        sweep = load_toml(SweepConfig, EXPERIMENTS / f"{name}.toml")
        print(f"== {name}: {sweep.n_trials} trials", file=sys.stderr)
        outcome = run_sweep(sweep, runs / name, LocalExecutor(workers))
        if outcome.failed:
            raise SystemExit(f"{name}: {outcome.failed} trial(s) failed; see {runs / name}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/paper"),
                        help="folder holding one sweep folder per experiments/<name>.toml "
                             "(default runs/paper)")
    parser.add_argument("--run", action="store_true",
                        help="run (or resume) the sweeps first; otherwise only tabulate")
    parser.add_argument("--only", action="append", choices=sorted(ALL_EXPERIMENTS),
                        help="with --run: only these experiments")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--out", type=Path, help="also write the table here (Markdown)")
    args = parser.parse_args(argv)
    if args.run:
        run_experiments(args.runs, args.workers, args.only or list(ALL_EXPERIMENTS))

    def have(name: str) -> Path | None:
        path = args.runs / name
        return path if (path / "results.csv").is_file() else None

    lines = ["| # | comparison | paper | measured here (mean ± s.d. over trials) | n |",
             "|---|---|---|---|---|"]
    if have("paper_static"):
        lines += static_rows("default lake", have("paper_static"), have("paper_informative_long"))
    if have("paper_static") and have("paper_rho0"):
        lines += no_reestimation_row(have("paper_static"), have("paper_rho0"))
    if have("paper_static_variants"):
        lines += static_rows("lake variants", have("paper_static_variants"),
                             have("paper_informative_long_variants"))
    if have("paper_rho0"):
        lines += rho_rows(have("paper_rho0"))
    if have("paper_dynamic"):
        lines += dynamic_rows(have("paper_dynamic"), have("paper_static_variants"))
    if have("paper_mujoco"):
        variants = {label: have(name) for label, name in
                    (("ideal sounder", "paper_mujoco_ideal_sounder"),
                     ("ideal position", "paper_mujoco_ideal_position")) if have(name)}
        lines += mujoco_rows(have("paper_mujoco"), have("paper_mujoco_kinematic"), variants)
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        atomic_write_text(args.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
