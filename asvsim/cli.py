"""The ``asvsim`` command: ``asvsim trial`` here; ``sweep`` and ``plot`` come from asvsim.experiments.commands.

``asvsim trial`` with no options runs the paper's lake trial on the MuJoCo
boat for 1200 s and writes runs/<UTC timestamp>/. Options override the
``--config`` file's values, which override TrialConfig's defaults; the
resolved configuration is validated as a whole, so a typo names its key.
Exit status: 0 on success, 2 on bad input (nothing that looks complete is written),
1 when the run fails (the simulation diverges: the message says when and what; a file
cannot be written; a bug of ours), 130 when interrupted (Ctrl-C or SIGTERM; the trial's
partial folder is removed). Every failure is one line on stderr; ``--verbose`` adds the
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import traceback
from datetime import UTC, datetime
from pathlib import Path

from tqdm.contrib.logging import logging_redirect_tqdm

from asvsim._version import __version__
from asvsim.core.config import from_mapping, load_toml
from asvsim.core.interrupts import sigterm_interrupts
from asvsim.errors import (ConfigError, ModelError, OutputError, RenderError, RunFolderError,
                           SimulationDiverged, WorldError)
from asvsim.world.catalogue import WORLD_CHOICES

#: Flag -> TrialConfig field, for the options that override the config file.
OVERRIDES = {"world": "world", "planner": "planner", "platform": "platform", "samples": "samples",
             "duration": "duration_s", "seed": "seed", "rho0": "rho0", "capacity": "capacity"}


def _add_trial(subparsers) -> None:
    p = subparsers.add_parser(
        "trial", help="run one closed-loop mapping trial (the paper's Algorithm 2)",
        description="Run one trial and write config.toml, summary.json, metrics.csv, samples.csv, "
                    "model.npz, figures/, report.html and replay.npz into --out. Defaults: the paper's "
                    "lake trial on the MuJoCo boat for 1200 s.")
    _trial_options(p)
    p.add_argument("--record", type=Path, metavar="FILE",
                   help="render the boat in 3D (MuJoCo, offscreen) into FILE.mp4 or FILE.gif; "
                        "changes no output of the trial")
    p.add_argument("--record-every", type=float, default=None, metavar="SECONDS",
                   help="simulated seconds between recorded frames (default 1; played at 20 fps)")
    p.set_defaults(func=_trial, view=False)
    v = subparsers.add_parser(
        "view", help="run a trial on the MuJoCo boat, watched live in MuJoCo's viewer (needs a display)",
        description="As 'asvsim trial', with MuJoCo's interactive viewer on the live simulation, "
                    "paced to real time. Without a display, use 'asvsim trial --record boat.mp4'.")
    _trial_options(v)
    v.set_defaults(func=_trial, view=True, record=None, record_every=None)


def _trial_options(p) -> None:
    """The options shared by ``trial`` and ``view``: the configuration and the output."""
    from asvsim.mission.config import PLANNER_NAMES, PLATFORM_NAMES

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


def _number(value) -> str:
    """``value`` to 4 significant digits; "undefined" for None (summary.json's null)."""
    return "undefined" if value is None else f"{value:.4g}"


def format_summary(summary: dict, out: Path) -> str:
    """The short printed summary of a trial."""
    s = summary
    return "\n".join([
        f"{s['world']} / {s['planner']} / {s['platform']} / seed {s['seed']}",
        f"  samples {s['samples']}  final MSE {_number(s['final_mse'])} m^2  "
        f"NMSE {_number(s['final_nmse'])}",
        (f"  distance {s['distance_m']:.1f} m  sim time {s['sim_time_s']:.1f} s  wall {s['wall_time_s']:.1f} s "
         f"({s['real_time_factor']:.0f}x real time)"),
        f"  re-estimations {s['reestimations']}  re-plans {s['replans']}  BV {s['n_bv']}",
        f"  written to {out}",
    ])


def _trial(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)  # builds the config only: no mujoco import yet
    if args.record is not None or args.view:
        from asvsim.mission.record import check_watchable

        check_watchable(cfg, "--record" if args.record is not None else "view")
    if args.record is not None:
        from asvsim.core.gl import choose_gl_backend

        choose_gl_backend()  # before the first import of mujoco (asvsim.mission.run's)
    from asvsim.mission.record import RECORD_EVERY_S
    from asvsim.mission.run import run_trial

    out = args.out if args.out is not None else default_out_dir()
    every = RECORD_EVERY_S if args.record_every is None else args.record_every
    try:
        with sigterm_interrupts():
            summary = run_trial(cfg, out, progress=not args.quiet, figures=not args.no_figures,
                                record=args.record, record_every_s=every, view=args.view)
    except KeyboardInterrupt:
        print(f"asvsim trial: interrupted; nothing was written to {out}", file=sys.stderr)
        return 130
    print(format_summary(summary, out))
    return 0


def _add_export(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="a finished trial's route for a real boat (QGC .plan, MAVLink WPL, GeoJSON, GPX) "
                       "and its maps as GeoTIFF",
        description="Write the run's planned route (home = the start, geofence = the lake's boundary "
                    "or the world's rectangle) in each --format, and mean.tif / std.tif, into --out "
                    "(default RUN/export).")
    p.add_argument("run", type=Path, metavar="RUN", help="a trial's output folder")
    p.add_argument("--format", action="append", metavar="FMT",
                   help="qgc, mavlink, geojson or gpx; repeat or comma-separate (default all)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--plan", type=int, metavar="K", help="only plan K (0 = the first plan)")
    which.add_argument("--all", action="store_true", help="every plan's waypoints in order (the default)")
    p.add_argument("--out", type=Path, help="output folder (default RUN/export)")
    p.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    from asvsim.mission.export import FORMATS, export_run

    formats = ([f.strip() for value in args.format for f in value.split(",") if f.strip()]
               if args.format else list(FORMATS))
    if not formats:
        raise ConfigError(f"--format {args.format!r}: no format named (choose from {', '.join(FORMATS)})")
    for path in export_run(args.run, formats, plan=args.plan, out=args.out):
        print(path)
    return 0


def _lat_lon(text: str) -> tuple[float, float]:
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON in degrees, got {text!r}") from None
    return lat, lon


def _add_plan(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="the learner and planner on real soundings: the next waypoints for the boat",
        description="Fit the SOGP to the soundings so far (LOO-CV hyperparameters), plan the next "
                    "waypoints from the boat's position inside the boundary, and write route.plan, "
                    "route.geojson, mean.tif, std.tif and map.png into --out.")
    p.add_argument("--soundings", type=Path, required=True, help="CSV of soundings (lat,lon,depth)")
    p.add_argument("--boundary", type=Path, required=True, help="lake boundary: GeoJSON polygon or a .plan geofence")
    p.add_argument("--position", type=_lat_lon, required=True, metavar="LAT,LON", help="the boat's position [deg]")
    p.add_argument("--waypoints", type=int, help="waypoints to plan (default planning.n_waypoints, 10)")
    p.add_argument("--config", type=Path, help="TrialConfig TOML: its gp, planning and site tables are used")
    p.add_argument("--out", type=Path, help="output folder (default runs/plans/<UTC timestamp>)")
    p.set_defaults(func=_plan)


def _plan(args: argparse.Namespace) -> int:
    from asvsim.mission.config import TrialConfig
    from asvsim.mission.offline import plan_offline

    cfg = load_toml(TrialConfig, args.config) if args.config is not None else None
    out = args.out if args.out is not None else default_out_dir(Path("runs") / "plans")
    result = plan_offline(args.soundings, args.boundary, args.position, out, cfg=cfg, n_waypoints=args.waypoints)
    for (lat, lon), (x, y) in zip(result.route_latlon, result.route_xy, strict=True):
        print(f"  {lat:.8f}, {lon:.8f}   ({x:.1f} m E, {y:.1f} m N)")
    for path in result.files:
        print(path)
    return 0


def _add_replay(subparsers) -> None:
    p = subparsers.add_parser(
        "replay", help="animate a finished run folder (no re-simulation)",
        description="Animate the survey of a finished run folder: the track over the predicted map, the "
                    "current plan's waypoints, BV points, the uncertainty map and the NMSE curve.")
    p.add_argument("run", type=Path, help="a finished run folder (written with figures)")
    p.add_argument("--out", type=Path, required=True, help="FILE.mp4 (imageio-ffmpeg) or FILE.gif (Pillow)")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second of the video (default 10)")
    p.add_argument("--every", type=int, default=None,
                   help="samples between frames (default 10; the last sample is always shown)")
    p.set_defaults(func=_replay)


def _replay(args: argparse.Namespace) -> int:
    from asvsim.mission.replay import REPLAY_EVERY, render_replay

    every = REPLAY_EVERY if args.every is None else args.every
    frames = render_replay(args.run, args.out, fps=args.fps, every=every)
    print(f"{frames} frames written to {args.out}")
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
USER_ERRORS = (ConfigError, WorldError, ModelError, OutputError, RunFolderError, RenderError,
               FileExistsError, FileNotFoundError)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (the README's promise for every failure),
    pointing to ``--help`` instead of printing the usage block; subcommands inherit it."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="asvsim", description="Closed-loop bathymetry mapping with a simulated twin-thruster ASV.")
    parser.add_argument("--version", action="version", version=f"asvsim {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="also log routine events (e.g. EKF outlier gating) at INFO level, "
                             "and print the traceback of a failure")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_trial(subparsers)
    _add_export(subparsers)
    _add_plan(subparsers)
    _add_replay(subparsers)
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
    except BaseException as exc:
        status, line = failure(args.command, exc)
        if status is None:
            raise  # SystemExit and the like: not a failure of ours to describe
        if args.verbose:
            traceback.print_exc()
        print(line, file=sys.stderr)
        return status


def failure(command: str, exc: BaseException) -> tuple[int | None, str]:
    """(exit status, the one line on stderr) for an exception that ended ``command``;
    status None for SystemExit / GeneratorExit, which pass through."""
    prefix = f"asvsim {command}"
    if isinstance(exc, USER_ERRORS):
        return 2, f"{prefix}: error: {exc}"
    if isinstance(exc, KeyboardInterrupt):
        return 130, f"{prefix}: interrupted"
    if isinstance(exc, SimulationDiverged):
        return 1, f"{prefix}: the simulation diverged: {exc}"
    if isinstance(exc, OSError):  # e.g. the disk filled up while writing results
        return 1, f"{prefix}: error: {exc}"
    if isinstance(exc, Exception):
        message = str(exc).splitlines()[0] if str(exc) else ""
        return 1, (f"{prefix}: internal error: {type(exc).__name__}: {message} "
                   "(rerun with --verbose for the traceback, and please report it)")
    return None, ""


if __name__ == "__main__":
    sys.exit(main())
