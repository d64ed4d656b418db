"""Run a sweep: every trial of a :class:`~asvsim.experiments.config.SweepConfig`, resumably.

Layout of a sweep directory::

    SWEEPDIR/sweep.toml          the resolved sweep configuration
    SWEEPDIR/results.csv         one row per trial (rewritten atomically after each trial)
    SWEEPDIR/sweep.lock          while a sweep runs: its host, pid and start time
    SWEEPDIR/<trial_id>/         one trial's folder, as ``asvsim trial`` writes it

A trial counts as finished when its folder holds a complete ``summary.json``
(the trial writes it atomically, after its metrics) and a ``metrics.csv``; a
finished trial is never rerun. Any other trial folder is the remains of an
interrupted or failed run and is deleted and rerun from scratch; the hidden
``.<trial>.partial-*`` folder a killed trial was being assembled in is deleted only once
the process named in it is gone (:mod:`asvsim.core.lock`). A finished
trial whose ``config.toml`` differs from what the sweep now asks for, or whose
summary's ``code_fingerprint`` (:mod:`asvsim.core.fingerprint`) is not the running code's, is
an error, not a silent rerun or reuse: its results would otherwise be lost or mixed with
those of another code version.

One sweep at a time: ``sweep.lock`` (:class:`~asvsim.core.lock.FolderLock`) refuses a second
one into the same folder, naming the holder. A sweep whose settings differ from the folder's
``sweep.toml`` is refused unless ``force``; either way results.csv keeps a row for every
finished trial folder, those of trials the sweep no longer asks for included. results.csv is
rewritten from the folders after every finished trial and when the sweep ends, interrupted or
not, so it never reports a finished trial as pending (except for the trials finishing in the
instant a SIGKILL lands, which the next run reports).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import logging
import math
import shutil
import tomllib
import traceback
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

from tqdm import tqdm

from asvsim.errors import ConfigError, SweepError
from asvsim.core.config import dumps_toml, load_toml, to_mapping
from asvsim.core.fingerprint import code_fingerprint
from asvsim.core.io import atomic_write_csv, atomic_write_text
from asvsim.core.lock import FolderLock, remove_abandoned
from asvsim.experiments.config import SWEPT_KEYS, SweepConfig, TrialSpec, check_trials, expand

log = logging.getLogger(__name__)

DEFAULT_RUNNER = "asvsim.mission.run:run_trial"
DEFAULT_CONFIG_CLS = "asvsim.mission.config:TrialConfig"

#: Summary keys a finished trial's summary.json must hold.
REQUIRED_SUMMARY_KEYS = ("samples", "final_mse", "final_nmse")

#: The files only the sweep holding the lock writes, in the sweep directory.
SWEEP_FILES = ("sweep.toml", "results.csv", "sweep.lock")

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


def _first_difference(a: dict, b: dict, prefix: str = "") -> tuple[str, Any, Any] | None:
    """The first dotted key (depth first, sorted) at which two nested mappings differ, with
    its value in each (None where missing)."""
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            found = _first_difference(x, y, f"{prefix}{key}.")
            if found:
                return found
        elif x != y:
            return f"{prefix}{key}", x, y
    return None


def check_finished_config(spec: TrialSpec, folder: Path) -> None:
    """Raise SweepError if a finished trial in ``folder`` was run with another configuration."""
    try:
        found = load_toml(type(spec.config), folder / "config.toml")
    except ConfigError as exc:
        raise SweepError(f"{folder}: finished trial with an unreadable config.toml ({exc}); "
                         "delete the folder or use another output directory") from None
    diff = _first_difference(to_mapping(spec.config), to_mapping(found))
    if diff is not None:
        key, expected, got = diff
        raise SweepError(f"{folder}: finished trial ran with a different configuration "
                         f"({key}: expected {expected!r}, found {got!r}); delete the folder "
                         "or use another output directory")


def check_same_sweep(out_dir: Path, sweep: SweepConfig, force: bool) -> None:
    """Raise SweepError if ``out_dir`` holds a sweep.toml with other settings than ``sweep``,
    unless ``force`` (finished trials are kept either way: :func:`finished_elsewhere`)."""
    path = out_dir / "sweep.toml"
    if force or not path.is_file():
        return
    try:
        stored = load_toml(SweepConfig, path)
    except ConfigError as exc:
        raise SweepError(f"{path}: unreadable ({exc}); pass --force to replace it") from None
    diff = _first_difference(to_mapping(stored), to_mapping(sweep))
    if diff is not None:
        key, had, asked = diff
        raise SweepError(f"{out_dir}: holds a sweep with {key} = {had!r}, not {asked!r}; "
                         "resume it unchanged, or pass --force to change it (finished trials "
                         "are kept in results.csv)")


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
    A trial found finished (by another run, in the meantime) is reported, never redone.
    """
    folder = Path(task.folder)
    summary = read_summary(folder)
    if summary is not None:
        return task.trial_id, summary, ""
    if folder.exists():
        shutil.rmtree(folder)
    remove_abandoned(folder.parent, folder.name)  # what killed runs of this trial left
    try:
        runner: Callable = resolve(task.runner)
        summary = runner(task.config, folder, progress=False, figures=task.figures)
    except Exception as exc:  # one broken trial must not lose the others' results
        # A runner that failed while renaming leaves its partial folder: this process's own.
        remove_abandoned(folder.parent, folder.name, ours_too=True)
        finished = read_summary(folder)
        if finished is not None:  # another run put its finished folder in place first
            return task.trial_id, finished, ""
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


def finished_elsewhere(out_dir: Path, specs: list[TrialSpec]) -> list[dict]:
    """results.csv rows of the finished trial folders in ``out_dir`` that are not among
    ``specs`` (trials of the folder's earlier settings), sorted by name, so that changing a
    sweep never drops a finished result. Their code fingerprint is checked as for the others."""
    ids = {spec.trial_id for spec in specs}
    rows = []
    for folder in sorted(out_dir.iterdir()):
        # Hidden ones are partial folders: a killed trial's may hold every file already.
        hidden = folder.name.startswith(".")
        summary = None if hidden or folder.name in ids else read_summary(folder)
        if summary is None:
            continue
        check_finished_code(folder, summary)
        try:
            config = tomllib.loads((folder / "config.toml").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            config = {}
        axes = {key: config.get(key, summary.get(key, "")) for key in SWEPT_KEYS}
        spec = TrialSpec(folder.name, axes["world"], axes["planner"], axes["platform"],
                         axes["rho0"], axes["seed"], None)
        rows.append(result_row(spec, "done", summary))
    return rows


def _tidy(out_dir: Path) -> list[Path]:
    """Delete what killed sweeps left in ``out_dir``: the temporary files of the sweep's own
    files (only the lock holder writes those) and the partial trial folders whose owner is
    gone. Returns the partial folders left alone (owner alive, elsewhere or not recorded)."""
    for name in SWEEP_FILES:
        for tmp in out_dir.glob(f".{name}.*.tmp"):  # asvsim.core.io's temporary names
            tmp.unlink(missing_ok=True)
    return remove_abandoned(out_dir)


@contextmanager
def sweep_dir(out_dir: Path) -> Iterator[Path]:
    """``out_dir``, made if needed, held under its sweep.lock while the block runs, and tidied
    (:func:`_tidy`) on entry and on exit. SweepError if another sweep holds it or it cannot be
    written."""
    if out_dir.exists() and not out_dir.is_dir():
        raise SweepError(f"{out_dir}: exists and is not a directory")
    lock = FolderLock(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        holder = lock.acquire()
    except OSError as exc:
        raise SweepError(f"{out_dir}: cannot write the sweep folder "
                         f"({exc.strerror or exc})") from None
    if holder is not None:
        raise SweepError(f"{out_dir}: another sweep holds this folder ({holder}); wait for it "
                         f"to end, or delete {lock.path} if it ended on another host")
    try:
        _tidy(out_dir)
        yield out_dir
    finally:
        try:
            left = _tidy(out_dir)  # also after an interrupt: the killed workers' partials
            if left:
                log.warning("%s: left %d partial trial folder(s) alone, their owner being "
                            "alive, on another host or not recorded: %s", out_dir, len(left),
                            ", ".join(p.name for p in left))
        finally:
            lock.release()


@dataclass
class SweepOutcome:
    """What a sweep did: every row of results.csv, and how many trials ran, were reused,
    failed, and how many finished trials outside the sweep's product were kept."""

    rows: list[dict]
    ran: int
    reused: int
    failed: int
    kept: int = 0


def run_sweep(sweep: SweepConfig, out_dir: str | Path, executor, *,
              runner: str = DEFAULT_RUNNER, config_cls: type | str = DEFAULT_CONFIG_CLS,
              progress: bool = True, force: bool = False,
              trial_check: Callable[[list[TrialSpec]], Any] | None = check_trials
              ) -> SweepOutcome:
    """Run every unfinished trial of ``sweep`` under ``out_dir`` on ``executor``.

    Configuration errors (unloadable worlds and trials that cannot work included:
    ``trial_check`` of the trials, by default :func:`~asvsim.experiments.config.check_trials`,
    whose warnings are logged; None for a runner that loads no world)
    raise before any folder is made; a folder another sweep holds, settings other than the
    folder's sweep.toml (unless ``force``), and finished trials of a different configuration
    or code version raise SweepError before any trial starts. On an interrupt
    (KeyboardInterrupt) the running trials are stopped and results.csv is brought up to date
    before it propagates. Returns the outcome; results.csv beside the trial folders holds the
    same rows.
    """
    if isinstance(config_cls, str):
        config_cls = resolve(config_cls)
    specs = expand(sweep, config_cls)
    if trial_check is not None:
        for warning in trial_check(specs) or ():
            log.warning("%s", warning)
    with sweep_dir(Path(out_dir)) as out:
        check_same_sweep(out, sweep, force)
        rows, tasks = [], []
        for spec in specs:
            folder = out / spec.trial_id
            summary = read_summary(folder)
            if summary is not None:
                check_finished_config(spec, folder)
                check_finished_code(folder, summary)
                rows.append(result_row(spec, "done", summary))
            else:
                rows.append(result_row(spec, "pending"))
                tasks.append(TrialTask(spec.trial_id, str(folder), spec.config, sweep.figures,
                                       runner))
        kept = finished_elsewhere(out, specs)
        atomic_write_text(out / "sweep.toml", dumps_toml(to_mapping(sweep)))
        results_path = out / "results.csv"
        write_results(results_path, rows + kept)
        failed = _run_tasks(executor, tasks, specs, rows, kept, results_path, progress)
    return SweepOutcome(rows + kept, ran=len(tasks), reused=len(specs) - len(tasks),
                        failed=failed, kept=len(kept))


def _run_tasks(executor, tasks: list[TrialTask], specs: list[TrialSpec], rows: list[dict],
               kept: list[dict], results_path: Path, progress: bool) -> int:
    """Run ``tasks``, updating ``rows`` and results.csv as each ends; returns how many failed.

    However the loop ends, the executor is closed first (no trial finishes after), then every
    pending row whose folder is finished becomes done and results.csv is written once more.
    """
    index = {spec.trial_id: i for i, spec in enumerate(specs)}
    failed = 0
    bar = tqdm(total=len(specs), initial=len(specs) - len(tasks), unit="trial", desc="sweep",
               disable=not progress, dynamic_ncols=True)
    results = executor.map_unordered(run_task, tasks, crashed_task)
    try:
        for tid, summary, error in results:
            i = index[tid]
            if error:
                failed += 1
                rows[i] = result_row(specs[i], "failed", None, error)
                bar.write(f"trial {tid} failed: {error}")
            else:
                rows[i] = result_row(specs[i], "done", summary)
            write_results(results_path, rows + kept)
            bar.set_postfix_str(f"failed={failed}" if failed else tid, refresh=False)
            bar.update(1)
    finally:
        results.close()  # stops the executor's running trials (interrupt, error)
        bar.close()
        for i, row in enumerate(rows):
            if row["status"] == "pending":
                summary = read_summary(results_path.parent / row["trial_id"])
                if summary is not None:
                    rows[i] = result_row(specs[i], "done", summary)
        write_results(results_path, rows + kept)
    return failed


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

