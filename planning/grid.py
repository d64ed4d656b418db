"""The down-sampled grid of candidate sampling locations (the paper's 12 x 12 planning grid)."""

from __future__ import annotations

import numpy as np

from .area import Area, MaskLike


class CandidateGrid:
    """Cell centres of an ny x nx grid over ``bounds``, keeping only feasible cells.

    bounds: (xmin, xmax, ymin, ymax) [m, local ENU].
    shape: (ny, nx) number of cells north and east.
    mask: (ny, nx) bool array (True = feasible), a callable ``(x, y) -> bool array``
        evaluated at the cell centres (e.g. ``Bathymetry.in_water``), or None.

    Attributes: ``points`` (k, 2) feasible cell centres [m] in row-major order
    (south to north, west to east within a row); ``cells`` (k, 2) their (row, col);
    ``feasible`` (ny, nx) bool; ``xs`` (nx,), ``ys`` (ny,) centre coordinates [m].
    """

    def __init__(self, bounds, shape=(12, 12), mask: MaskLike = None):
        try:
            ny, nx = (int(s) for s in shape)
        except (TypeError, ValueError):
            raise ValueError(f"shape must be a pair (ny, nx) of positive integers, got {shape!r}") from None
        if ny < 1 or nx < 1 or (ny, nx) != tuple(shape):
            raise ValueError(f"shape must be a pair (ny, nx) of positive integers, got {shape!r}")
        if mask is not None and not callable(mask) and np.shape(mask) != (ny, nx):
            raise ValueError(f"mask has shape {np.shape(mask)}, expected the grid shape (ny, nx) = {(ny, nx)}")
        self.area = Area(bounds, mask)
        xmin, xmax, ymin, ymax = self.area.bounds
        self.shape = (ny, nx)
        self.xs = xmin + (np.arange(nx) + 0.5) * (xmax - xmin) / nx
        self.ys = ymin + (np.arange(ny) + 0.5) * (ymax - ymin) / ny
        gx, gy = np.meshgrid(self.xs, self.ys)
        self.feasible = self.area.contains(gx, gy)
        if not self.feasible.any():
            raise ValueError(f"mask leaves no feasible cell in the {ny} x {nx} grid over {self.area.bounds}")
        rows, cols = np.nonzero(self.feasible)
        self.cells = np.column_stack([rows, cols])
        self.points = np.column_stack([self.xs[cols], self.ys[rows]])
        for arr in (self.xs, self.ys, self.feasible, self.cells, self.points):
            arr.setflags(write=False)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) [m]."""
        return self.area.bounds

    @property
    def size(self) -> int:
        """Number k of feasible candidate cells."""
        return len(self.points)

    def __repr__(self) -> str:
        return f"CandidateGrid(bounds={self.bounds}, shape={self.shape}, feasible={self.size})"
