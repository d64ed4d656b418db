"""Sweeps that are killed, interrupted or run twice (issue 14): real sweep processes, each the
`asvsim sweep` command's own code on fake trials (tests.experiments.faults), checked against
the trials' own log and the folders, never against the sweep's own account alone.
"""

import csv
import json
import os
import random
import signal
import subprocess
import time
from collections import Counter, defaultdict
from pathlib import Path

import pytest

from asvsim.core.lock import Owner
from asvsim.experiments.config import SweepConfig
from asvsim.experiments.executors import LocalExecutor
from asvsim.experiments.sweep import read_summary, run_sweep
from tests.experiments.faults import (DYING_SEED, LoggedTrialConfig, expected_nmse, main,
                                      marked_processes, read_log, start_sweep, wait_for)

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="needs Linux (/proc, SIGKILL, PR_SET_PDEATHSIG)")

WORKERS = 2


def _args(out: Path, seeds: str, ms: int, *extra: str) -> list[str]:
    return ["--out", str(out), "--planner", "informative,random", "--seeds", seeds,
            "--samples", str(ms), "--workers", str(WORKERS), "--no-progress", *extra]


def _mark(tmp_path: Path) -> str:
    return f"{os.getpid()}-{tmp_path.name}"


def _rows(out: Path) -> list[dict]:
    path = out / "results.csv"
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _started(log: Path, run: int) -> int:
    return sum(1 for event, r, _, _ in read_log(log) if event == "start" and r == run)


def _no_process_left(mark: str) -> None:
    """Wait for every process of the test's sweeps to end; on a timeout kill them (they are
    this test's own) and fail."""
    try:
        wait_for(lambda: not marked_processes(mark), 15, "every process of the sweep to end")
    except AssertionError:
        for pid in marked_processes(mark):
            os.kill(pid, signal.SIGKILL)
        raise


def _check_rows_against_folders(out: Path, pending_finished_at_most: int) -> None:
    """Every 'done' row is a finished folder with the row's figures; at most
    ``pending_finished_at_most`` finished folders are still reported pending."""
    late = 0
    for row in _rows(out):
        summary = read_summary(out / row["trial_id"])
        if row["status"] == "done":
            assert summary is not None, row["trial_id"]
            assert float(row["final_nmse"]) == summary["final_nmse"]
            assert int(row["samples"]) == summary["samples"]
        elif summary is not None:
            assert row["status"] == "pending", row
            late += 1
    assert late <= pending_finished_at_most


def test_workers_end_when_the_sweep_process_is_killed(tmp_path):
    """SIGKILL to the sweep: its workers, each mid-trial (a 60 s one), end with it; the next
    run removes the partial folders they left and finishes every trial."""
    out, log, mark = tmp_path / "sweep", tmp_path / "trials.log", _mark(tmp_path)
    proc = start_sweep(_args(out, "0", 60_000), log, mark, run=0)
    try:
        wait_for(lambda: _started(log, 0) == 2, 60, "both trials to start")
        workers = set(marked_processes(mark)) - {proc.pid}
        assert len(workers) >= WORKERS  # the workers (and multiprocessing's resource tracker)
    finally:
        proc.kill()
        proc.wait()
    _no_process_left(mark)
    assert len(list(out.glob(".*.partial-*"))) == 2 and (out / "sweep.lock").exists()
    rerun = start_sweep(_args(out, "0", 10, "--force"), log, mark, run=1)
    assert rerun.wait(timeout=120) == 0
    assert [r["status"] for r in _rows(out)] == ["done", "done"]
    assert not list(out.glob(".*.partial-*")) and not (out / "sweep.lock").exists()
    _no_process_left(mark)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupted_sweep_stops_its_trials_and_leaves_results_up_to_date(tmp_path, signum):
    out, log, mark = tmp_path / "sweep", tmp_path / "trials.log", _mark(tmp_path)
    proc = start_sweep(_args(out, "0-3", 400), log, mark, run=0, stderr=subprocess.PIPE,
                       stdout=subprocess.DEVNULL, text=True)
    try:
        # Interrupt while trials run, after some have finished.
        wait_for(lambda: sum(e == "done" for e, *_ in read_log(log)) >= 2
                 and _started(log, 0) >= 4, 60, "two finished trials and two more running")
        proc.send_signal(signum)
        assert proc.wait(timeout=30) == 130
        err = proc.stderr.read()
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()
    assert err.splitlines() == ["asvsim sweep: interrupted; results.csv is up to date, rerun "
                                "with the same --out to resume"]
    _no_process_left(mark)
    _check_rows_against_folders(out, pending_finished_at_most=0)
    rows = _rows(out)
    assert 2 <= sum(r["status"] == "done" for r in rows) < len(rows) == 8
    assert _started(log, 0) < 8  # the queued trials never started
    assert not list(out.glob(".*.partial-*")) and not (out / "sweep.lock").exists()


def test_a_second_sweep_into_the_same_folder_is_refused_naming_the_first(tmp_path, capsys):
    out, log, mark = tmp_path / "sweep", tmp_path / "trials.log", _mark(tmp_path)
    first = start_sweep(_args(out, "0-1", 60_000), log, mark, run=0)
    try:
        # Both workers busy (two long trials): until one finishes the first sweep itself adds
        # nothing, so any change to the folder below would be the second sweep's.
        wait_for(lambda: _started(log, 0) >= 2, 60, "the first sweep's two trials to start")
        wait_for(lambda: (out / "results.csv").exists(), 10, "the first sweep's results.csv")
        wait_for(lambda: len(list(out.glob(".*.partial-*"))) >= 2, 10, "both trials' folders")
        before = sorted(p.name for p in out.iterdir()), (out / "results.csv").read_bytes()
        host = Owner.current().host
        assert main(_args(out, "0-1", 10)) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and err[0].startswith(f"asvsim sweep: error: {out}: another sweep "
                                                   f"holds this folder (pid {first.pid} on "
                                                   f"host {host} since ")
        after = sorted(p.name for p in out.iterdir()), (out / "results.csv").read_bytes()
        assert after == before
    finally:
        first.send_signal(signal.SIGTERM)
        assert first.wait(timeout=30) == 130
    _no_process_left(mark)


def test_the_command_refuses_changed_settings_and_unusable_folders_in_one_line(tmp_path,
                                                                            capsys):
    out = tmp_path / "sweep"
    one = ["--out", str(out), "--seeds", "0", "--samples", "1", "--workers", "1",
           "--no-progress"]
    assert main([*one, "--planner", "informative,random"]) == 0
    capsys.readouterr()
    assert main([*one, "--planner", "random"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"asvsim sweep: error: {out}: holds a sweep with planners = ['informative', "
                   "'random'], not ['random']; resume it unchanged, or pass --force to change "
                   "it (finished trials are kept in results.csv)"]
    assert main([*one, "--planner", "random", "--force"]) == 0
    assert "0 ran, 1 already finished, 0 failed; 1 finished trials of other settings kept" \
        in capsys.readouterr().out
    assert [r["status"] for r in _rows(out)] == ["done", "done"]
    (tmp_path / "file").write_text("x")
    for bad, why in ((tmp_path / "file", "exists and is not a directory"),
                     (tmp_path / "file" / "sweep", "cannot write the sweep folder (Not a "
                                                   "directory)")):
        assert main(["--out", str(bad), "--seeds", "0", "--no-progress"]) == 2
        assert capsys.readouterr().err.splitlines() == [f"asvsim sweep: error: {bad}: {why}"]


def test_a_task_the_dask_cluster_kills_is_failed_and_leaves_no_partial(tmp_path, monkeypatch):
    """A trial that kills its dask worker process (the nanny restarts it): KilledWorker, the
    trial is recorded failed, the other trials finish, and the partial folder the dead worker
    left is removed (same host, owner gone); the next run finishes the trial."""
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    from asvsim.experiments.executors import DaskExecutor

    log = tmp_path / "trials.log"
    monkeypatch.setenv("ASVSIM_TEST_LOG", str(log))  # inherited by the cluster's workers
    sweep = SweepConfig(planners=("informative",), seeds=(0, 1, DYING_SEED),
                        trial={"samples": 10})
    out = tmp_path / "sweep"
    # No retry of a task whose worker died, and one task at a time on the worker, so that no
    # bystander is queued there when it dies (dask would count that one a suspect too).
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}):
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster:
            executor = DaskExecutor(cluster.scheduler_address)
            try:
                outcome = run_sweep(sweep, out, executor, runner="tests.experiments.faults:"
                                    "dying_trial", config_cls=LoggedTrialConfig,
                                    progress=False, trial_check=None)
            finally:
                executor.close()
    rows = {int(r["seed"]): r for r in _rows(out)}
    assert outcome.failed == 1 and rows[DYING_SEED]["status"] == "failed"
    assert "KilledWorker" in rows[DYING_SEED]["error"]
    assert rows[0]["status"] == rows[1]["status"] == "done"
    [partial] = [token for event, _, _, token in read_log(log) if event == "died"]
    assert partial.startswith(f".{rows[DYING_SEED]['trial_id']}.partial-")
    assert not (out / partial).exists() and not (out / "sweep.lock").exists()
    outcome = run_sweep(sweep, out, LocalExecutor(in_process=True),
                        runner="tests.experiments.faults:logged_trial",
                        config_cls=LoggedTrialConfig, progress=False, trial_check=None)
    assert (outcome.ran, outcome.failed) == (1, 0)
    assert all(r["status"] == "done" for r in _rows(out))


# ------------------------------------------------------------------------- fault injection

KILLS = 20


def _kill_at_a_random_moment(proc, rng: random.Random, log: Path, run: int) -> str:
    """SIGKILL the sweep at a seeded random moment: a quarter of them while it starts up
    (lock, tidying, results.csv, spawning workers), the rest while its trials run."""
    if rng.random() < 0.25:
        phase, anchor, delay = "start-up", time.monotonic(), rng.uniform(0.0, 1.5)
    else:
        phase, delay = "trials", rng.uniform(0.0, 0.5)
        wait_for(lambda: _started(log, run) > 0 or proc.poll() is not None, 60,
                 "a trial to start")
        anchor = time.monotonic()
    while time.monotonic() < anchor + delay and proc.poll() is None:
        time.sleep(0.005)
    if proc.poll() is not None:
        return "finished"
    proc.kill()
    proc.wait()
    return phase


@pytest.mark.slow
def test_a_sweep_killed_at_twenty_random_moments_ends_with_each_trial_run_once(tmp_path):
    """Kill the sweep with SIGKILL at 20 seeded random moments, rerunning it each time, then
    let it finish. Each trial must have exactly one completed run: a run completes when its
    folder is renamed into place, and the folders are observed after every kill, so a trial
    whose finished folder ever carried two runs' tokens was redone. Counted from the trials'
    own log and the folders, not from the sweep."""
    rng = random.Random(1414)
    out, log, mark = tmp_path / "sweep", tmp_path / "trials.log", _mark(tmp_path)
    args = _args(out, "0-29", 150)
    finished_by: dict[str, set[str]] = defaultdict(set)  # trial -> tokens seen finishing it
    first_seen: dict[str, int] = {}  # trial -> run after which it was first seen finished
    phases, partials_left = Counter(), 0
    for run in range(KILLS + 1):
        with open(tmp_path / f"stderr{run}.txt", "w") as err:
            proc = start_sweep(args, log, mark, run, stdout=subprocess.DEVNULL, stderr=err)
            if run < KILLS:
                phases[_kill_at_a_random_moment(proc, rng, log, run)] += 1
            else:
                assert proc.wait(timeout=120) == 0, (tmp_path / f"stderr{run}.txt").read_text()
        _no_process_left(mark)
        # What this run leaves, before the next one tidies it.
        partials_left += len(list(out.glob(".*.partial-*")))
        for folder in (p for p in out.glob("*__*") if not p.name.startswith(".")):
            summary = read_summary(folder)
            if summary is not None:
                finished_by[folder.name].add(summary["token"])
                first_seen.setdefault(folder.name, run)
        _check_rows_against_folders(out, pending_finished_at_most=WORKERS)

    entries = read_log(log)
    done = {token for event, _, _, token in entries if event == "done"}
    trials = {f"lake__{p}__kinematic__rho0.6__seed{s}" for p in ("informative", "random")
              for s in range(30)}
    assert set(finished_by) == trials
    for trial, tokens in finished_by.items():
        assert len(tokens) == 1 and tokens <= done, (trial, tokens)
    starts = Counter((run, trial) for event, run, trial, _ in entries if event == "start")
    assert max(starts.values()) == 1  # no trial runs twice within one sweep run
    assert all(run <= first_seen[trial] for run, trial in starts)  # none after it finished
    # The kills did hit running trials (some were rerun) and left partial folders behind.
    assert sum(starts.values()) > len(trials) and partials_left > 0
    assert phases["trials"] >= 10, phases
    rows = _rows(out)
    assert len(rows) == len(trials) and all(r["status"] == "done" for r in rows)
    for row in rows:
        summary = json.loads((out / row["trial_id"] / "summary.json").read_text())
        cfg = LoggedTrialConfig(planner=row["planner"], seed=int(row["seed"]))
        assert float(row["final_nmse"]) == summary["final_nmse"] == expected_nmse(cfg)
        assert float(row["final_mse"]) == summary["final_mse"]
        assert int(row["samples"]) == summary["samples"]
    assert not list(out.glob(".*.partial-*")) and not list(out.glob(".*.tmp"))
    assert not (out / "sweep.lock").exists()
    print(f"kill moments: {dict(phases)}; trial runs started: {sum(starts.values())} for "
          f"{len(trials)} trials; partial folders left by kills: {partials_left}")
