"""Bathymetry from files: the user's ``.npz`` grids and ``.csv`` soundings, and matplotlib's topobathy.

All loaders return a :class:`~asvsim.world.bathymetry.Bathymetry` (depth in metres,
positive down, NaN on land; x east and y north in metres from the datum) and the
:class:`~asvsim.core.geo.Datum`. Every error is a :class:`WorldError` naming the file
and what is wrong with it.

* ``.npz``: arrays ``depth`` (ny, nx), ``x`` (nx,), ``y`` (ny,), optional scalars
  ``lat0`` and ``lon0`` (degrees; both or neither). Without them the datum is the
  paper's lake site.
* ``.csv``: header ``x,y,depth``, one sounding per row (metres). A row whose
  depth is ``nan`` (or empty) marks land. Soundings are gridded by linear
  interpolation over their Delaunay triangulation (as the paper built its truth
  from a survey); nodes outside the soundings' convex hull, or whose nearest
  sounding is a land row, are land. Grid spacing: one node per sounding on
  average over the bounding box, sqrt(area / n), but no finer than 1/500 of the
  longer side.
* topobathy: see :func:`load_topobathy`.
"""

from __future__ import annotations

import csv
import math
import zipfile
from pathlib import Path

import numpy as np
from scipy.interpolate import griddata
from scipy.spatial import QhullError, cKDTree

from asvsim.errors import WorldError
from asvsim.world import lake
from asvsim.world.bathymetry import Bathymetry
from asvsim.core.geo import Datum, LocalFrame


def _bathymetry(path: Path, x, y, depth) -> Bathymetry:
    """Build a Bathymetry, turning its ValueError into a WorldError naming the file."""
    depth = np.asarray(depth, dtype=float)
    if np.any(depth[np.isfinite(depth)] < 0):
        raise WorldError(f"{path}: depth has negative values (depth is positive down; NaN marks land)")
    try:
        return Bathymetry(x, y, depth, name=path.name)
    except ValueError as exc:
        raise WorldError(f"{path}: {exc}") from None


def load_npz(path: str | Path) -> tuple[Bathymetry, Datum]:
    """Read a gridded bathymetry ``.npz`` (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise WorldError(f"{path}: bathymetry file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise WorldError(f"{path}: not a readable .npz file ({exc})") from None
    missing = [k for k in ("depth", "x", "y") if k not in arrays]
    if missing:
        raise WorldError(f"{path}: missing array {missing[0]!r} (need depth, x, y; have {sorted(arrays)})")
    for key in ("depth", "x", "y"):
        if not np.issubdtype(arrays[key].dtype, np.number):
            raise WorldError(f"{path}: array {key!r} must be numeric, got dtype {arrays[key].dtype}")
    bathy = _bathymetry(path, arrays["x"], arrays["y"], arrays["depth"])
    present = [k for k in ("lat0", "lon0") if k in arrays]
    if len(present) == 1:
        raise WorldError(f"{path}: {present[0]!r} given without its partner (give both lat0 and lon0, or neither)")
    if not present:
        return bathy, lake.DATUM
    try:
        lat0, lon0 = (float(arrays[k].reshape(())) for k in ("lat0", "lon0"))
        return bathy, Datum(lat0=lat0, lon0=lon0)
    except ValueError as exc:
        raise WorldError(f"{path}: bad datum: {exc}") from None


def _read_soundings(path: Path) -> np.ndarray:
    """(n, 3) float array of x, y, depth rows; depth NaN marks land."""
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError(f"{path}: cannot read ({exc})") from None
    if not rows:
        raise WorldError(f"{path}: empty file (need the header x,y,depth)")
    header = [h.strip().lower() for h in rows[0]]
    if header != ["x", "y", "depth"]:
        raise WorldError(f"{path}: header must be 'x,y,depth', got {','.join(rows[0])!r}")
    values = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != 3:
            raise WorldError(f"{path}, line {lineno}: expected 3 values x,y,depth, got {len(row)}")
        try:
            xv, yv = float(row[0]), float(row[1])
            dv = float(row[2]) if row[2].strip() else math.nan
        except ValueError:
            raise WorldError(f"{path}, line {lineno}: not a number in {','.join(row)!r}") from None
        if not (math.isfinite(xv) and math.isfinite(yv)):
            raise WorldError(f"{path}, line {lineno}: x and y must be finite, got {xv}, {yv}")
        if math.isinf(dv):
            raise WorldError(f"{path}, line {lineno}: depth must be finite or nan (land), got {dv}")
        values.append((xv, yv, dv))
    return np.array(values, dtype=float).reshape(-1, 3)


def load_csv(path: str | Path) -> tuple[Bathymetry, Datum]:
    """Grid ``x,y,depth`` soundings by linear interpolation (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise WorldError(f"{path}: soundings file not found")
    pts = _read_soundings(path)
    water = np.isfinite(pts[:, 2])
    if water.sum() < 3:
        raise WorldError(f"{path}: need at least 3 soundings with a depth, got {int(water.sum())}")
    xmin, ymin = pts[:, :2].min(axis=0)
    xmax, ymax = pts[:, :2].max(axis=0)
    if not (xmax > xmin and ymax > ymin):
        raise WorldError(f"{path}: soundings span no area (all on one line)")
    spacing = max(math.sqrt((xmax - xmin) * (ymax - ymin) / len(pts)), max(xmax - xmin, ymax - ymin) / 500.0)
    gx = xmin + spacing * np.arange(int((xmax - xmin) / spacing) + 1)
    gy = ymin + spacing * np.arange(int((ymax - ymin) / spacing) + 1)
    if gx.size < 2 or gy.size < 2:
        raise WorldError(f"{path}: soundings too few to grid ({len(pts)} over "
                         f"{xmax - xmin:.1f} m x {ymax - ymin:.1f} m)")
    mx, my = np.meshgrid(gx, gy)
    try:
        depth = griddata(pts[water, :2], pts[water, 2], (mx, my), method="linear")
    except (QhullError, ValueError) as exc:
        raise WorldError(f"{path}: cannot triangulate the soundings ({str(exc).splitlines()[0]})") from None
    if not water.all():
        _, nearest = cKDTree(pts[:, :2]).query(np.column_stack([mx.ravel(), my.ravel()]))
        depth[~water[nearest].reshape(depth.shape)] = np.nan
    return _bathymetry(path, gx, gy, depth), lake.DATUM


#: The topobathy crop: rows (south to north) and columns (west to east) of
#: matplotlib's 91 x 120 Salish Sea grid -- the deep channel of the Strait of
#: Georgia between its shores, 22 x 22 nodes (about 52 km x 51 km).
TOPOBATHY_ROWS = slice(41, 63)
TOPOBATHY_COLS = slice(62, 84)
#: Nodes at or above this elevation [m] are land (the file fills the coast with -1).
TOPOBATHY_LAND_ELEVATION_M = -1.0
#: The crop is scaled isotropically so that it spans this many metres east-west.
TOPOBATHY_WIDTH_M = 170.0


def load_topobathy() -> tuple[Bathymetry, Datum]:
    """A lake-sized world from matplotlib's ``topobathy.npz`` sample (no network).

    The crop (TOPOBATHY_ROWS x TOPOBATHY_COLS) is scaled horizontally by one
    factor, so shapes are kept: its east-west extent (at the crop's mean
    latitude) becomes TOPOBATHY_WIDTH_M. Depths are -elevation scaled so that the
    deepest node is the lake's 19 m (lake.MAX_DEPTH_M); that vertical factor is
    about 13 times the horizontal one. The coarse crop is then resampled
    bilinearly onto the lake's 1.5 m grid (a node is land when its interpolation
    stencil touches land, a conservative shoreline). The datum is the crop's
    real centre.
    """
    from matplotlib import cbook

    data = cbook.get_sample_data("topobathy.npz")
    topo = np.asarray(data["topo"], dtype=float)[TOPOBATHY_ROWS, TOPOBATHY_COLS]
    lat = np.asarray(data["latitude"], dtype=float)[TOPOBATHY_ROWS]
    lon = np.asarray(data["longitude"], dtype=float)[TOPOBATHY_COLS] - 360.0
    datum = Datum(lat0=float(lat.mean()), lon0=float(lon.mean()))
    # The file's axes are evenly spaced in degrees: over the crop that is evenly
    # spaced in metres to well within the scaling's purpose, so only the
    # end-to-end extents (through PROJ, at the datum) set the spacing.
    frame = LocalFrame(datum)
    e, _, _ = frame.to_enu([datum.lat0, datum.lat0], [lon[0], lon[-1]], [0.0, 0.0])
    _, n, _ = frame.to_enu([lat[0], lat[-1]], [datum.lon0, datum.lon0], [0.0, 0.0])
    east = np.linspace(e[0], e[1], lon.size)
    north = np.linspace(n[0], n[1], lat.size)
    scale = TOPOBATHY_WIDTH_M / (east[-1] - east[0])
    depth = np.where(topo >= TOPOBATHY_LAND_ELEVATION_M, np.nan, -topo)
    depth *= lake.MAX_DEPTH_M / np.nanmax(depth)
    coarse = Bathymetry(east * scale, north * scale, depth, name="topobathy-coarse")
    fx = np.arange(coarse.x[0], coarse.x[-1] + 1e-9, lake.SPACING_M)
    fy = np.arange(coarse.y[0], coarse.y[-1] + 1e-9, lake.SPACING_M)
    mx, my = np.meshgrid(fx, fy)
    fine = Bathymetry(fx, fy, coarse.depth_at(mx, my), name="topobathy")
    return fine, datum
