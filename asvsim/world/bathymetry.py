"""Gridded bathymetry: depth (m, positive down, NaN on land) on a regular ENU grid.

The grid's ``x`` (east) and ``y`` (north) axes are metres from the world's datum.
``depth_at`` interpolates bilinearly; a point whose interpolation stencil touches
land, or that lies outside the grid, reads NaN (land / no data), so the shoreline
and the grid's edge act as a geofence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Bathymetry:
    """Depth field on a regular grid.

    x: (nx,) strictly increasing, evenly spaced east coordinates [m].
    y: (ny,) strictly increasing, evenly spaced north coordinates [m].
    depth: (ny, nx) depth [m, positive down]; NaN marks land.
    """

    x: np.ndarray
    y: np.ndarray
    depth: np.ndarray
    name: str = "bathymetry"

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        y = np.asarray(self.y, dtype=float)
        depth = np.asarray(self.depth, dtype=float)
        if x.ndim != 1 or x.size < 2:
            raise ValueError(f"{self.name}: x must be 1-D with at least 2 values, got shape {x.shape}")
        if y.ndim != 1 or y.size < 2:
            raise ValueError(f"{self.name}: y must be 1-D with at least 2 values, got shape {y.shape}")
        if depth.shape != (y.size, x.size):
            raise ValueError(f"{self.name}: depth must have shape (ny, nx) = {(y.size, x.size)}, "
                             f"got {depth.shape}")
        for axis_name, axis in (("x", x), ("y", y)):
            if not np.all(np.isfinite(axis)):
                raise ValueError(f"{self.name}: {axis_name} has non-finite values")
            steps = np.diff(axis)
            if np.any(steps <= 0):
                raise ValueError(f"{self.name}: {axis_name} must be strictly increasing")
            if not np.allclose(steps, steps[0], rtol=1e-6, atol=1e-9):
                raise ValueError(f"{self.name}: {axis_name} must be evenly spaced")
        if np.any(np.isinf(depth)):
            raise ValueError(f"{self.name}: depth has infinite values (use NaN for land)")
        if not np.any(np.isfinite(depth)):
            raise ValueError(f"{self.name}: depth is all NaN (no water)")
        for attr, arr in (("x", x), ("y", y), ("depth", depth)):
            arr.setflags(write=False)
            object.__setattr__(self, attr, arr)

    @property
    def dx(self) -> float:
        """Grid spacing east [m]."""
        return float(self.x[1] - self.x[0])

    @property
    def dy(self) -> float:
        """Grid spacing north [m]."""
        return float(self.y[1] - self.y[0])

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the grid [m]."""
        return float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1])

    def depth_at(self, x, y) -> np.ndarray:
        """Bilinearly interpolated depth [m] at east ``x``, north ``y`` (arrays broadcast).

        NaN outside the grid or where any of the four surrounding nodes is land.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        fx = (x - self.x[0]) / self.dx
        fy = (y - self.y[0]) / self.dy
        nx, ny = self.x.size, self.y.size
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        i = np.clip(np.floor(np.where(inside, fx, 0)).astype(int), 0, nx - 2)
        j = np.clip(np.floor(np.where(inside, fy, 0)).astype(int), 0, ny - 2)
        tx = np.where(inside, fx, 0) - i
        ty = np.where(inside, fy, 0) - j
        d = self.depth
        val = ((1 - tx) * (1 - ty) * d[j, i] + tx * (1 - ty) * d[j, i + 1]
               + (1 - tx) * ty * d[j + 1, i] + tx * ty * d[j + 1, i + 1])
        return np.where(inside, val, np.nan)

    def in_water(self, x, y) -> np.ndarray:
        """True where (x, y) is inside the grid and over water (the geofence)."""
        return np.isfinite(self.depth_at(x, y))
