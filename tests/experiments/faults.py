"""Helpers of the sweep fault tests; the sweep processes those tests start import this module
too (their workers run :func:`logged_trial`), so it imports no pytest.

- :func:`logged_trial` is a fake trial with run_trial's contract that takes ``samples``
  milliseconds (sleeping, so it costs no CPU), is assembled in an owner-marked partial folder
  and renamed into place as ``RunFolder`` does, and logs each run to ``$ASVSIM_TEST_LOG``:
  ``start RUN TRIAL TOKEN`` when it starts and ``done RUN TRIAL TOKEN`` just before the
  rename that completes it (RUN = ``$ASVSIM_TEST_RUN``; TOKEN is new per run and also goes
  into summary.json, so a finished folder names the run that finished it).
- :func:`main` is ``asvsim sweep`` (the command's own code: exit codes, signals) running
  those trials; :func:`sweep_command` is the command line that starts it.
- :func:`marked_processes` finds the processes such a sweep started, dead parent or not.
"""

from __future__ import annotations

import argparse
import os
import secrets
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from asvsim.core.config import dumps_toml, to_mapping
from asvsim.core.fingerprint import code_fingerprint
from asvsim.core.io import atomic_write_csv, atomic_write_json, atomic_write_text
from asvsim.core.lock import Owner, make_partial, partial_prefix, process_start

RUNNER = "tests.experiments.faults:logged_trial"
REPO = Path(__file__).resolve().parents[2]
MARK = "ASVSIM_TEST_MARK"  # environment variable every process of a test's sweep inherits


@dataclass(frozen=True)
class LoggedTrialConfig:
    """The fields a sweep sets, and the trial's duration in milliseconds (``samples``, so the
    command's ``--samples`` sets it)."""

    world: str = "lake"
    planner: str = "informative"
    platform: str = "kinematic"
    rho0: float = 0.6
    seed: int = 0
    samples: int = 100


def _log(event: str, trial: str, token: str) -> None:
    """One line appended with a single write (O_APPEND), so lines of concurrent runs never mix;
    nothing without ``$ASVSIM_TEST_LOG``."""
    if "ASVSIM_TEST_LOG" not in os.environ:
        return
    line = f"{event} {os.environ.get('ASVSIM_TEST_RUN', '0')} {trial} {token}\n"
    fd = os.open(os.environ["ASVSIM_TEST_LOG"], os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def expected_nmse(cfg: LoggedTrialConfig) -> float:
    """The final NMSE the fake trial reports: a fixed function of seed and planner."""
    return 0.5 ** (1 + cfg.seed % 7) * (2.0 if cfg.planner == "random" else 1.0)


def logged_trial(cfg: LoggedTrialConfig, out_dir, progress=False, figures=False) -> dict:
    """Writes config.toml, metrics.csv and summary.json (last) in a partial folder, then
    renames it to ``out_dir`` (see the module docstring)."""
    final = Path(out_dir)
    token = secrets.token_hex(8)
    _log("start", final.name, token)
    final.parent.mkdir(parents=True, exist_ok=True)
    part = make_partial(final)
    time.sleep(cfg.samples / 1000)
    atomic_write_text(part / "config.toml", dumps_toml(to_mapping(cfg)))
    nmse = expected_nmse(cfg)
    atomic_write_csv(part / "metrics.csv", ["sample", "nmse"], [(1, 1.0), (2, nmse)])
    summary = {"world": cfg.world, "planner": cfg.planner, "platform": cfg.platform,
               "seed": cfg.seed, "samples": 2, "final_mse": 4 * nmse, "final_nmse": nmse,
               "distance_m": 3.0, "sim_time_s": 2.0, "reestimations": 0, "token": token,
               "code_fingerprint": code_fingerprint()}
    atomic_write_json(part / "summary.json", summary)
    _log("done", final.name, token)
    os.replace(part, final)
    return summary


DYING_SEED = 13  # dying_trial kills its process on it


def dying_trial(cfg: LoggedTrialConfig, out_dir, progress=False, figures=False) -> dict:
    """logged_trial, except that on seed DYING_SEED it kills its process (as a native fault
    would) after starting its partial folder, logged as ``died RUN TRIAL PARTIAL_NAME``."""
    if cfg.seed == DYING_SEED:
        final = Path(out_dir)
        final.parent.mkdir(parents=True, exist_ok=True)
        partial = make_partial(final)
        (partial / "config.toml").write_text("half")
        _log("died", final.name, partial.name)
        os._exit(3)
    return logged_trial(cfg, out_dir, progress, figures)


def read_log(path: Path) -> list[tuple[str, int, str, str]]:
    """The log's (event, run, trial, token) lines."""
    if not path.exists():
        return []
    lines = [line.split() for line in path.read_text().splitlines()]
    return [(event, int(run), trial, token) for event, run, trial, token in lines]


def main(argv: list[str]) -> int:
    """``asvsim sweep ARGV`` with :func:`logged_trial` as the trial."""
    from asvsim.experiments.commands import cmd_sweep, register

    parser = argparse.ArgumentParser(prog="asvsim")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sweep", *argv])
    return cmd_sweep(args, runner=RUNNER, config_cls=LoggedTrialConfig, trial_check=None)


def sweep_command(*args: str) -> list[str]:
    """The command line of a sweep process running :func:`main` with ``args``."""
    code = "import sys; from tests.experiments.faults import main; sys.exit(main(sys.argv[1:]))"
    return [sys.executable, "-c", code, *args]


def start_sweep(args: list[str], log: Path, mark: str, run: int = 0, **popen) -> subprocess.Popen:
    """Start a sweep process (:func:`sweep_command`) whose processes carry ``MARK=mark`` and
    log to ``log`` as run ``run``."""
    env = dict(os.environ, ASVSIM_TEST_LOG=str(log), ASVSIM_TEST_RUN=str(run), **{MARK: mark},
               PYTHONPATH=str(REPO))
    return subprocess.Popen(sweep_command(*args), cwd=REPO, env=env, preexec_fn=interruptible, **popen)


def interruptible() -> None:
    """Give a child the default SIGINT, as a terminal would: a shell's background job (nohup,
    ``cmd &``) inherits it ignored, and Python then installs no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def marked_processes(mark: str) -> list[int]:
    """Pids of the live processes whose environment holds ``MARK=mark`` (zombies have none)."""
    needle = f"{MARK}={mark}".encode()
    found = []
    for environ in Path("/proc").glob("[0-9]*/environ"):
        try:
            if needle in environ.read_bytes().split(b"\0"):
                found.append(int(environ.parent.name))
        except OSError:  # ended meanwhile, or not ours
            continue
    return found


def wait_for(condition, timeout_s: float, what: str, period_s: float = 0.02):
    """Poll ``condition()`` until it is truthy (then return that) or ``timeout_s`` passes
    (then raise AssertionError naming ``what``)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(period_s)


def ended_owner() -> Owner:
    """This host, and the pid and start time of a process that has ended and been reaped."""
    proc = subprocess.Popen(["sleep", "60"])
    start = wait_for(lambda: process_start(proc.pid), 10, "the process to show in /proc")
    proc.kill()
    proc.wait()
    return Owner(Owner.current().host, proc.pid, start)


def make_partial_of(final: Path, owner: Owner, suffix: str = "abcd1234") -> Path:
    """A partial folder of ``final`` as ``owner`` would have named it, with one file inside."""
    path = final.parent / f"{partial_prefix(final.name)}{owner.tag()}-{suffix}"
    path.mkdir(parents=True)
    (path / "metrics.csv").write_text("sample\n")
    return path
