"""The down-sampled grid of candidate sampling locations (the paper's 12 x 12 planning grid).

Two layouts (docs/planning.md, "Candidates that reach the shore"):

* "centres" (the paper's down-sampling): the cell centres of an ny x nx grid over
  the box, so every candidate is half a cell inside the box and a cell whose
  centre is on land has none;
* "edge": ny x nx nodes spanning the box from ``margin`` inside one edge to
  ``margin`` inside the other; a node that is not water with ``margin`` of
  clearance is moved to the nearest point of its own cell that is (searched on a
  :data:`EDGE_SEARCH` x :data:`EDGE_SEARCH` sub-lattice), so candidates reach the
  water's edge to within the margin, as the lawnmower's lines do.
"""

from __future__ import annotations

import numpy as np

from ._checks import finite
from .area import Area, MaskLike

LAYOUTS = ("centres", "edge")
#: Points per side of the sub-lattice searched for a water point in an "edge" node's cell.
EDGE_SEARCH = 9
#: Peak bytes per lattice node of building a CandidateGrid, its mask's evaluation included:
#: measured (tracemalloc) over the lake's geofence at 300 x 300 and 600 x 600 nodes, 122 for
#: "centres" and 155 for "edge", rounded up. An estimate, to refuse a shape before building it.
GRID_BYTES_PER_NODE = 160
#: Directions in which an "edge" candidate must have ``margin`` of water around it.
_CLEARANCE_DIRS = np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])


class CandidateGrid:
    """Cell centres of an ny x nx grid over ``bounds``, keeping only feasible cells.

    bounds: (xmin, xmax, ymin, ymax) [m, local ENU].
    shape: (ny, nx) number of cells north and east.
    mask: (ny, nx) bool array (True = feasible), a callable ``(x, y) -> bool array``
        evaluated at the cell centres (e.g. ``Bathymetry.in_water``), or None.
    layout: "centres" (default, the paper's) or "edge" (see the module docstring).
    margin: clearance [m] from land and the box's edges of the "edge" layout (>= 0).

    Attributes: ``points`` (k, 2) candidates [m] in row-major order
    (south to north, west to east within a row); ``cells`` (k, 2) their (row, col);
    ``feasible`` (ny, nx) bool (the cell has a candidate); ``xs`` (nx,), ``ys`` (ny,)
    the lattice's coordinates [m] (cell centres, or the "edge" nodes before any move);
    ``spacing`` [m] the larger lattice step.
    """

    def __init__(self, bounds, shape=(12, 12), mask: MaskLike = None, layout: str = "centres",
                 margin: float = 0.0):
        try:
            ny, nx = (int(s) for s in shape)
        except (TypeError, ValueError):
            raise ValueError(f"shape must be a pair (ny, nx) of positive integers, got {shape!r}") from None
        if ny < 1 or nx < 1 or (ny, nx) != tuple(shape):
            raise ValueError(f"shape must be a pair (ny, nx) of positive integers, got {shape!r}")
        if mask is not None and not callable(mask) and np.shape(mask) != (ny, nx):
            raise ValueError(f"mask has shape {np.shape(mask)}, expected the grid shape (ny, nx) = {(ny, nx)}")
        if layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
        self.margin = finite(margin, "margin", ge=0, unit="m")
        self.area = Area(bounds, mask)
        self.shape = (ny, nx)
        self.layout = layout
        if layout == "centres":
            self.xs, self.ys = self._centres()
            gx, gy = np.meshgrid(self.xs, self.ys)
            self.feasible = self.area.contains(gx, gy)
            points = np.stack([gx, gy], axis=-1)
        else:
            self.xs, self.ys = self._edge_nodes()
            points, self.feasible = self._edge_points()
        if not self.feasible.any():
            raise ValueError(f"mask leaves no feasible cell in the {ny} x {nx} grid over {self.area.bounds}")
        rows, cols = np.nonzero(self.feasible)
        self.cells = np.column_stack([rows, cols])
        self.points = points[rows, cols]
        for arr in (self.xs, self.ys, self.feasible, self.cells, self.points):
            arr.setflags(write=False)

    def _centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates (nx,), (ny,) [m]."""
        xmin, xmax, ymin, ymax = self.area.bounds
        ny, nx = self.shape
        return (xmin + (np.arange(nx) + 0.5) * (xmax - xmin) / nx,
                ymin + (np.arange(ny) + 0.5) * (ymax - ymin) / ny)

    def _edge_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Node coordinates (nx,), (ny,) [m] from ``margin`` inside one edge to the other."""
        xmin, xmax, ymin, ymax = self.area.bounds
        ny, nx = self.shape
        if 2 * self.margin >= min(xmax - xmin, ymax - ymin):
            raise ValueError(f"margin {self.margin} m leaves no room inside the bounds {self.area.bounds}")

        def axis(lo: float, hi: float, n: int) -> np.ndarray:
            # One node: the middle; more: the first and last ``margin`` inside the edges.
            return np.array([(lo + hi) / 2]) if n == 1 else np.linspace(lo + self.margin, hi - self.margin, n)
        return axis(xmin, xmax, nx), axis(ymin, ymax, ny)

    def clear(self, xy: np.ndarray) -> np.ndarray:
        """True where the (..., 2) points [m] are feasible with ``margin`` of feasible water around."""
        ok = self.area.contains(xy[..., 0], xy[..., 1])
        if self.margin > 0:
            for d in _CLEARANCE_DIRS:
                ring = xy + self.margin * d
                ok &= self.area.contains(ring[..., 0], ring[..., 1])
        return ok

    def _edge_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(ny, nx, 2) candidates and (ny, nx) feasibility of the "edge" layout.

        A node without clearance moves to the nearest clear point of its cell (the
        box around it, half a lattice step each way, within ``margin`` of the box's
        edges); the first such point in the sub-lattice's order wins a tie.
        """
        xmin, xmax, ymin, ymax = self.area.bounds
        gx, gy = np.meshgrid(self.xs, self.ys)
        nodes = np.stack([gx, gy], axis=-1)
        feasible = self.clear(nodes)
        half = 0.5 * np.array([_step(self.xs, xmax - xmin), _step(self.ys, ymax - ymin)])
        u = np.linspace(-1.0, 1.0, EDGE_SEARCH)
        offsets = np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2) * half
        order = np.argsort(np.hypot(offsets[:, 0], offsets[:, 1]), kind="stable")
        offsets = offsets[order]                                       # nearest first
        lo = np.array([xmin, ymin]) + self.margin
        hi = np.array([xmax, ymax]) - self.margin
        for j, i in zip(*np.nonzero(~feasible)):
            trial = np.clip(nodes[j, i] + offsets, lo, hi)
            ok = self.clear(trial)
            if ok.any():
                nodes[j, i] = trial[int(np.argmax(ok))]
                feasible[j, i] = True
        return nodes, feasible

    @property
    def spacing(self) -> float:
        """The larger lattice step [m] (the whole box's side for a one-cell axis)."""
        xmin, xmax, ymin, ymax = self.area.bounds
        return max(_step(self.xs, xmax - xmin), _step(self.ys, ymax - ymin))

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


def grid_memory_bytes(shape) -> int:
    """Estimated peak bytes of building a CandidateGrid of ``shape`` (ny, nx), before building it."""
    ny, nx = shape
    return int(ny) * int(nx) * GRID_BYTES_PER_NODE


def _step(coords: np.ndarray, side: float) -> float:
    """Lattice step [m] of ``coords``; ``side`` for a single coordinate."""
    return float(coords[1] - coords[0]) if len(coords) > 1 else float(side)


def check_grid(grid) -> None:
    """ValueError (as for every bad planning input) unless ``grid`` is a :class:`CandidateGrid`."""
    if not isinstance(grid, CandidateGrid):
        raise ValueError(f"grid must be a CandidateGrid, got {type(grid).__name__}")  # noqa: TRY004
