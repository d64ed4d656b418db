"""Small worlds of a user's own lake for the mission tests: a UTM GeoTIFF bowl, a boundary GeoJSON."""

import json

import numpy as np

UTM33 = "EPSG:32633"
#: The raster's north-west corner [m, UTM 33N] and pixel [m]: 50 x 40 px of 3 m (150 m x 120 m).
E0, N0, PIXEL, COLS, ROWS = 500_000.0, 5_000_000.0, 3.0, 50, 40


def bowl_depth(de, dn):
    """Depth [m] of the bowl lake at (de, dn) [m] from the raster's centre; <= 0 is land."""
    return 8.0 * (1.0 - (de / 70.0) ** 2 - (dn / 55.0) ** 2) + 0.02 * de


def write_utm_lake(path):
    """The bowl as a float32 GeoTIFF in UTM 33N, land as nodata."""
    import rasterio
    from rasterio.transform import from_origin

    cx = PIXEL * (np.arange(COLS) + 0.5) - PIXEL * COLS / 2
    cy = PIXEL * ROWS / 2 - PIXEL * (np.arange(ROWS) + 0.5)
    gx, gy = np.meshgrid(cx, cy)
    depth = bowl_depth(gx, gy)
    depth[depth <= 0.3] = -9999.0
    with rasterio.open(path, "w", driver="GTiff", height=ROWS, width=COLS, count=1, dtype="float32",
                       crs=UTM33, transform=from_origin(E0, N0, PIXEL, PIXEL), nodata=-9999.0) as dst:
        dst.write(depth.astype("float32"), 1)
    return path


def write_polygon_geojson(path, rings_latlon):
    """A GeoJSON Polygon of (lat, lon) rings (outer first, then holes)."""
    coords = [[[float(lon), float(lat)] for lat, lon in np.vstack([r, r[:1]])] for r in rings_latlon]
    path.write_text(json.dumps({"type": "Polygon", "coordinates": coords}))
    return path
