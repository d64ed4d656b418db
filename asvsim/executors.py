"""Where a sweep's trials run: a local process pool (or this process), or a dask cluster.

Every executor offers ``map_unordered(fn, items)``, yielding ``fn(item)`` for each item
in the order the results arrive, and ``close()``. ``fn`` and the items must be picklable
(module-level functions, plain data). A dask cluster's workers write the trial folders
themselves, so they need the sweep's output directory on a shared filesystem.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from typing import Any, Callable, Iterable, Iterator


class ExecutorError(RuntimeError):
    """An executor cannot be set up (e.g. the dask scheduler is unreachable)."""


def default_workers() -> int:
    """min(2, CPU count): the testbed's machines are small and shared."""
    return max(1, min(2, os.cpu_count() or 1))


class LocalExecutor:
    """``workers`` worker processes on this machine.

    Trials always run in spawned worker processes, also with one worker, so that a trial
    that crashes its process (a native-code fault) cannot take the sweep down, and one
    worker behaves as N do. The workers inherit the single-threaded BLAS setting that
    importing asvsim makes. ``in_process=True`` runs the items here, one after the other
    (for tests and debugging; ``workers`` is then ignored).
    """

    def __init__(self, workers: int | None = None, *, in_process: bool = False) -> None:
        workers = default_workers() if workers is None else workers
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ExecutorError(f"--workers: must be a positive integer, got {workers!r}")
        self.workers = workers
        self.in_process = in_process
        self.description = ("this process" if in_process
                            else f"{workers} local worker{'s' if workers > 1 else ''}")

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        items = list(items)
        if self.in_process:
            for item in items:
                yield fn(item)
            return
        if not items:
            return
        # spawn, not fork: MuJoCo, OpenBLAS and tqdm threads do not survive a fork safely.
        ctx = multiprocessing.get_context("spawn")
        pool = cf.ProcessPoolExecutor(max_workers=min(self.workers, len(items)), mp_context=ctx)
        futures = [pool.submit(fn, item) for item in items]
        try:
            for fut in cf.as_completed(futures):
                yield fut.result()
        finally:
            # On an interrupt or an error, do not start the queued trials.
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
        try:
            self._client = Client(address, timeout=f"{timeout_s}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecutorError(f"--scheduler: cannot reach the dask scheduler at {address!r} "
                                f"within {timeout_s:g} s ({exc})") from None
        n = len(self._client.scheduler_info().get("workers", {}))
        self.description = f"dask scheduler {address} ({n} worker{'s' if n != 1 else ''})"

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        from distributed import as_completed

        # pure=False: a trial has side effects (its folder), so never deduplicate or cache it.
        futures = self._client.map(fn, list(items), pure=False)
        try:
            # as_completed looks up "the current client"; ours is not the global default.
            with self._client.as_current():
                completed = as_completed(futures)
            for fut in completed:
                yield fut.result()
        finally:
            self._client.cancel(futures)

    def close(self) -> None:
        self._client.close()


def make_executor(workers: int | None = None, scheduler: str | None = None,
                  timeout_s: float = 10.0):
    """A :class:`DaskExecutor` if ``scheduler`` is given, else a :class:`LocalExecutor`."""
    if scheduler:
        return DaskExecutor(scheduler, timeout_s)
    return LocalExecutor(workers)
