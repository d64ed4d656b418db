"""The feasible area a planner may send the boat to: a bounding box plus a water mask.

Coordinates are local ENU metres (x east, y north). The mask is either

* a boolean array (ny, nx): the box is cut into ny x nx equal cells, row j
  spanning north, column i spanning east, and a point is feasible when its cell
  is True (cell edges belong to the cell above/right, the box's far edges to
  the last cell); or
* a callable ``(x, y) -> bool array`` evaluated pointwise, such as
  ``Bathymetry.in_water``, so the shoreline itself is the geofence; or
* ``None``: the whole box is feasible.

Every planner checks feasibility through :class:`Area`, so the three mask forms
behave the same in the candidate grid, the lawnmower and the random baseline.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

MaskLike = np.ndarray | Callable[[np.ndarray, np.ndarray], np.ndarray] | None


def check_bounds(bounds) -> tuple[float, float, float, float]:
    """``bounds`` as (xmin, xmax, ymin, ymax) floats [m], or ValueError naming it."""
    try:
        b = tuple(float(v) for v in bounds)
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be four numbers (xmin, xmax, ymin, ymax), got {bounds!r}") from None
    if len(b) != 4 or not all(np.isfinite(b)):
        raise ValueError(f"bounds must be four finite numbers (xmin, xmax, ymin, ymax), got {bounds!r}")
    if not (b[0] < b[1] and b[2] < b[3]):
        raise ValueError(f"bounds must have xmin < xmax and ymin < ymax, got {b}")
    return b


class Area:
    """Feasibility test over a box [m]; see the module docstring for the mask forms."""

    def __init__(self, bounds, mask: MaskLike = None):
        self.bounds = check_bounds(bounds)
        if mask is None or callable(mask):
            self._mask_array = None
        else:
            arr = np.asarray(mask)
            if arr.ndim != 2 or arr.size == 0:
                raise ValueError(f"mask must be a 2-D (ny, nx) bool array or a callable, got shape {arr.shape}")
            if arr.dtype != bool:
                raise ValueError(f"mask must have dtype bool (True = feasible), got {arr.dtype}")
            if not arr.any():
                raise ValueError("mask is fully masked: no feasible cell")
            self._mask_array = arr
        self._mask_fn = mask if callable(mask) else None

    def in_bounds(self, x, y) -> np.ndarray:
        """True where (x, y) lies inside the closed box."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        xmin, xmax, ymin, ymax = self.bounds
        return (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)

    def contains(self, x, y) -> np.ndarray:
        """True where (x, y) [m] is inside the box and feasible under the mask."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        inside = self.in_bounds(x, y)
        if self._mask_fn is not None:
            feasible = np.asarray(self._mask_fn(x, y), dtype=bool)
            if feasible.shape != np.broadcast(x, y).shape:
                raise ValueError(f"mask callable returned shape {feasible.shape}, "
                                 f"expected {np.broadcast(x, y).shape}")
            return inside & feasible
        if self._mask_array is None:
            return inside
        ny, nx = self._mask_array.shape
        xmin, xmax, ymin, ymax = self.bounds
        i = np.clip(np.floor((x - xmin) / (xmax - xmin) * nx), 0, nx - 1)
        j = np.clip(np.floor((y - ymin) / (ymax - ymin) * ny), 0, ny - 1)
        # Out-of-box points (and NaN) index a clipped cell, then `inside` rejects them.
        i = np.nan_to_num(i).astype(int)
        j = np.nan_to_num(j).astype(int)
        return inside & self._mask_array[j, i]


def check_point(name: str, xy, area: Area) -> np.ndarray:
    """``xy`` as a float (2,) array inside ``area``'s box, or ValueError naming ``name``."""
    p = np.asarray(xy, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be a finite (x, y) pair in metres, got {xy!r}")
    if not area.in_bounds(p[0], p[1]):
        raise ValueError(f"{name} {tuple(p)} is outside the bounds {area.bounds}")
    return p
