"""How a user's own lake is read: raster and soundings options, the datum, the boundary.

A plain config class (no numpy, rasterio or pyproj at import), held by TrialConfig as ``site``.
"""

from __future__ import annotations

from dataclasses import field

from asvsim.core.config import bounds, config_class, dotted_key
from asvsim.errors import ConfigError

#: Vertical conventions of a raster or soundings file: detect, or say which it is.
VERTICAL_CHOICES = ("auto", "depth", "elevation")
#: How soundings are gridded (scipy.interpolate.griddata's methods).
GRIDDING_CHOICES = ("linear", "cubic", "nearest")


@config_class
class SiteConfig:
    """Options for worlds read from the user's files (``.tif``/``.bag``/``.nc``/``.xyz``/``.csv``/``.npz``).

    datum: (lat0, lon0) [deg] of the local ENU frame; None: the file's own (a raster's
    centre, an ``.npz``'s lat0/lon0, the centre of lat/lon soundings; else the paper's site).
    crs: the CRS of coordinates a file does not declare (a gridded ``.xyz``; ``x,y`` soundings
    in a projected CRS), e.g. "EPSG:32633"; None: a raster's own CRS, soundings' ``x,y`` in
    local metres. A raster with neither is an error.
    vertical: "depth" (positive down), "elevation" (positive up: depth = -value) or "auto"
    (elevation when most valid values are <= 0, as a lake-bed elevation below the surface is).
    cell_m: grid spacing [m] of the local ENU grid; None: a raster's own pixel size, or
    sqrt(area / n) for soundings (one node per sounding on average).
    gridding: how soundings are interpolated onto the grid: "linear" (on their Delaunay
    triangulation, the default), "cubic" (Clough-Tocher) or "nearest" (the nearest sounding; it
    has no hull, so land then comes from the boundary alone).
    max_nodes: cap on the ENU grid's nodes; a finer grid is coarsened to fit (logged).
    columns: CSV column names (east-or-lon, north-or-lat, depth); None: ``lat,lon,depth``
    when the header has them, else ``x,y,depth``.
    boundary: a GeoJSON polygon (holes are islands) or a QGroundControl ``.plan`` geofence
    (``geoFence.polygons``, inclusion polygons): everything outside it is land, so it is the
    trial's geofence too. None: soundings' land is outside their convex hull.
    """

    datum: tuple[float, float] | None = None
    crs: str | None = None
    vertical: str = field(default="auto", metadata=bounds(choices=VERTICAL_CHOICES))
    cell_m: float | None = field(default=None, metadata=bounds(gt=0))
    gridding: str = field(default="linear", metadata=bounds(choices=GRIDDING_CHOICES))
    max_nodes: int = field(default=250_000, metadata=bounds(ge=16))
    columns: tuple[str, str, str] | None = None
    boundary: str | None = None

    def __post_init__(self) -> None:
        if self.datum is not None:
            lat, lon = self.datum
            if not (-90.0 < lat < 90.0 and -180.0 <= lon <= 180.0):
                raise ConfigError(f"{dotted_key(self, 'datum')}: ({lat}, {lon}) is not a latitude in "
                                  "(-90, 90) and a longitude in [-180, 180] degrees")
