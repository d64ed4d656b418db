"""The ``asvsim`` command: ``asvsim trial`` here; ``sweep`` and ``plot`` come from asvsim.experiments.commands.

``asvsim trial`` with no options runs the paper's lake trial on the MuJoCo
boat for 1200 s and writes runs/<UTC timestamp>/. Options override the
``--config`` file's values, which override TrialConfig's defaults; the
resolved configuration is validated as a whole, so a typo names its key.
Exit status: 0 on success, 2 on bad input (nothing that looks complete is written),
1 when the simulation diverges (the message says when and what).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from datetime import UTC, datetime
from pathlib import Path

from tqdm.contrib.logging import logging_redirect_tqdm

from asvsim._version import __version__
from asvsim.core.config import from_mapping, load_toml
from asvsim.errors import ConfigError, ModelError, SimulationDiverged, WorldError
from asvsim.world.catalogue import WORLD_CHOICES

#: Flag -> TrialConfig field, for the options that override the config file.
OVERRIDES = {"world": "world", "planner": "planner", "platform": "platform", "samples": "samples",
             "duration": "duration_s", "seed": "seed", "rho0": "rho0", "capacity": "capacity"}


def _add_trial(subparsers) -> None:
    from asvsim.mission.config import PLANNER_NAMES, PLATFORM_NAMES

    p = subparsers.add_parser(
        "trial", help="run one closed-loop mapping trial (the paper's Algorithm 2)",
        description="Run one trial and write config.toml, summary.json, metrics.csv, samples.csv, "
                    "model.npz and figures/ into --out. Defaults: the paper's lake trial on the "
                    "MuJoCo boat for 1200 s.")
    p.add_argument("--config", type=Path, help="TrialConfig TOML file; the options below override it")
    p.add_argument("--world", help=f"world: {' | '.join(WORLD_CHOICES)} (default lake)")
    p.add_argument("--planner", choices=PLANNER_NAMES, help="planner (default informative)")
    p.add_argument("--platform", choices=PLATFORM_NAMES, help="platform (default mujoco)")
    p.add_argument("--samples", type=int,
                   help="stop after N samples; with no duration given (here or in --config) "
                        "there is no time limit")
    p.add_argument("--duration", type=float, metavar="SECONDS",
                   help="stop after this much simulated time (default 1200 without --samples, "
                        "none with it; 0 = no limit)")
    p.add_argument("--seed", type=int, help="trial seed (default 0)")
    p.add_argument("--rho0", type=float, help="re-estimation threshold in (0, 1] (default 0.6)")
    p.add_argument("--capacity", type=int, help="SOGP basis-vector capacity (default 100)")
    p.add_argument("--out", type=Path, help="output directory (default runs/<UTC timestamp>)")
    p.add_argument("--no-figures", action="store_true", help="skip figures/")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_trial)


def resolve_config(args: argparse.Namespace):
    """The TrialConfig of ``--config`` with the command-line overrides applied and validated."""
    from asvsim.mission.config import TrialConfig

    overrides = {key: getattr(args, flag) for flag, key in OVERRIDES.items()
                 if getattr(args, flag) is not None}
    if args.config is not None:
        return load_toml(TrialConfig, args.config, overrides)
    return from_mapping(TrialConfig, overrides)


def default_out_dir(root: Path = Path("runs")) -> Path:
    """runs/<UTC timestamp>, with a -N suffix if that exists already."""
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%SZ")
    out, n = root / stamp, 1
    while out.exists():
        out, n = root / f"{stamp}-{n}", n + 1
    return out


def format_summary(summary: dict, out: Path) -> str:
    """The short printed summary of a trial."""
    s = summary
    return "\n".join([
        f"{s['world']} / {s['planner']} / {s['platform']} / seed {s['seed']}",
        f"  samples {s['samples']}  final MSE {s['final_mse']:.4g} m^2  NMSE {s['final_nmse']:.4g}",
        (f"  distance {s['distance_m']:.1f} m  sim time {s['sim_time_s']:.1f} s  wall {s['wall_time_s']:.1f} s "
         f"({s['real_time_factor']:.0f}x real time)"),
        f"  re-estimations {s['reestimations']}  re-plans {s['replans']}  BV {s['n_bv']}",
        f"  written to {out}",
    ])


def _trial(args: argparse.Namespace) -> int:
    from asvsim.mission.run import run_trial

    cfg = resolve_config(args)
    out = args.out if args.out is not None else default_out_dir()
    summary = run_trial(cfg, out, progress=not args.quiet, figures=not args.no_figures)
    print(format_summary(summary, out))
    return 0


def _add_identify(subparsers) -> None:
    p = subparsers.add_parser(
        "identify", help="fit the controllers' 3-DOF model to manoeuvres of the 6-DOF boat",
        description="Run the training manoeuvres on the boat, fit the 3-DOF manoeuvring model with "
                    "sway-yaw coupling by least squares, check it on a held-out zig-zag, and print "
                    "(or write) a controller TOML with its [model] table.")
    p.add_argument("--model", default="asv", help="asv, otter or an MJCF file (default asv)")
    p.add_argument("--out", default=None, help="write the TOML here (atomically) as well as printing it")
    p.set_defaults(func=_identify)


def _identify(args: argparse.Namespace) -> int:
    from asvsim.platforms.identification import run_command
    print(run_command(args.model, args.out), end="")
    return 0


def _register_optional(subparsers) -> None:
    """Subcommands of other modules: asvsim.experiments.commands registers ``sweep`` and ``plot`` when present."""
    try:
        module = importlib.import_module("asvsim.experiments.commands")
    except ModuleNotFoundError as exc:
        if exc.name != "asvsim.experiments.commands":
            raise
        return
    module.register(subparsers)


#: Errors that mean the user's input is wrong (exit status 2, a one-line message).
#: Anything else is a bug of ours and keeps its traceback.
USER_ERRORS = (ConfigError, WorldError, ModelError, FileExistsError, FileNotFoundError)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="asvsim", description="Closed-loop bathymetry mapping with a simulated twin-thruster ASV.")
    parser.add_argument("--version", action="version", version=f"asvsim {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="also log routine events (e.g. EKF outlier gating) at INFO level")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_trial(subparsers)
    _add_identify(subparsers)
    _register_optional(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        # Log lines go above the progress bar instead of breaking it.
        with logging_redirect_tqdm():
            return int(args.func(args))
    except USER_ERRORS as exc:
        print(f"asvsim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"asvsim {args.command}: the simulation diverged: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
