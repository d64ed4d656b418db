"""One BLAS thread for the small matrices of ``learning`` and ``planning``, set once at import.

The SOGP and the planner factorise ~100 x 100 matrices, where BLAS threads only
add synchronisation: on a loaded 2-core machine an SOGP update costs about twice
as much, and a 12 x 12 plan several times, with threaded BLAS. A per-call context
manager would cost more than the update it guards, so the limit is set once, for
the process, when either package is first imported (``learning/__init__.py`` calls
:func:`limit_blas_threads` after its modules have loaded numpy's and scipy's BLAS:
threadpoolctl limits the libraries loaded so far, not ones loaded later).

A thread count the user exported (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``,
``MKL_NUM_THREADS``; ``import asvsim`` exports 1) wins: then nothing is changed.
"""

from __future__ import annotations

import os

#: The variables BLAS libraries read for their thread count when they load.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

_how: str | None = None


def limit_blas_threads() -> str:
    """Limit the loaded BLAS libraries to one thread, once per process; say how.

    Returns ``"user"`` if a thread variable was exported (left alone) and
    ``"limited"`` if the libraries were limited. Later calls return the first
    call's answer and change nothing.
    """
    global _how
    if _how is None:
        _how = "user" if any(name in os.environ for name in THREAD_VARIABLES) else _limit()
    return _how


def _limit() -> str:
    # imported here, not at the top: `import asvsim` (which exports the variables) never needs it
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")   # kept for the process: never restored
    return "limited"
