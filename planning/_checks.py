"""Argument checks shared by the planners; every error names the argument and the value."""

from __future__ import annotations

import math

import numpy as np


def positive_int(value, name: str) -> int:
    """``value`` as an int >= 1 (bools rejected), or ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def finite(value, name: str, *, gt: float | None = None, ge: float | None = None, unit: str = "") -> float:
    """``value`` as a finite float, optionally > ``gt`` or >= ``ge``, or ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number{unit and f' [{unit}]'}, got {value!r}") from None
    ok = math.isfinite(v) and (gt is None or v > gt) and (ge is None or v >= ge)
    if not ok:
        limit = f" and > {gt}" if gt is not None else f" and >= {ge}" if ge is not None else ""
        raise ValueError(f"{name} must be finite{limit}{unit and f' [{unit}]'}, got {value!r}")
    return v
