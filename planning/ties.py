"""Explicit tie-breaking: values equal up to round-off count as equal, and the first one wins.

Two candidates whose values differ by round-off alone (the same plan summed in
another order, or by another BLAS build, differs by ~1e-14 relative) must not
be told apart by that round-off, or the plan changes from machine to machine.
So ``a`` ties with the best ``b`` when |a - b| <= TIE_RTOL * |b|, and among
ties the lowest index wins. TIE_RTOL = 1e-9 is five orders of magnitude above
round-off and far below any difference that means something (a relative 1e-9
of a plan's information or of a route's length).
"""

from __future__ import annotations

import numpy as np

#: Relative difference below which two values are taken to be equal.
TIE_RTOL = 1e-9


def _tolerance(best: np.ndarray) -> np.ndarray:
    """TIE_RTOL x |best|, and 0 where best is infinite (an all-infeasible row ties with itself only)."""
    return TIE_RTOL * np.abs(np.where(np.isfinite(best), best, 0.0))


def first_max(values: np.ndarray, axis: int = 0) -> np.ndarray:
    """Index along ``axis`` of the first entry within TIE_RTOL of the maximum (-inf entries allowed)."""
    best = np.max(values, axis=axis, keepdims=True)
    return np.argmax(values >= best - _tolerance(best), axis=axis)


def first_min(values: np.ndarray, axis: int = 0, best: np.ndarray | None = None) -> np.ndarray:
    """Index along ``axis`` of the first entry within TIE_RTOL of the minimum (+inf entries allowed).

    best: the minimum along ``axis`` if the caller has it already (keepdims shape).
    """
    best = np.min(values, axis=axis, keepdims=True) if best is None else best
    return np.argmax(values <= best + _tolerance(best), axis=axis)


def ties_with(values: np.ndarray, best: float) -> np.ndarray:
    """Boolean mask of the ``values`` within TIE_RTOL below ``best``, their maximum."""
    return values >= best - _tolerance(np.asarray(best))
