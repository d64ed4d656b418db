"""Rasters in any CRS: written with rasterio itself, loaded onto the ENU grid, checked against the values written.

The expected value at each ENU node is computed on an independent path: ENU -> ECEF by the
tangent-plane rotation at the datum (written out here), ECEF -> the raster's CRS by pyproj,
then the analytic field that was written. A field linear in the raster's coordinates is
reproduced exactly by bilinear interpolation, so the tolerance is float round-off (1e-6 m).
"""

import numpy as np
import pytest
from pyproj import Transformer

from asvsim.errors import WorldError
from asvsim.world.catalogue import load_world
from asvsim.world.config import SiteConfig

rasterio = pytest.importorskip("rasterio")
from rasterio.transform import from_origin

UTM33 = "EPSG:32633"
E0, N0 = 500_000.0, 5_000_000.0       # the UTM raster's north-west corner [m]
PIXEL = 5.0                           # its pixel size [m]


def write_raster(path, values, crs, transform, nodata=None):
    with rasterio.open(path, "w", driver="GTiff", height=values.shape[0], width=values.shape[1], count=1,
                       dtype="float64", crs=crs, transform=transform, nodata=nodata) as dst:
        dst.write(values, 1)


def enu_to_crs(datum, x, y, crs):
    """ENU (x, y, up = 0) [m] about ``datum`` -> the CRS's (X, Y), via ECEF and the ENU rotation."""
    lat, lon = np.radians(datum.lat0), np.radians(datum.lon0)
    to_ecef = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    origin = np.array(to_ecef.transform(datum.lon0, datum.lat0, 0.0))
    east = np.array([-np.sin(lon), np.cos(lon), 0.0])
    north = np.array([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)])
    ecef = origin + np.multiply.outer(x, east) + np.multiply.outer(y, north)
    to_geo = Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
    lon_d, lat_d, _ = to_geo.transform(ecef[..., 0], ecef[..., 1], ecef[..., 2])
    return Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon_d, lat_d)


def utm_raster(path, nodata_block=True):
    """A 30 x 40 px UTM raster of depth 2 + 0.01 dE + 0.02 dN [m], a nodata block in its north-east."""
    rows, cols = 30, 40
    cx = E0 + PIXEL * (np.arange(cols) + 0.5)
    cy = N0 - PIXEL * (np.arange(rows) + 0.5)
    gx, gy = np.meshgrid(cx, cy)
    depth = 2.0 + 0.01 * (gx - E0) + 0.02 * (N0 - gy)
    if nodata_block:
        depth[:10, 30:] = -9999.0
    write_raster(path, depth, UTM33, from_origin(E0, N0, PIXEL, PIXEL), nodata=-9999.0)


def test_utm_raster_with_nodata_is_resampled_exactly(tmp_path):
    p = tmp_path / "utm.tif"
    utm_raster(p)
    w = load_world(str(p), site=SiteConfig(cell_m=4.0))
    b = w.bathymetry
    # The datum is the raster's centre.
    lon_c, lat_c = Transformer.from_crs(UTM33, "EPSG:4326", always_xy=True).transform(E0 + 100.0, N0 - 75.0)
    assert (w.datum.lat0, w.datum.lon0) == pytest.approx((lat_c, lon_c), abs=1e-9)
    assert b.dx == pytest.approx(4.0) and b.dy == pytest.approx(4.0)
    gx, gy = np.meshgrid(b.x, b.y)
    ue, un = enu_to_crs(w.datum, gx, gy, UTM33)
    # Pixel coordinates of every node; water where the 4 surrounding pixel centres are water.
    col, row = (ue - E0) / PIXEL - 0.5, (N0 - un) / PIXEL - 0.5
    inside = (col >= 0) & (col <= 39) & (row >= 0) & (row <= 29)
    in_block = (row < 10) & (col > 29)
    clear = inside & ~((row < 10 + 1e-6) & (col > 29 - 1 - 1e-6))     # stencil all water
    wet = np.isfinite(b.depth)
    assert clear.sum() > 0.7 * wet.size
    np.testing.assert_array_equal(wet[clear], True)
    np.testing.assert_allclose(b.depth[clear], 2.0 + 0.01 * (ue - E0)[clear] + 0.02 * (N0 - un)[clear], atol=1e-6)
    assert not wet[in_block].any()                                       # nodata is land
    assert not wet[~inside].any()                                        # off the raster is land


def test_geographic_elevation_raster_is_depth_and_exact(tmp_path):
    # Lake-bed elevation (negative below the surface) in EPSG:4326; "auto" must flip the sign.
    lon0, lat0, step = 10.0, 45.0, 2e-5
    rows, cols = 25, 30
    lons = lon0 + step * (np.arange(cols) + 0.5)
    lats = lat0 - step * (np.arange(rows) + 0.5)
    glon, glat = np.meshgrid(lons, lats)
    elevation = -(3.0 + 4e4 * (glon - lon0) + 8e4 * (lat0 - glat))
    p = tmp_path / "geo.tif"
    write_raster(p, elevation, "EPSG:4326", from_origin(lon0, lat0, step, step))
    w = load_world(str(p))
    b = w.bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    lon, lat = enu_to_crs(w.datum, gx, gy, "EPSG:4326")
    wet = np.isfinite(b.depth)
    assert wet.mean() > 0.7
    np.testing.assert_allclose(b.depth[wet], 3.0 + 4e4 * (lon[wet] - lon0) + 8e4 * (lat0 - lat[wet]), atol=1e-6)
    # The native pixel (2e-5 deg) is 1.57 m east-west and 2.22 m north-south at 45 deg: the smaller.
    assert b.dx == pytest.approx(1.574, abs=0.01)
    # Told it is depth, the same file has no water (all values negative).
    with pytest.raises(WorldError, match="below the water surface"):
        load_world(str(p), site=SiteConfig(vertical="depth"))


def test_size_cap_coarsens_the_grid(tmp_path, caplog):
    p = tmp_path / "utm.tif"
    utm_raster(p, nodata_block=False)
    b = load_world(str(p), site=SiteConfig(cell_m=1.0, max_nodes=2000)).bathymetry
    assert b.depth.size <= 2000
    assert "site.max_nodes" in caplog.text


def test_raster_without_crs_all_nodata_and_bad_files_fail_clearly(tmp_path):
    values = np.full((8, 8), 4.0)
    no_crs = tmp_path / "nocrs.tif"
    write_raster(no_crs, values, None, from_origin(0, 80, 10, 10))
    with pytest.raises(WorldError, match=r"nocrs\.tif: the raster has no CRS"):
        load_world(str(no_crs))
    # The same file with a CRS given loads.
    assert load_world(str(no_crs), site=SiteConfig(crs=UTM33)).bathymetry.depth.size > 0
    empty = tmp_path / "empty.tif"
    write_raster(empty, np.full((8, 8), -1.0), UTM33, from_origin(E0, N0, 5, 5), nodata=-1.0)
    with pytest.raises(WorldError, match=r"empty\.tif: every cell is nodata"):
        load_world(str(empty))
    junk = tmp_path / "junk.tif"
    junk.write_text("not a raster")
    with pytest.raises(WorldError, match=r"junk\.tif: not a readable raster"):
        load_world(str(junk))


def test_gridded_xyz_needs_a_crs_given(tmp_path):
    # GDAL's XYZ: "X Y Z" rows, row by row from the north; elevations (negative), no CRS in the file.
    xs, ys = E0 + 5.0 * np.arange(20), N0 - 5.0 * np.arange(15)
    p = tmp_path / "grid.xyz"
    p.write_text("X Y Z\n" + "".join(f"{x} {y} {-(3 + 0.01 * (x - E0))}\n" for y in ys for x in xs))
    with pytest.raises(WorldError, match=r"grid\.xyz: the raster has no CRS"):
        load_world(str(p))
    w = load_world(str(p), site=SiteConfig(crs=UTM33))
    b = w.bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    ue, _ = enu_to_crs(w.datum, gx, gy, UTM33)
    wet = np.isfinite(b.depth)
    assert wet.mean() > 0.7
    np.testing.assert_allclose(b.depth[wet], 3 + 0.01 * (ue[wet] - E0), atol=1e-6)
