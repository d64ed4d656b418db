"""Where a sweep's trials run: a local process pool (or this process), or a dask cluster.

Every executor offers ``map_unordered(fn, items, on_crash)``, yielding ``fn(item)`` for
each item in the order the results arrive (``on_crash(item, message)`` instead for an item
whose worker process died), and ``close()``. ``fn`` and the items must be picklable
(module-level functions, plain data). A dask cluster's workers write the trial folders
themselves, so they need the sweep's output directory on a shared filesystem.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterable, Iterator

from asvsim.errors import ExecutorError

#: prctl(2) option: the signal this process gets when its parent dies (linux/prctl.h).
_PR_SET_PDEATHSIG = 1


def default_workers() -> int:
    """min(2, CPU count): the testbed's machines are small and shared."""
    return max(1, min(2, os.cpu_count() or 1))


def _die_with_parent() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; False where that is not offered."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        args = (ctypes.c_ulong(int(signal.SIGKILL)),) + (ctypes.c_ulong(0),) * 3
        return libc.prctl(_PR_SET_PDEATHSIG, *args) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int, period_s: float = 1.0) -> None:
    """End this process once its parent is no longer ``parent_pid`` (it died: we were
    re-parented). Runs in a daemon thread where prctl is not offered."""
    while os.getppid() == parent_pid:
        time.sleep(period_s)
    os._exit(1)


def end_with_parent(parent_pid: int) -> None:
    """Worker initializer: the worker ends when the sweep process ``parent_pid`` dies, even by
    SIGKILL (Linux: PR_SET_PDEATHSIG; elsewhere a thread polling the parent pid, best effort),
    so no orphan runs a trial nobody waits for. Ctrl-C is left to the parent, which stops the
    workers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if not _die_with_parent():
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def _stop_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Kill the pool's worker processes, so that no trial goes on after an interrupt.

    ProcessPoolExecutor can stop running items only from Python 3.14 (``kill_workers``);
    before, its ``_processes`` (pid -> Process) is the only handle on the workers.
    """
    if hasattr(pool, "kill_workers"):
        pool.kill_workers()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.kill()


def _died(fut: cf.Future) -> bool:
    """Whether a finished future failed because its pool's worker process died."""
    return isinstance(fut.exception(), cf.process.BrokenProcessPool)


class LocalExecutor:
    """``workers`` worker processes on this machine.

    Trials always run in spawned worker processes, also with one worker, so that a trial
    that crashes its process (a native-code fault) cannot take the sweep down, and one
    worker behaves as N do. The workers inherit the single-threaded BLAS setting that
    importing asvsim makes. They end with this process (:func:`end_with_parent`), and on an
    interrupt (or any exception) in the consumer they are killed at once, mid-trial (what a
    killed trial leaves, a later run tidies). Call ``map_unordered`` from a thread that
    outlives it: Linux ties the workers' lives to the thread that started them.
    ``in_process=True`` runs the items here, one after the other (for tests and debugging;
    ``workers`` is then ignored).
    """

    def __init__(self, workers: int | None = None, *, in_process: bool = False) -> None:
        workers = default_workers() if workers is None else workers
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ExecutorError(f"--workers: must be a positive integer, got {workers!r}")
        self.workers = workers
        self.in_process = in_process
        self.description = ("this process" if in_process
                            else f"{workers} local worker{'s' if workers > 1 else ''}")

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any],
                      on_crash: Callable[[Any, str], Any]) -> Iterator[Any]:
        """``fn(item)`` per item as they finish; ``on_crash(item, message)`` for an item whose
        worker process died.

        At most ``workers`` items are in flight, so when a worker dies the suspects are
        exactly those: each is rerun alone in a fresh one-worker pool (the one that kills
        its process again gets ``on_crash``; the others were only bystanders), and the
        rest continue in a fresh pool.
        """
        queue = list(items)
        if self.in_process:
            for item in queue:
                yield fn(item)
            return
        queue.reverse()  # pop() from the end takes the items in their order
        while queue:
            suspects = yield from self._run_pool(fn, queue, self.workers)
            for item in suspects:
                if (yield from self._run_pool(fn, [item], 1)):
                    yield on_crash(item, "worker process died (e.g. os._exit or a native "
                                         "fault) while running this trial")

    @staticmethod
    def _run_pool(fn, queue: list, workers: int):
        """Run items popped from ``queue`` in a fresh spawned pool, yielding results; returns
        the items that were in flight when a worker died (empty if none did)."""
        # spawn, not fork: MuJoCo, OpenBLAS and tqdm threads do not survive a fork safely.
        ctx = multiprocessing.get_context("spawn")
        pool = cf.ProcessPoolExecutor(max_workers=min(workers, len(queue)), mp_context=ctx,
                                      initializer=end_with_parent, initargs=(os.getpid(),))
        running: dict[cf.Future, Any] = {}
        try:
            while queue or running:
                broken = False
                while queue and len(running) < workers:
                    try:
                        future = pool.submit(fn, queue[-1])
                    except cf.process.BrokenProcessPool:
                        # A worker died since the last wait: the item was never started,
                        # so it stays queued; the ones in flight are the suspects.
                        broken = True
                        break
                    running[future] = queue.pop()
                done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
                broken = broken or any(_died(fut) for fut in done)
                if broken:
                    cf.wait(running)  # a broken pool fails every other pending item at once
                    done = list(running)
                for fut in done:
                    if not _died(fut):
                        del running[fut]
                        yield fut.result()
                if broken:
                    return list(running.values())
            return []
        except BaseException:  # an interrupt, or the consumer closed us (GeneratorExit)
            _stop_workers(pool)
            raise
        finally:
            # On an interrupt, an error or a dead worker, do not start the queued items.
            pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        """Nothing to release: the pool lives only inside ``map_unordered``."""


class DaskExecutor:
    """The trials as tasks on a running dask.distributed scheduler at ``address``.

    Connecting happens here, so an unreachable scheduler is an :class:`ExecutorError`
    before any trial starts.
    """

    def __init__(self, address: str, timeout_s: float = 10.0) -> None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ExecutorError("--scheduler needs dask.distributed: "
                                "pip install 'asvsim[dask]'") from exc
        check_timeout(timeout_s)
        _check_address(address)
        try:
            self._client = Client(address, timeout=f"{timeout_s}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecutorError(f"--scheduler: cannot reach the dask scheduler at {address!r} "
                                f"within {timeout_s:g} s ({exc})") from None
        n = len(self._client.scheduler_info().get("workers", {}))
        self.description = f"dask scheduler {address} ({n} worker{'s' if n != 1 else ''})"

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any],
                      on_crash: Callable[[Any, str], Any]) -> Iterator[Any]:
        """``fn(item)`` per item as they finish; ``on_crash(item, message)`` for an item the
        cluster could not run (e.g. dask's KilledWorker after its workers died on it)."""
        from distributed import as_completed

        items = list(items)
        # pure=False: a trial has side effects (its folder), so never deduplicate or cache it.
        futures = self._client.map(fn, items, pure=False)
        item_of = {fut.key: item for fut, item in zip(futures, items)}
        try:
            # as_completed looks up "the current client"; ours is not the global default.
            with self._client.as_current():
                completed = as_completed(futures)
            for fut in completed:
                if fut.status == "error":
                    exc = fut.exception()
                    yield on_crash(item_of[fut.key], f"{type(exc).__name__}: {exc}")
                else:
                    yield fut.result()
        finally:
            self._client.cancel(futures)

    def close(self) -> None:
        self._client.close()


def check_timeout(seconds: float) -> float:
    """``seconds`` (the time to try reaching a scheduler [s]), or ExecutorError naming
    --connect-timeout unless it is finite and > 0."""
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise ExecutorError(f"--connect-timeout: {seconds!r} is not a finite number of seconds > 0")
    return float(seconds)


def _check_address(address: str) -> None:
    """ExecutorError naming --scheduler (and dask's reason) if ``address`` cannot be a scheduler's.

    Checked before connecting because dask's Client, given a malformed address, fails without
    closing itself and then prints a traceback when it is collected (distributed 2026.11).
    """
    from distributed.comm.addressing import parse_address
    from distributed.comm.registry import get_backend

    try:
        scheme, location = parse_address(address)
        get_backend(scheme).get_address_host_port(location)
    except NotImplementedError:
        pass  # a scheme without host:port (inproc, ucx): nothing more to check here
    except ValueError as exc:
        raise ExecutorError(f"--scheduler: {address!r} is not a scheduler address like "
                            f"tcp://host:port ({exc})") from None


def make_executor(workers: int | None = None, scheduler: str | None = None,
                  timeout_s: float = 10.0):
    """A :class:`DaskExecutor` if ``scheduler`` is given, else a :class:`LocalExecutor`."""
    if scheduler:
        return DaskExecutor(scheduler, timeout_s)
    return LocalExecutor(workers)
