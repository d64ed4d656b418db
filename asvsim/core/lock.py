"""Who owns a folder: an exclusive lock file, and temporary folders marked with their owner.

An owner is a process, named by its host, its pid and its start time (clock ticks after boot,
field 22 of ``/proc/<pid>/stat`` on Linux). A claim is judged abandoned only on its own host,
and only when that pid is gone (a zombie counts as gone) or the pid now belongs to a process
that started at another time than the claim says (the pid was reused by a later process; a
time from before a reboot differs too). A claim from another host is never judged abandoned,
since its process cannot be inspected from here. Without ``/proc`` (macOS) the start time is
unknown, so pid reuse goes unnoticed there; on Windows nothing is ever judged abandoned
(probing a pid there would terminate it).

A host is known by its name (``socket.gethostname()``); two machines, or containers, that
share a folder must not share a host name.
"""

from __future__ import annotations

import glob
import json
import os
import re
import shutil
import socket
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterator

from asvsim.core.io import atomic_write_text

try:
    import fcntl
except ImportError:  # Windows: acquiring is then not serialised between processes
    fcntl = None


def _host_token(host: str) -> str:
    """``host`` with every character a folder name should not hold replaced by '_'."""
    return re.sub(r"[^A-Za-z0-9.-]", "_", host)


def _proc_stat(pid: int) -> tuple[str, int] | None:
    """(state, start time in clock ticks after boot) of process ``pid`` from /proc, or None
    if /proc does not show it."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # The command name (field 2) is in parentheses and may hold spaces and parentheses.
    fields = stat[stat.rindex(")") + 2:].split()
    return fields[0], int(fields[19])


def process_start(pid: int) -> int | None:
    """Start time of process ``pid`` in clock ticks after boot (Linux), None where unknown."""
    stat = _proc_stat(pid)
    return None if stat is None else stat[1]


def _signal_probe(pid: int) -> bool | None:
    """Whether a process ``pid`` exists, asked with signal 0; None where that cannot be asked."""
    if os.name == "nt":
        return None  # os.kill(pid, 0) would terminate it
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


@dataclass(frozen=True)
class Owner:
    """A process that claims a file or folder.

    host: host name; pid: process id; start: the process's start time in clock ticks after
    boot (None where unknown).
    """

    host: str
    pid: int
    start: int | None

    @classmethod
    def current(cls) -> "Owner":
        """This process."""
        pid = os.getpid()
        return cls(socket.gethostname(), pid, process_start(pid))

    def gone(self) -> bool:
        """Whether the owner has certainly ended (see the module docstring); False if unsure."""
        if _host_token(self.host) != _host_token(socket.gethostname()):
            return False
        stat = _proc_stat(self.pid)
        if stat is None:
            # Not in /proc: ended, or hidden (hidepid hides other users' processes), or no /proc.
            return _signal_probe(self.pid) is False
        state, start = stat
        # A zombie has ended; a different start time means the pid now names a later process.
        return state in ("Z", "X") or (self.start is not None and start != self.start)

    def describe(self) -> str:
        """E.g. "pid 4242 on host lab-2"."""
        return f"pid {self.pid} on host {self.host}"

    def tag(self) -> str:
        """The owner as a folder-name token: HOST-PID-START (START "x" when unknown)."""
        return f"{_host_token(self.host)}-{self.pid}-{'x' if self.start is None else self.start}"


# ---------------------------------------------------------------- owner-marked temporary folders

#: A partial folder's name: the final folder's name, the owner's tag, mkdtemp's random suffix.
_PARTIAL = re.compile(r"\.(?P<name>.*)\.partial-(?P<host>.+)-(?P<pid>\d+)-(?P<start>\d+|x)"
                      r"-[a-z0-9_]{8}")


def partial_prefix(name: str) -> str:
    """The name prefix of the hidden folders a folder ``name`` is assembled in."""
    return f".{name}.partial-"


def make_partial(final: Path) -> Path:
    """A new private, empty folder beside ``final`` to assemble it in, named after its owner
    (this process), so that a later run can tell whether it was abandoned."""
    prefix = partial_prefix(final.name) + Owner.current().tag() + "-"
    return Path(tempfile.mkdtemp(prefix=prefix, dir=final.parent))


def partial_owner(path: Path) -> Owner | None:
    """The owner recorded in a partial folder's name (its host as :meth:`Owner.tag` writes
    it), or None if it records none."""
    match = _PARTIAL.fullmatch(path.name)
    if match is None:
        return None
    start = match["start"]
    return Owner(match["host"], int(match["pid"]), None if start == "x" else int(start))


def remove_abandoned(parent: Path, name: str | None = None, *,
                     ours_too: bool = False) -> list[Path]:
    """Delete the partial folders of ``parent/name`` (of every folder in ``parent`` when
    ``name`` is None) whose owner is gone, and with ``ours_too`` those of this process (for a
    caller that knows it is assembling none of them); return those left alone (owner alive,
    on another host, or not recorded)."""
    pattern = partial_prefix("*" if name is None else glob.escape(name)) + "*"
    me = Owner.current().tag()
    kept = []
    for path in sorted(Path(parent).glob(pattern)):
        owner = partial_owner(path)
        if owner is not None and (owner.gone() or (ours_too and owner.tag() == me)):
            shutil.rmtree(path, ignore_errors=True)
        elif path.is_dir():
            kept.append(path)
    return kept


# ---------------------------------------------------------------------------------- lock files

class FolderLock:
    """An exclusive claim on a folder: the file ``folder/name`` holding its owner.

    The file is JSON ``{"host", "pid", "start", "since"}`` (since = UTC time of acquiring),
    written atomically. Acquiring and releasing run under an ``flock`` on a guard file beside
    it, so two processes cannot both take over an abandoned lock; the kernel drops that guard
    when its process dies, so a killed process never blocks the next one.
    """

    def __init__(self, folder: str | Path, name: str = "sweep.lock"):
        self.path = Path(folder) / name
        self._guard = Path(folder) / f".{name}.guard"
        self._owner = Owner.current()

    @contextmanager
    def _guarded(self) -> Iterator[None]:
        with open(self._guard, "a") as fh:
            if fcntl is not None:
                fcntl.flock(fh, fcntl.LOCK_EX)  # held for milliseconds; released on close
            yield

    def _holder(self) -> tuple[Owner | None, str] | None:
        """(owner, who it is) of the lock file, owner None if unreadable; None if no file."""
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            start = data["start"]
            owner = Owner(str(data["host"]), int(data["pid"]),
                          None if start is None else int(start))
            return owner, f"{owner.describe()} since {data['since']}"
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError):
            # Written atomically, so only a hand edit gets here: judge nothing, refuse.
            return None, f"an unreadable {self.path.name}"

    def acquire(self) -> str | None:
        """Take the lock; None on success, else who holds it, e.g. "pid 4242 on host lab-2
        since 2026-12-01T10:00:00Z" (the lock is then left as it is). A lock this process
        holds already is held: a second sweep is refused whoever runs it."""
        with self._guarded():
            held = self._holder()
            if held is not None and (held[0] is None or not held[0].gone()):
                return held[1]
            since = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
            record = {"host": self._owner.host, "pid": self._owner.pid,
                      "start": self._owner.start, "since": since}
            atomic_write_text(self.path, json.dumps(record, sort_keys=True) + "\n")
        return None

    def release(self) -> None:
        """Delete the lock file if this process holds it."""
        with self._guarded():
            held = self._holder()
            if held is not None and held[0] == self._owner:
                self.path.unlink()
