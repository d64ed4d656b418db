"""Argument checks shared by the learning package.

Each check returns a clean float array (or float) or raises ``ValueError`` naming
the argument, so a rejected call never reaches code that mutates a model.
"""

from __future__ import annotations

import math

import numpy as np


def scalar(value, name: str, positive: bool = False) -> float:
    """``value`` as a finite float; with ``positive``, also > 0."""
    kind = "positive" if positive else "finite"
    if type(value) is float:  # the per-ping path: skip numpy's dispatch
        out = value
    else:
        if isinstance(value, bool) or np.ndim(value) != 0:
            raise ValueError(f"{name} must be a {kind} scalar, got {value!r}")
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a {kind} scalar, got {value!r}") from None
    if not math.isfinite(out) or (positive and out <= 0.0):
        raise ValueError(f"{name} must be finite{' and > 0' if positive else ''}, got {out!r}")
    return out


def integer(value, name: str, minimum: int) -> int:
    """``value`` as an int >= ``minimum`` (bools rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite_array(value, name: str, ndim: int) -> np.ndarray:
    """``value`` as a finite float array with ``ndim`` dimensions (a new array)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}") from None
    if arr.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def inputs(X, name: str, dim: int) -> np.ndarray:
    """Input points ``X`` of shape (n, dim), n >= 1, finite."""
    arr = finite_array(X, name, ndim=2)
    if arr.shape[1] != dim or arr.shape[0] == 0:
        raise ValueError(f"{name} must have shape (n >= 1, {dim}), got {arr.shape}")
    return arr


def targets(y, name: str, n: int) -> np.ndarray:
    """Targets ``y`` of shape (n,), finite."""
    arr = finite_array(y, name, ndim=1)
    if arr.shape[0] != n:
        raise ValueError(f"{name} must have shape ({n},) to match the inputs, got {arr.shape}")
    return arr


def point(x, name: str, dim: int) -> np.ndarray:
    """One input point of shape (dim,), finite. A float64 array of that shape is returned
    as it is (not copied: the per-ping path; callers copy what they keep)."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (dim,):
        if all(map(math.isfinite, x.tolist())):
            return x
        raise ValueError(f"{name} contains NaN or infinite values")
    arr = finite_array(x, name, ndim=1)
    if arr.shape[0] != dim:
        raise ValueError(f"{name} must have shape ({dim},), got {arr.shape}")
    return arr
