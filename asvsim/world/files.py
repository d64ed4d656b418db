"""Bathymetry from files: the user's ``.npz`` grids and ``.csv`` soundings, and matplotlib's topobathy.

All loaders return a :class:`~asvsim.world.bathymetry.Bathymetry` (depth in metres,
positive down, NaN on land; x east and y north in metres from the datum) and the
:class:`~asvsim.core.geo.Datum`. Every error is a :class:`WorldError` naming the file
and what is wrong with it.

* ``.npz``: arrays ``depth`` (ny, nx), ``x`` (nx,), ``y`` (ny,), optional scalars
  ``lat0`` and ``lon0`` (degrees; both or neither). Without them the datum is the
  paper's lake site.
* ``.csv``: soundings, one per row, with a header naming the columns: ``lat,lon,depth``
  (WGS84 degrees; used when the header has them), else ``x,y,depth`` (local metres east and
  north of the datum, or a projected CRS given as ``site.crs``); ``site.columns`` names
  others. Other columns are ignored. A row whose depth is empty or ``nan`` is a missing ping:
  it is dropped and counted in the log, never turned into land. A latitude or longitude out of
  range is an error (swapped columns usually are). The datum: ``site.datum``, else the centre
  of lat/lon soundings, else the paper's site. Soundings are gridded by linear interpolation
  over their Delaunay triangulation (as the paper built its truth from a survey; ``site.gridding``
  may choose "cubic" or "nearest" instead). Land: outside
  the lake boundary (``site.boundary``; inside it, nodes beyond the soundings' hull take the
  nearest sounding's depth), or without one, outside the soundings' convex hull. Grid spacing:
  ``site.cell_m``, else one node per sounding on average over the bounding box, sqrt(area / n),
  but no finer than 1/500 of the longer side; at most ``site.max_nodes`` nodes.
* topobathy: see :func:`load_topobathy`.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import griddata
from scipy.spatial import QhullError, cKDTree

from asvsim.core.geo import Datum, LocalFrame
from asvsim.core.io import read_npz
from asvsim.errors import WorldError
from asvsim.world import lake
from asvsim.world.bathymetry import Bathymetry
from asvsim.world.boundary import Boundary, inside_rings
from asvsim.world.config import SiteConfig
from asvsim.world.raster import to_depth

log = logging.getLogger(__name__)


def _check_file(path: Path, what: str) -> None:
    """WorldError naming ``path`` unless it is an existing file (a folder is said to be one)."""
    if path.is_dir():
        raise WorldError(f"{path}: is a folder, not a {what}")
    if not path.is_file():
        raise WorldError(f"{path}: {what} not found")


def _bathymetry(path: Path, x, y, depth) -> Bathymetry:
    """Build a Bathymetry, turning its ValueError into a WorldError naming the file."""
    depth = np.asarray(depth, dtype=float)
    if np.any(depth[np.isfinite(depth)] < 0):
        raise WorldError(f"{path}: depth has negative values (depth is positive down; NaN marks land)")
    try:
        return Bathymetry(x, y, depth, name=path.name)
    except ValueError as exc:
        # Bathymetry's messages start with its name; the file is named once, in full.
        raise WorldError(f"{path}: {str(exc).removeprefix(f'{path.name}: ')}") from None


def load_npz(path: str | Path) -> tuple[Bathymetry, Datum]:
    """Read a gridded bathymetry ``.npz`` (see the module docstring)."""
    path = Path(path)
    _check_file(path, "bathymetry file")
    arrays = read_npz(path, ("depth", "x", "y"), WorldError)
    for key in ("depth", "x", "y"):
        # Real numbers only: complex is a number to numpy, but a depth of 3+1j m is not one.
        if not (np.issubdtype(arrays[key].dtype, np.number) and np.isrealobj(arrays[key])):
            raise WorldError(f"{path}: array {key!r} must hold real numbers, got dtype {arrays[key].dtype}")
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


#: Column names of soundings, tried in this order when ``site.columns`` is not given.
GEODETIC_COLUMNS = ("lon", "lat", "depth")
LOCAL_COLUMNS = ("x", "y", "depth")


@dataclass(frozen=True)
class Soundings:
    """Soundings read from a CSV: ``xy`` (n, 2) ENU [m] about ``datum``, ``depth`` (n,) [m, positive down].

    dropped: rows whose depth was missing (empty or nan), left out.
    """

    xy: np.ndarray
    depth: np.ndarray
    datum: Datum
    dropped: int


def _columns(path: Path, header: list[str], site: SiteConfig) -> tuple[tuple[str, str, str], bool]:
    """(east-or-lon, north-or-lat, depth) column names and whether they are geodetic."""
    if site.columns is not None:
        names = tuple(c.strip().lower() for c in site.columns)
        geodetic = site.crs is None and names[:2] in (("lon", "lat"), ("longitude", "latitude"))
    elif set(GEODETIC_COLUMNS) <= set(header):
        names, geodetic = GEODETIC_COLUMNS, True
    elif set(LOCAL_COLUMNS) <= set(header):
        names, geodetic = LOCAL_COLUMNS, False
    else:
        raise WorldError(f"{path}: header must have lat,lon,depth or x,y,depth (or set site.columns), "
                         f"got {','.join(header)!r}")
    missing = [c for c in names if c not in header]
    if missing:
        raise WorldError(f"{path}: no column {missing[0]!r} in the header {','.join(header)!r}")
    return names, geodetic


def _read_table(path: Path, site: SiteConfig):
    """(rows (n, 3) of the named columns with NaN for a missing depth, geodetic?, dropped count)."""
    try:
        # utf-8-sig: spreadsheet programs write a byte-order mark before the header.
        with path.open(newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError(f"{path}: cannot read ({exc})") from None
    if not rows:
        raise WorldError(f"{path}: empty file (need a header such as lat,lon,depth or x,y,depth)")
    header = [h.strip().lower() for h in rows[0]]
    names, geodetic = _columns(path, header, site)
    idx = [header.index(c) for c in names]
    values = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise WorldError(f"{path}, line {lineno}: expected {len(header)} values, got {len(row)}")
        cells = [row[i].strip() for i in idx]
        try:
            a, b = float(cells[0]), float(cells[1])
            d = float(cells[2]) if cells[2] else math.nan
        except ValueError:
            raise WorldError(f"{path}, line {lineno}: not a number in {','.join(row)!r}") from None
        if not (math.isfinite(a) and math.isfinite(b)) or math.isinf(d):
            raise WorldError(f"{path}, line {lineno}: {names[0]}, {names[1]} must be finite and "
                             f"{names[2]} finite or empty, got {','.join(cells)}")
        if geodetic and not (-90.0 <= b <= 90.0 and -180.0 <= a <= 180.0):
            raise WorldError(f"{path}, line {lineno}: lat {b:g}, lon {a:g} out of range "
                             "(latitude -90..90, longitude -180..180; are the columns swapped?)")
        values.append((a, b, d))
    return np.array(values, dtype=float).reshape(-1, 3), geodetic


def read_soundings(path: str | Path, site: SiteConfig | None = None) -> Soundings:
    """Soundings of a CSV in lat/lon, a projected CRS (``site.crs``) or local metres (see the module docstring).

    Rows without a depth are dropped and counted (logged); depths follow ``site.vertical``.
    """
    path = Path(path)
    site = SiteConfig() if site is None else site
    _check_file(path, "soundings file")
    pts, geodetic = _read_table(path, site)
    has_depth = np.isfinite(pts[:, 2])
    dropped = int((~has_depth).sum())
    if dropped:
        log.info("%s: %d of %d soundings have no depth and are left out", path, dropped, len(pts))
    pts = pts[has_depth]
    if len(pts) < 3:
        raise WorldError(f"{path}: need at least 3 soundings with a depth, got {len(pts)}")
    if geodetic or site.crs is not None:
        lon, lat = pts[:, 0], pts[:, 1]
        if not geodetic:
            lon, lat = _projected_to_lonlat(path, site.crs, lon, lat)
        datum = _datum(path, site, lat, lon)
        e, n, _ = LocalFrame(datum).to_enu(lat, lon, np.zeros(len(pts)))
        xy = np.column_stack([e, n])
    else:
        datum = Datum(*site.datum) if site.datum is not None else lake.DATUM
        xy = pts[:, :2]
    depth = to_depth(pts[:, 2], site.vertical)
    water = np.isfinite(depth)
    return Soundings(xy=xy[water], depth=depth[water], datum=datum, dropped=dropped)


def _projected_to_lonlat(path: Path, crs: str, x: np.ndarray, y: np.ndarray):
    from pyproj import Transformer
    from pyproj.exceptions import CRSError

    try:
        to_wgs = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    except CRSError as exc:
        raise WorldError(f"{path}: bad site.crs {crs!r} ({exc})") from None
    lon, lat = to_wgs.transform(x, y)
    lon, lat = np.asarray(lon), np.asarray(lat)
    if not (np.all(np.isfinite(lat)) and np.all(np.abs(lat) <= 90)):
        raise WorldError(f"{path}: the x,y soundings do not fall on Earth in site.crs {crs!r}")
    return lon, lat


def _datum(path: Path, site: SiteConfig, lat: np.ndarray, lon: np.ndarray) -> Datum:
    """``site.datum``, else the centre of the soundings' lat/lon box."""
    if site.datum is not None:
        return Datum(*site.datum)
    return Datum(lat0=0.5 * float(lat.min() + lat.max()), lon0=0.5 * float(lon.min() + lon.max()))


def grid_soundings(path: Path, soundings: Soundings, site: SiteConfig,
                   boundary: Boundary | None = None) -> Bathymetry:
    """Grid soundings by ``site.gridding`` (default linear, over their Delaunay triangulation; module docstring).

    Without a boundary, nodes outside the soundings' convex hull are land; with one, nodes inside
    it but outside the hull take the nearest sounding's depth and nodes outside it are land.
    """
    pts = soundings.xy
    if boundary is not None:
        rings = boundary.local_rings(LocalFrame(soundings.datum))
        ring_pts = np.vstack(rings)
        lo, hi = ring_pts.min(axis=0), ring_pts.max(axis=0)
    else:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    (xmin, ymin), (xmax, ymax) = lo, hi
    if not (xmax > xmin and ymax > ymin):
        raise WorldError(f"{path}: soundings span no area (all on one line)")
    if site.cell_m is not None:
        spacing = site.cell_m
    else:
        spacing = max(math.sqrt((xmax - xmin) * (ymax - ymin) / len(pts)), max(xmax - xmin, ymax - ymin) / 500.0)
    nodes = ((xmax - xmin) / spacing + 1) * ((ymax - ymin) / spacing + 1)
    if nodes > site.max_nodes:
        spacing *= math.sqrt(nodes / site.max_nodes) * 1.001
        log.warning("%s: gridded at %.3g m to keep at most site.max_nodes = %d nodes", path, spacing,
                    site.max_nodes)
    gx = xmin + spacing * np.arange(int((xmax - xmin) / spacing) + 1)
    gy = ymin + spacing * np.arange(int((ymax - ymin) / spacing) + 1)
    if gx.size < 2 or gy.size < 2:
        raise WorldError(f"{path}: soundings too few to grid ({len(pts)} over "
                         f"{xmax - xmin:.1f} m x {ymax - ymin:.1f} m)")
    mx, my = np.meshgrid(gx, gy)
    try:
        depth = griddata(pts, soundings.depth, (mx, my), method=site.gridding)
    except (QhullError, ValueError) as exc:
        raise WorldError(f"{path}: cannot triangulate the soundings ({str(exc).splitlines()[0]})") from None
    if boundary is not None:
        gaps = ~np.isfinite(depth)
        _, nearest = cKDTree(pts).query(np.column_stack([mx[gaps], my[gaps]]))
        depth[gaps] = soundings.depth[nearest]
        depth[~inside_rings(rings, mx, my)] = np.nan
    return _bathymetry(path, gx, gy, depth)


def load_csv(path: str | Path, site: SiteConfig | None = None,
             boundary: Boundary | None = None) -> tuple[Bathymetry, Datum]:
    """Read and grid soundings (see the module docstring)."""
    path = Path(path)
    site = SiteConfig() if site is None else site
    soundings = read_soundings(path, site)
    return grid_soundings(path, soundings, site, boundary), soundings.datum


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
