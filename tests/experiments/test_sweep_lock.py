"""Owners, the sweep folder's lock and owner-marked partial folders (asvsim.core.lock), and
RunFolder (``asvsim trial``) tidying what a killed run left.

The rule under test: a claim is judged abandoned only on its own host, when its pid is gone
(a zombie counts) or belongs to a process started at another time (pid reuse).
"""

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from asvsim.core.lock import (FolderLock, Owner, make_partial, partial_owner, process_start,
                              remove_abandoned)
from tests.experiments.faults import REPO, make_partial_of, wait_for

linux_only = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


def _uptime_ticks() -> float:
    """Clock ticks since boot now, from /proc/uptime (independent of /proc/<pid>/stat)."""
    return float(Path("/proc/uptime").read_text().split()[0]) * os.sysconf("SC_CLK_TCK")


@pytest.fixture
def sleeper(tmp_path):
    """A live process whose command name holds spaces and parentheses, and the clock ticks
    since boot when it was started."""
    odd = tmp_path / "a) b (c"
    os.symlink(shutil.which("sleep"), odd)
    launched = _uptime_ticks()
    proc = subprocess.Popen([str(odd), "60"])
    wait_for(lambda: process_start(proc.pid), 10, "the process in /proc")
    yield proc, launched
    proc.kill()
    proc.wait()


@linux_only
def test_process_start_is_the_launch_time_in_ticks_after_boot(sleeper):
    proc, launched = sleeper
    assert Path(f"/proc/{proc.pid}/comm").read_text().strip() == "a) b (c"
    start = process_start(proc.pid)
    assert launched - 1 <= start <= launched + os.sysconf("SC_CLK_TCK")  # within a second
    assert Owner.current().start == process_start(os.getpid()) < start


@linux_only
def test_an_owner_is_gone_when_its_pid_ended_or_was_reused_on_this_host(sleeper, dead_owner):
    proc, _ = sleeper
    host = Owner.current().host
    live = Owner(host, proc.pid, process_start(proc.pid))
    assert not live.gone() and not Owner.current().gone()
    assert dead_owner.gone()
    # The pid now names a process that started later (or earlier: before a reboot).
    assert Owner(host, proc.pid, live.start - 1).gone()
    assert Owner(host, proc.pid, live.start + 1).gone()
    # Without a start time only the pid is judged.
    assert not Owner(host, proc.pid, None).gone() and Owner(host, dead_owner.pid, None).gone()
    # Another host's claims are never judged from here.
    assert not Owner("elsewhere.example", dead_owner.pid, dead_owner.start).gone()


@linux_only
def test_a_zombie_owner_is_gone(dead_owner):
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    start = wait_for(lambda: process_start(proc.pid), 10, "the process in /proc")
    owner = Owner(dead_owner.host, proc.pid, start)
    try:
        wait_for(lambda: Path(f"/proc/{proc.pid}/stat").read_text().split(")")[-1].split()[0]
                 == "Z", 10, "the process to exit (unreaped)")
        assert owner.gone()
    finally:
        proc.wait()


def test_partial_folder_names_record_their_owner(tmp_path):
    final = tmp_path / "lake-x__r-1"
    path = make_partial(final)
    assert path.parent == tmp_path and path.name.startswith(".lake-x__r-1.partial-")
    assert partial_owner(path).tag() == Owner.current().tag()
    assert (path.stat().st_mode & 0o777) == 0o700 and not any(path.iterdir())
    for owner in (Owner("host-with-dashes.local", 12, None), Owner("h", 7, 123456)):
        assert partial_owner(make_partial_of(final, owner, f"{owner.pid:08d}")) == owner
    assert partial_owner(tmp_path / ".lake-x__r-1.partial-k3j_x9q2") is None  # made by mkdtemp


def test_remove_abandoned_takes_only_the_named_folders_dead_owners(tmp_path, dead_owner):
    odd = tmp_path / "run[1]"  # a name that is also a glob pattern
    mine = make_partial_of(odd, Owner.current(), "live0000")
    gone = make_partial_of(odd, dead_owner, "dead0000")
    other = make_partial_of(tmp_path / "run1", dead_owner)
    assert remove_abandoned(tmp_path, odd.name) == [mine]
    assert not gone.exists() and other.exists()
    assert remove_abandoned(tmp_path) == [mine] and not other.exists()


def test_lock_records_its_holder_and_refuses_a_second_one(tmp_path):
    lock = FolderLock(tmp_path)
    assert lock.acquire() is None
    record = json.loads((tmp_path / "sweep.lock").read_text())
    me = Owner.current()
    assert (record["host"], record["pid"], record["start"]) == (me.host, me.pid, me.start)
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []
    # A second lock, even from this very process, is refused and names the holder.
    held = FolderLock(tmp_path).acquire()
    assert held == f"pid {me.pid} on host {me.host} since {record['since']}"
    lock.release()
    assert not (tmp_path / "sweep.lock").exists()
    assert FolderLock(tmp_path).acquire() is None


def _write_lock(folder: Path, owner: Owner) -> None:
    record = {"host": owner.host, "pid": owner.pid, "start": owner.start,
              "since": "2026-01-01T00:00:00Z"}
    (folder / "sweep.lock").write_text(json.dumps(record))


@linux_only
def test_a_stale_lock_is_taken_over_and_a_live_or_foreign_one_is_not(tmp_path, sleeper,
                                                                       dead_owner):
    proc, _ = sleeper
    host = Owner.current().host
    live = Owner(host, proc.pid, process_start(proc.pid))
    cases = [(live, False), (Owner("elsewhere.example", dead_owner.pid, dead_owner.start), False),
             (dead_owner, True), (Owner(host, proc.pid, live.start - 5), True)]
    for owner, taken in cases:
        _write_lock(tmp_path, owner)
        lock = FolderLock(tmp_path)
        held = lock.acquire()
        assert (held is None) == taken, owner
        if not taken:
            assert held == f"pid {owner.pid} on host {owner.host} since 2026-01-01T00:00:00Z"
            lock.release()  # not ours: left in place
            assert json.loads((tmp_path / "sweep.lock").read_text())["pid"] == owner.pid
        else:
            assert json.loads((tmp_path / "sweep.lock").read_text())["pid"] == os.getpid()
    (tmp_path / "sweep.lock").write_text("{not json")
    assert FolderLock(tmp_path).acquire() == "an unreadable sweep.lock"


def test_acquiring_waits_for_the_guard_another_process_holds(tmp_path):
    """Judging a lock stale and replacing it happen under the guard's flock, so two sweeps
    cannot both take over the same stale lock."""
    fcntl = pytest.importorskip("fcntl")
    (tmp_path / ".sweep.lock.guard").touch()
    result = []
    with open(tmp_path / ".sweep.lock.guard") as guard:
        fcntl.flock(guard, fcntl.LOCK_EX)
        # flock locks belong to open files, so a second open (in the thread) must wait.
        thread = threading.Thread(target=lambda: result.append(FolderLock(tmp_path).acquire()))
        thread.start()
        time.sleep(0.3)
        assert result == [] and not (tmp_path / "sweep.lock").exists()
    thread.join(10)
    assert result == [None] and (tmp_path / "sweep.lock").is_file()


HOLD_RUN_FOLDER = """
import sys, time
from asvsim.mission.trial import RunFolder
with RunFolder(sys.argv[1]) as folder:
    (folder.path / "metrics.csv").write_text("sample\\n")
    print(folder.path, flush=True)
    time.sleep(120)
"""


@linux_only
def test_run_folder_removes_a_killed_runs_partial_only_once_it_is_gone(tmp_path):
    """`asvsim trial` killed with SIGKILL leaves its hidden partial folder; the next run into
    the same parent folder (runs/, where every default --out is new) removes it, but not while
    its owner still runs."""
    from asvsim.mission.trial import RunFolder

    proc = subprocess.Popen([sys.executable, "-c", HOLD_RUN_FOLDER, str(tmp_path / "first")],
                            cwd=REPO, stdout=subprocess.PIPE, text=True)
    try:
        theirs = Path(proc.stdout.readline().strip())
        assert theirs.is_dir() and partial_owner(theirs).pid == proc.pid
        with RunFolder(tmp_path / "second") as folder:  # a live run's partial is left alone
            (folder.path / "summary.json").write_text("{}")
        assert theirs.is_dir() and (tmp_path / "second/summary.json").is_file()
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    with RunFolder(tmp_path / "third") as folder:
        (folder.path / "summary.json").write_text("{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["second", "third"]
