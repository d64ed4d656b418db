"""Run a sweep: every trial of a :class:`~asvsim.experiments.config.SweepConfig`, resumably.

Layout of a sweep directory::

    SWEEPDIR/sweep.toml          the resolved sweep configuration
    SWEEPDIR/results.csv         one row per trial (rewritten atomically after each trial)
    SWEEPDIR/<trial_id>/         one trial's folder, as ``asvsim trial`` writes it

A trial counts as finished when its folder holds a complete ``summary.json``
(the trial writes it atomically, after its metrics) and a ``metrics.csv``; a
finished trial is not rerun. Any other trial folder is the remains of an
interrupted or failed run and is deleted (with the hidden ``.<trial>.partial-*`` folder a
killed trial was being assembled in) and rerun from scratch. A finished
trial whose ``config.toml`` differs from what the sweep now asks for, or whose
summary's ``code_fingerprint`` (:mod:`asvsim.core.fingerprint`) is not the running code's, is
an error, not a silent rerun or reuse: its results would otherwise be lost or mixed with
those of another code version.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import shutil
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from tqdm import tqdm

from asvsim.errors import SweepError
from asvsim.errors import ConfigError
from asvsim.core.config import dumps_toml, load_toml, to_mapping
from asvsim.core.fingerprint import code_fingerprint
from asvsim.core.io import atomic_write_csv, atomic_write_text
from asvsim.experiments.config import SweepConfig, TrialSpec, check_worlds, expand

DEFAULT_RUNNER = "asvsim.mission.run:run_trial"
DEFAULT_CONFIG_CLS = "asvsim.mission.config:TrialConfig"

#: Summary keys a finished trial's summary.json must hold.
REQUIRED_SUMMARY_KEYS = ("samples", "final_mse", "final_nmse")

#: results.csv columns. The trials' wall time is left out (it is in each summary.json) so that
#: the same sweep gives the same results.csv on any machine.
RESULT_COLUMNS = ("trial_id", "world", "planner", "platform", "rho0", "seed", "status",
                  "samples", "final_mse", "final_nmse", "distance_m", "sim_time_s",
                  "reestimations", "error")


def resolve(name: str) -> Any:
    """The object named ``"package.module:attribute"``."""
    module, sep, attr = name.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"expected 'module:attribute', got {name!r}")
    return getattr(importlib.import_module(module), attr)


@dataclass(frozen=True)
class TrialTask:
    """The picklable unit of work an executor runs: one trial into one folder."""

    trial_id: str
    folder: str
    config: Any
    figures: bool
    runner: str


def read_summary(folder: Path) -> dict | None:
    """The trial's summary if the folder holds a finished trial, else None."""
    path = folder / "summary.json"
    if not path.is_file() or not (folder / "metrics.csv").is_file():
        return None
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or any(k not in summary for k in REQUIRED_SUMMARY_KEYS):
        return None
    return summary


def _first_difference(a: dict, b: dict, prefix: str = "") -> str | None:
    """The first dotted key (depth first, sorted) at which two nested mappings differ."""
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            found = _first_difference(x, y, f"{prefix}{key}.")
            if found:
                return found
        elif x != y:
            return f"{prefix}{key}: expected {x!r}, found {y!r}"
    return None


def _config_difference(expected: Any, found: Any) -> str | None:
    """The first field (dotted) in which two trial configurations differ, or None."""
    return _first_difference(to_mapping(expected), to_mapping(found))


def check_finished_config(spec: TrialSpec, folder: Path) -> None:
    """Raise SweepError if a finished trial in ``folder`` was run with another configuration."""
    try:
        found = load_toml(type(spec.config), folder / "config.toml")
    except ConfigError as exc:
        raise SweepError(f"{folder}: finished trial with an unreadable config.toml ({exc}); "
                         "delete the folder or use another output directory") from None
    diff = _config_difference(spec.config, found)
    if diff is not None:
        raise SweepError(f"{folder}: finished trial ran with a different configuration "
                         f"({diff}); delete the folder or use another output directory")


def check_finished_code(folder: Path, summary: dict) -> None:
    """Raise SweepError if the finished trial in ``folder`` ran on other code than this one."""
    found = summary.get("code_fingerprint")
    if found != code_fingerprint():
        what = f"code fingerprint {found[:12]}" if isinstance(found, str) else "no code fingerprint"
        raise SweepError(f"{folder}: finished trial ran on other code ({what}, running "
                         f"{code_fingerprint()[:12]}); start a fresh sweep with another --out, "
                         "or delete the trial folders to rerun")


def _number(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def result_row(spec: TrialSpec, status: str, summary: dict | None = None,
               error: str = "") -> dict:
    """One results.csv row for ``spec`` from its summary (NaN where the summary lacks a figure)."""
    summary = summary or {}
    reest = summary.get("reestimations", math.nan)
    return {
        "trial_id": spec.trial_id, "world": spec.world, "planner": spec.planner,
        "platform": spec.platform, "rho0": spec.rho0, "seed": spec.seed, "status": status,
        "samples": summary.get("samples", ""),
        "final_mse": _number(summary.get("final_mse")),
        "final_nmse": _number(summary.get("final_nmse")),
        "distance_m": _number(summary.get("distance_m")),
        "sim_time_s": _number(summary.get("sim_time_s")),
        # A trial may report its re-estimation events as a list or as a count.
        "reestimations": len(reest) if isinstance(reest, (list, tuple)) else _number(reest),
        "error": error,
    }


def run_task(task: TrialTask) -> tuple[str, dict | None, str]:
    """Run one trial from scratch; returns (trial_id, summary or None, error text).

    A failing trial does not stop the sweep: its error goes into the folder's
    ``error.txt`` (and results.csv), and the folder, lacking a summary, is rerun next time.
    """
    folder = Path(task.folder)
    if folder.exists():
        shutil.rmtree(folder)
    # A killed trial also leaves the hidden sibling it was being assembled in
    # (asvsim.mission.trial.RunFolder: ".<name>.partial-*"); it is garbage now.
    for partial in folder.parent.glob(f".{folder.name}.partial-*"):
        shutil.rmtree(partial, ignore_errors=True)
    try:
        runner: Callable = resolve(task.runner)
        summary = runner(task.config, folder, progress=False, figures=task.figures)
    except Exception as exc:  # one broken trial must not lose the others' results
        atomic_write_text(folder / "error.txt", traceback.format_exc())
        return task.trial_id, None, f"{type(exc).__name__}: {exc}"
    return task.trial_id, read_summary(folder) or summary, ""


def crashed_task(task: TrialTask, message: str) -> tuple[str, None, str]:
    """run_task's result for a trial whose worker process died: recorded as failed."""
    atomic_write_text(Path(task.folder) / "error.txt", message + "\n")
    return task.trial_id, None, message


def write_results(path: Path, rows: list[dict]) -> None:
    """results.csv, atomically, rows in the sweep's fixed order."""
    atomic_write_csv(path, RESULT_COLUMNS, ([r[c] for c in RESULT_COLUMNS] for r in rows))


@dataclass
class SweepOutcome:
    """What a sweep did: every trial's row, and how many ran, were reused, failed."""

    rows: list[dict]
    ran: int
    reused: int
    failed: int


def run_sweep(sweep: SweepConfig, out_dir: str | Path, executor, *,
              runner: str = DEFAULT_RUNNER, config_cls: type | str = DEFAULT_CONFIG_CLS,
              progress: bool = True) -> SweepOutcome:
    """Run every unfinished trial of ``sweep`` under ``out_dir`` on ``executor``.

    Configuration errors (unloadable worlds included) raise before any folder is made;
    folders of a different configuration or code version before any trial starts. Returns
    the outcome; results.csv beside the trial folders holds the same rows.
    """
    if isinstance(config_cls, str):
        config_cls = resolve(config_cls)
    specs = expand(sweep, config_cls)
    check_worlds(sweep.worlds)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows, tasks = [], []
    for spec in specs:
        folder = out_dir / spec.trial_id
        summary = read_summary(folder)
        if summary is not None:
            check_finished_config(spec, folder)
            check_finished_code(folder, summary)
            rows.append(result_row(spec, "done", summary))
        else:
            rows.append(result_row(spec, "pending"))
            tasks.append(TrialTask(spec.trial_id, str(folder), spec.config, sweep.figures, runner))
    atomic_write_text(out_dir / "sweep.toml", dumps_toml(to_mapping(sweep)))
    results_path = out_dir / "results.csv"
    write_results(results_path, rows)

    index = {spec.trial_id: i for i, spec in enumerate(specs)}
    reused, failed = len(specs) - len(tasks), 0
    bar = tqdm(total=len(specs), initial=reused, unit="trial", desc="sweep",
               disable=not progress, dynamic_ncols=True)
    try:
        for tid, summary, error in executor.map_unordered(run_task, tasks, crashed_task):
            i = index[tid]
            if error:
                failed += 1
                rows[i] = result_row(specs[i], "failed", None, error)
                bar.write(f"trial {tid} failed: {error}")
            else:
                rows[i] = result_row(specs[i], "done", summary)
            write_results(results_path, rows)
            bar.set_postfix_str(f"failed={failed}" if failed else tid, refresh=False)
            bar.update(1)
    finally:
        bar.close()
    return SweepOutcome(rows, ran=len(tasks), reused=reused, failed=failed)


def sweep_from_dir(out_dir: str | Path) -> SweepConfig:
    """The sweep configuration stored in a sweep directory (to resume or plot it)."""
    path = Path(out_dir) / "sweep.toml"
    if not path.is_file():
        raise SweepError(f"{out_dir}: not a sweep directory (no sweep.toml)")
    return load_toml(SweepConfig, path)


def replace_axes(sweep: SweepConfig, **axes: Any) -> SweepConfig:
    """``sweep`` with the given axes (or ``trial`` overrides merged in) replaced; None keeps one."""
    changes = {k: tuple(v) if isinstance(v, list) else v for k, v in axes.items()
               if v is not None and k != "trial"}
    if axes.get("trial"):
        changes["trial"] = {**sweep.trial, **axes["trial"]}
    return dataclasses.replace(sweep, **changes)

