"""The ``asvsim sweep`` and ``asvsim plot`` subcommands.

``asvsim.cli`` calls :func:`register` with its subparsers; each subcommand sets
``func(args) -> int`` (the exit status) as its parser default. A failure is one line on
stderr; the exit status is 2 for bad input (nothing ran), 1 when trials failed or the run
could not go on, 130 when interrupted (Ctrl-C or SIGTERM).
"""

from __future__ import annotations

import argparse
import sys
from datetime import datetime, timezone
from pathlib import Path

from asvsim.errors import ConfigError, ExecutorError, SweepError
from asvsim.core.config import check_values, load_toml
from asvsim.core.interrupts import sigterm_interrupts
from asvsim.experiments.executors import check_timeout, default_workers, make_executor
from asvsim.experiments.sweep import (DEFAULT_CONFIG_CLS, DEFAULT_RUNNER, replace_axes,
                                      resolve, run_sweep, sweep_from_dir)
from asvsim.experiments.config import SweepConfig, check_trials, expand


def parse_seeds(text: str) -> list[int]:
    """Seeds from "0-9" (inclusive range), "0,3,5" or a mix ("0-4,10")."""
    seeds = []
    for part in text.split(","):
        part = part.strip()
        lo, dash, hi = part.partition("-")
        try:
            seeds.extend(range(int(lo), int(hi) + 1) if dash else [int(part)])
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"--seeds: {part!r} is not an integer or a range like 0-9") from None
    return seeds


def _listed(values: list[str] | None, kind=str) -> list | None:
    """Repeated and comma-separated flag values, flattened; None if the flag was not given."""
    if not values:
        return None
    try:
        return [kind(v.strip()) for value in values for v in value.split(",") if v.strip()]
    except ValueError as exc:
        raise ConfigError(f"bad flag value: {exc}") from None


def _timeout(text: str) -> float:
    """--connect-timeout's value [s], refused at parse time unless finite and > 0."""
    try:
        return check_timeout(float(text))
    except (ValueError, ExecutorError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number of seconds > 0") from None


def register(subparsers) -> None:
    """Add the ``sweep`` and ``plot`` subcommands to an argparse subparsers object."""
    p = subparsers.add_parser(
        "sweep", help="run worlds x planners x platforms x rho0 x seeds, resumably",
        description="Run the product of worlds, planners, platforms, rho0 values and seeds. "
                    "Flags replace the corresponding lists of --config. Rerunning with the "
                    "same --out skips finished trials and reruns interrupted ones; one sweep "
                    "at a time runs in a folder, and changing its settings needs --force. Trial "
                    "settings not given keep the trial defaults; note that duration_s "
                    "(1200 s) also ends kinematic trials: pass --duration 0 with --samples.")
    p.add_argument("--config", type=Path, help="sweep TOML file (see experiments/)")
    p.add_argument("--out", type=Path,
                   help="sweep directory (default runs/sweep-<UTC timestamp>); if it holds "
                        "a sweep.toml and --config is not given, that sweep is resumed")
    p.add_argument("--world", action="append", help="world(s), repeat or comma-separate")
    p.add_argument("--planner", action="append", help="planner(s)")
    p.add_argument("--platform", action="append", help="platform(s): kinematic, mujoco")
    p.add_argument("--rho0", action="append", help="re-estimation threshold(s) in (0, 1]")
    p.add_argument("--seeds", type=parse_seeds, help="seeds: 0-9, 0,3,5 or a mix")
    p.add_argument("--samples", type=int, help="trial override: samples per trial")
    p.add_argument("--duration", type=float, help="trial override: duration per trial [s]")
    p.add_argument("--capacity", type=int, help="trial override: SOGP capacity (BV count)")
    p.add_argument("--figures", action="store_true", default=None,
                   help="let every trial draw its own figures (slow)")
    p.add_argument("--workers", type=int, default=None,
                   help=f"local worker processes (default {default_workers()})")
    p.add_argument("--scheduler", help="dask.distributed scheduler address (tcp://host:port); "
                                       "workers need the --out directory on a shared disk")
    p.add_argument("--connect-timeout", type=_timeout, default=10.0, metavar="SECONDS",
                   help="how long to try reaching --scheduler (default 10)")
    p.add_argument("--force", action="store_true",
                   help="run other settings than the --out folder's sweep.toml (its finished "
                        "trials stay in results.csv)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    q = subparsers.add_parser(
        "plot", help="figures of a sweep: error curves per planner, rho0 sweep, maps",
        description="Draw PNG figures of a sweep directory: mean and spread of MSE and NMSE "
                    "vs samples per planner, final NMSE vs rho0, and maps of chosen trials.")
    q.add_argument("sweepdir", type=Path, help="a directory written by `asvsim sweep`")
    q.add_argument("--maps", nargs="*", default=[], metavar="TRIAL_ID",
                   help="trial folders to draw maps of (truth, mean, variance, path)")
    q.add_argument("--pool-worlds", action="store_true",
                   help="pool the worlds (e.g. lake:0..lake:9) as repetitions in each figure")
    q.add_argument("--out", type=Path, help="figure directory (default SWEEPDIR/figures)")
    q.set_defaults(func=cmd_plot)


def _error(command: str, exc: Exception) -> int:
    print(f"asvsim {command}: error: {exc}", file=sys.stderr)
    return 2


def build_sweep(args: argparse.Namespace, config_cls: type | None = None
                ) -> tuple[SweepConfig, Path, str | None]:
    """The sweep configuration and directory that the flags ask for, and what to name in an
    error of the whole sweep: the sweep file it was read from (None: none was), marked when
    flags changed it. With ``config_cls``, the file's ``[trial]`` values are checked as its
    fields before the flags replace any (check_values), so a wrong one names the file."""
    out = args.out
    if args.config is not None:
        source, read = args.config, load_toml(SweepConfig, args.config)
    elif out is not None and (out / "sweep.toml").is_file():
        source, read = out / "sweep.toml", sweep_from_dir(out)
    else:
        source, read = None, SweepConfig()
    if source is not None and config_cls is not None:
        _named(str(source), check_values, config_cls, read.trial, "trial")
    if out is None:
        out = Path("runs") / datetime.now(timezone.utc).strftime("sweep-%Y%m%dT%H%M%SZ")
    overrides = {k: v for k, v in (("samples", args.samples), ("duration_s", args.duration),
                                   ("capacity", args.capacity)) if v is not None}
    try:
        sweep = replace_axes(read, worlds=_listed(args.world), planners=_listed(args.planner),
                             platforms=_listed(args.platform), rho0=_listed(args.rho0, float),
                             seeds=args.seeds, figures=args.figures, trial=overrides)
    except ConfigError as exc:
        raise ConfigError(f"flags: {exc}") from None
    if source is not None and sweep != read:
        source = f"{source} (with the command-line flags)"
    return sweep, out, None if source is None else str(source)


def _named(source: str | None, check, *items):
    """``check(*items)``, a ConfigError prefixed with ``source`` (the sweep file) if there is one."""
    try:
        return check(*items)
    except ConfigError as exc:
        if source is None:
            raise
        raise ConfigError(f"{source}: {exc}") from None


def cmd_sweep(args: argparse.Namespace, *, runner: str = DEFAULT_RUNNER,
              config_cls: type | str = DEFAULT_CONFIG_CLS, trial_check=check_trials) -> int:
    """``asvsim sweep``: validate everything, connect the executor, then run the trials
    (``runner`` on ``config_cls``, trials checked by ``trial_check``: see
    :func:`~asvsim.experiments.sweep.run_sweep`)."""
    try:
        with sigterm_interrupts():
            return _sweep(args, runner, config_cls, trial_check)
    except KeyboardInterrupt:
        print("asvsim sweep: interrupted; results.csv is up to date, rerun with the same "
              "--out to resume", file=sys.stderr)
        return 130


def _sweep(args: argparse.Namespace, runner: str, config_cls, trial_check) -> int:
    try:
        if isinstance(config_cls, str):
            config_cls = resolve(config_cls)
        sweep, out, source = build_sweep(args, config_cls)
        specs = _named(source, expand, sweep, config_cls)
        n = len(specs)
        for warning in (_named(source, trial_check, specs) if trial_check is not None else ()) or ():
            print(f"asvsim sweep: warning: {warning}", file=sys.stderr)
        executor = make_executor(args.workers, args.scheduler, args.connect_timeout)
    except (ConfigError, ExecutorError, SweepError) as exc:
        return _error("sweep", exc)
    print(f"sweep: {n} trials into {out} on {executor.description}", flush=True)
    try:
        # The trials are checked already (above).
        outcome = run_sweep(sweep, out, executor, runner=runner, config_cls=config_cls,
                            progress=not args.no_progress, force=args.force, trial_check=None)
    except (ConfigError, SweepError) as exc:
        return _error("sweep", exc)
    except OSError as exc:  # e.g. the disk filled up while writing results.csv
        print(f"asvsim sweep: error: {exc}", file=sys.stderr)
        return 1
    finally:
        executor.close()
    kept = f"; {outcome.kept} finished trials of other settings kept" if outcome.kept else ""
    print(f"sweep: {outcome.ran} ran, {outcome.reused} already finished, "
          f"{outcome.failed} failed{kept}; results in {out / 'results.csv'}")
    return 1 if outcome.failed else 0


def cmd_plot(args: argparse.Namespace) -> int:
    """``asvsim plot``: write the sweep's figures and list them."""
    from asvsim.experiments.plots import plot_sweep

    try:
        paths = plot_sweep(args.sweepdir, args.out, maps=args.maps, pool_worlds=args.pool_worlds)
    except (SweepError, ConfigError, FileNotFoundError, ValueError) as exc:
        return _error("plot", exc)
    for path in paths:
        print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m asvsim.experiments.commands sweep ...``) until ``asvsim.cli`` calls
    :func:`register`."""
    parser = argparse.ArgumentParser(prog="asvsim")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
