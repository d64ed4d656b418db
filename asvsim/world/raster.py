"""Bathymetry rasters in any CRS (GeoTIFF, BAG, netCDF, gridded XYZ) onto a local ENU grid.

Read through rasterio (GDAL; the ``field`` extra, imported here only) and reprojected with
pyproj. The steps:

1. The raster's CRS (or ``site.crs`` for a file that declares none, such as XYZ); neither is
   an error. Band 1 is read; nodata (and NaN) cells are land.
2. Vertical sign: ``site.vertical`` "depth" (positive down), "elevation" (positive up, depth =
   -value) or "auto" (elevation when more than half of the valid cells are <= 0). Cells whose
   depth is negative (above the water surface) are land too.
3. Datum: ``site.datum``, else the centre of the raster's extent.
4. The ENU grid covers the raster's footprint (its outline of pixel centres, projected); its
   spacing is ``site.cell_m``, else the raster's own pixel size in metres at the centre (the
   smaller of the two), coarsened so the grid has at most ``site.max_nodes`` nodes (a warning
   says so). Rows and columns with no water are trimmed.
5. Each ENU node is projected back into the raster (ENU -> WGS84 -> raster CRS -> pixel) and
   the depth interpolated **bilinearly** between the four surrounding pixel centres; a node
   whose four pixels are not all water is land (the shoreline moves inward by at most one
   pixel), as is a node outside the raster. Bilinear interpolation reproduces a field linear in
   the raster's own coordinates exactly.

Every error is a WorldError naming the file.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from asvsim.core.geo import Datum, LocalFrame
from asvsim.errors import WorldError
from asvsim.world.bathymetry import Bathymetry
from asvsim.world.config import SiteConfig

log = logging.getLogger(__name__)

#: File name endings read as rasters.
RASTER_SUFFIXES = (".tif", ".tiff", ".bag", ".nc", ".xyz")
#: Points per edge of the raster's outline when its footprint is projected to ENU.
_OUTLINE_POINTS = 64


def is_raster(spec: str) -> bool:
    """Whether the world ``spec`` names a raster file (by its ending)."""
    return spec.lower().endswith(RASTER_SUFFIXES)


def import_rasterio():
    """rasterio, or a WorldError saying which extra installs it."""
    try:
        import rasterio
    except ImportError:
        raise WorldError("reading or writing rasters needs rasterio: pip install 'asvsim[field]'") from None
    return rasterio


def vertical_is_elevation(values: np.ndarray, vertical: str) -> bool:
    """Whether finite ``values`` are elevations (positive up) under the ``vertical`` option."""
    if vertical == "auto":
        finite = values[np.isfinite(values)]
        return bool(np.mean(finite <= 0) > 0.5)
    return vertical == "elevation"


def to_depth(values: np.ndarray, vertical: str) -> np.ndarray:
    """Depth [m, positive down] from file values: sign per ``vertical``, above-surface cells NaN (land)."""
    depth = -values if vertical_is_elevation(values, vertical) else values.astype(float)
    return np.where(depth >= 0, depth, np.nan)


def _apply(transform, col, row) -> tuple[np.ndarray, np.ndarray]:
    """The affine ``transform`` applied to pixel coordinates (col, row) (arrays broadcast)."""
    col, row = np.asarray(col, dtype=float), np.asarray(row, dtype=float)
    return (transform.a * col + transform.b * row + transform.c,
            transform.d * col + transform.e * row + transform.f)


def _read_band(path: Path, site: SiteConfig):
    """(values (rows, cols) float with NaN for nodata, affine transform, pyproj CRS)."""
    rasterio = import_rasterio()
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        with rasterio.open(path) as src:
            band = src.read(1, masked=True)
            transform, crs = src.transform, src.crs
    except rasterio.errors.RasterioError as exc:
        raise WorldError(f"{path}: not a readable raster ({exc})") from None
    text = site.crs if site.crs is not None else (crs.to_wkt() if crs is not None else None)
    if text is None:
        raise WorldError(f"{path}: the raster has no CRS (give site.crs, e.g. \"EPSG:32633\")")
    try:
        pcrs = CRS.from_user_input(text)
    except CRSError as exc:
        raise WorldError(f"{path}: bad CRS {text[:60]!r} ({exc})") from None
    values = np.ma.filled(band.astype(float), np.nan)
    if not np.isfinite(values).any():
        raise WorldError(f"{path}: every cell is nodata (no water)")
    return values, transform, pcrs


def _enu_axes(path: Path, footprint: np.ndarray, cell: float, max_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Evenly spaced ENU axes over ``footprint`` (k, 2) [m], spacing ``cell`` coarsened to fit ``max_nodes``."""
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    span = hi - lo
    nodes = (span[0] / cell + 1) * (span[1] / cell + 1)
    if nodes > max_nodes:
        coarse = cell * math.sqrt(nodes / max_nodes) * 1.001
        log.warning("%s: a %.3g m grid would have %d nodes (> site.max_nodes = %d): resampled at %.3g m",
                    path, cell, int(nodes), max_nodes, coarse)
        cell = coarse
    nx, ny = int(span[0] / cell) + 1, int(span[1] / cell) + 1
    if nx < 2 or ny < 2:
        raise WorldError(f"{path}: the raster spans {span[0]:.3g} m x {span[1]:.3g} m, less than two "
                         f"{cell:.3g} m cells (give a smaller site.cell_m)")
    return lo[0] + cell * np.arange(nx), lo[1] + cell * np.arange(ny)


def load_raster(path: str | Path, site: SiteConfig | None = None) -> tuple[Bathymetry, Datum]:
    """A raster bathymetry resampled onto a local ENU grid (see the module docstring)."""
    from pyproj import Transformer

    path = Path(path)
    site = SiteConfig() if site is None else site
    if not path.is_file():
        raise WorldError(f"{path}: raster file not found")
    values, transform, crs = _read_band(path, site)
    depth = to_depth(values, site.vertical)
    if not np.isfinite(depth).any():
        raise WorldError(f"{path}: no cell is below the water surface under site.vertical = {site.vertical!r}")
    rows, cols = depth.shape
    to_wgs = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    # The outline of pixel centres, in the raster's CRS (pixel (c, r)'s centre is at (c + .5, r + .5)).
    t = np.linspace(0.0, 1.0, _OUTLINE_POINTS)
    c = np.concatenate([t * (cols - 1), np.full_like(t, cols - 1), (1 - t) * (cols - 1), np.zeros_like(t)])
    r = np.concatenate([np.zeros_like(t), t * (rows - 1), np.full_like(t, rows - 1), (1 - t) * (rows - 1)])
    ox, oy = _apply(transform, c + 0.5, r + 0.5)
    if site.datum is not None:
        datum = Datum(*site.datum)
    else:
        cx, cy = _apply(transform, cols / 2.0, rows / 2.0)
        lon0, lat0 = to_wgs.transform(cx, cy)
        try:
            datum = Datum(lat0=float(lat0), lon0=float(lon0))
        except ValueError as exc:
            raise WorldError(f"{path}: the raster's centre is no place on Earth ({exc}); is its CRS right?") from None
    frame = LocalFrame(datum)
    lon, lat = to_wgs.transform(ox, oy)
    e, n, _ = frame.to_enu(lat, lon, np.zeros_like(lat))
    footprint = np.column_stack([e, n])
    if not np.all(np.isfinite(footprint)):
        raise WorldError(f"{path}: the raster's outline does not project to the local frame; is its CRS right?")
    cell = site.cell_m if site.cell_m is not None else _native_cell(transform, to_wgs, frame, rows, cols)
    gx, gy = _enu_axes(path, footprint, cell, site.max_nodes)
    mx, my = np.meshgrid(gx, gy)
    nlat, nlon, _ = frame.to_geodetic(mx.ravel(), my.ravel(), np.zeros(mx.size))
    px, py = to_wgs.transform(nlon, nlat, direction="INVERSE")
    col, row = _apply(~transform, px, py)
    pixels = Bathymetry(np.arange(cols, dtype=float), np.arange(rows, dtype=float), depth, name=path.name)
    grid = pixels.depth_at(np.asarray(col) - 0.5, np.asarray(row) - 0.5).reshape(mx.shape)
    return _trimmed(path, gx, gy, grid), datum


def _native_cell(transform, to_wgs, frame: LocalFrame, rows: int, cols: int) -> float:
    """The raster's pixel size [m] at its centre: the smaller of its two sides, measured in ENU."""
    c, r = cols / 2.0, rows / 2.0
    x, y = _apply(transform, [c, c + 1, c], [r, r, r + 1])
    lon, lat = to_wgs.transform(x, y)
    e, n, _ = frame.to_enu(lat, lon, np.zeros(3))
    return float(min(np.hypot(e[1] - e[0], n[1] - n[0]), np.hypot(e[2] - e[0], n[2] - n[0])))


def _trimmed(path: Path, gx: np.ndarray, gy: np.ndarray, depth: np.ndarray) -> Bathymetry:
    """The grid without its rows and columns that hold no water (at least 2 of each kept)."""
    wet = np.isfinite(depth)
    if not wet.any():
        raise WorldError(f"{path}: no water node on the local grid (the raster's water is finer than the grid)")
    cols = np.flatnonzero(wet.any(axis=0))
    rows = np.flatnonzero(wet.any(axis=1))
    i0, i1 = cols[0], max(cols[-1], cols[0] + 1)
    j0, j1 = rows[0], max(rows[-1], rows[0] + 1)
    i1, j1 = min(i1, gx.size - 1), min(j1, gy.size - 1)
    i0, j0 = min(i0, i1 - 1), min(j0, j1 - 1)
    return Bathymetry(gx[i0:i1 + 1], gy[j0:j1 + 1], depth[j0:j1 + 1, i0:i1 + 1], name=path.name)
