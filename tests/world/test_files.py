"""Worlds from files and matplotlib's topobathy; evaluation grid; bad files fail clearly."""

import numpy as np
import pytest
from matplotlib import cbook

from asvsim.core.geo import Datum, LocalFrame
from asvsim.errors import WorldError
from asvsim.world import files as bio
from asvsim.world import lake
from asvsim.world.catalogue import EvalGrid, load_world
from asvsim.world.config import SiteConfig


def _grid_npz(path, **extra):
    x = np.linspace(-50, 50, 41)
    y = np.linspace(-30, 30, 25)
    gx, gy = np.meshgrid(x, y)
    depth = 5 + 0.05 * gx + 0.02 * gy ** 2 / 10
    depth[gy > 25] = np.nan                                  # a northern shore
    np.savez(path, depth=depth, x=x, y=y, **extra)
    return x, y, depth


def test_npz_world_round_trip_and_datum(tmp_path):
    p = tmp_path / "g.npz"
    x, y, depth = _grid_npz(p, lat0=np.float64(45.5), lon0=np.float64(-73.6))
    w = load_world(str(p))
    np.testing.assert_array_equal(w.bathymetry.depth, depth)
    np.testing.assert_array_equal(w.bathymetry.x, x)
    assert w.datum == Datum(45.5, -73.6)
    assert not w.bathymetry.in_water(0.0, 28.0)               # land is outside the geofence
    assert w.bathymetry.in_water(*w.default_start)


def test_npz_without_datum_uses_the_lake_site(tmp_path):
    p = tmp_path / "g.npz"
    _grid_npz(p)
    assert load_world(str(p)).datum == lake.DATUM


def test_csv_soundings_of_a_plane_are_gridded_exactly(tmp_path):
    # Linear interpolation reproduces a plane exactly inside the soundings' hull.
    g = np.random.default_rng(1)
    pts = g.uniform(0, 100, size=(400, 2))
    pts = np.vstack([pts, [[0, 0], [100, 0], [0, 100], [100, 100]]])
    depth = 3 + 0.04 * pts[:, 0] + 0.07 * pts[:, 1]
    p = tmp_path / "s.csv"
    p.write_text("x,y,depth\n" + "".join(f"{a:.17g},{b:.17g},{d:.17g}\n" for (a, b), d in zip(pts, depth)))
    w = load_world(str(p))
    b = w.bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    wet = np.isfinite(b.depth)
    assert wet.mean() > 0.95
    np.testing.assert_allclose(b.depth[wet], 3 + 0.04 * gx[wet] + 0.07 * gy[wet], atol=1e-9)
    # One node per sounding on average.
    assert b.depth.size == pytest.approx(len(pts), rel=0.15)


def _plane_rows(step=5):
    """Soundings of depth 3 + 0.04 x + 0.07 y on a 0..100 m lattice: (x, y, depth) rows."""
    return [(xv, yv, 3 + 0.04 * xv + 0.07 * yv) for xv in range(0, 101, step) for yv in range(0, 101, step)]


def test_csv_rows_without_depth_are_dropped_not_land(tmp_path, caplog):
    # Missing pings in the middle of the survey: no island appears, the plane is interpolated over them.
    rows = ["x,y,depth"] + [f"{x},{y}," + ("" if 40 <= x <= 60 and 40 <= y <= 60 else f"{d:.17g}")
                            for x, y, d in _plane_rows()]
    p = tmp_path / "s.csv"
    p.write_text("\n".join(rows) + "\n")
    with caplog.at_level("INFO", logger="asvsim.world.files"):
        b = load_world(str(p)).bathymetry
    assert "25 of 441 soundings have no depth" in caplog.text
    gx, gy = np.meshgrid(b.x, b.y)
    wet = np.isfinite(b.depth)
    assert wet.all()
    np.testing.assert_allclose(b.depth, 3 + 0.04 * gx + 0.07 * gy, atol=1e-9)


def test_csv_in_lat_lon_is_gridded_in_the_local_frame(tmp_path):
    # ENU soundings of a plane, written as lat/lon about a datum; read back, the plane is exact.
    datum = Datum(45.0, 10.0)
    pts = np.array(_plane_rows(), dtype=float)
    pts[:, :2] -= 50.0                                   # centred on the datum
    lat, lon, _ = LocalFrame(datum).to_geodetic(pts[:, 0], pts[:, 1], np.zeros(len(pts)))
    p = tmp_path / "ll.csv"
    p.write_text("time,lat,lon,depth\n" + "".join(f"0,{a:.17g},{o:.17g},{d:.17g}\n" for a, o, d in zip(lat, lon, pts[:, 2])))
    centre = load_world(str(p)).datum                    # the centre of the lat/lon box (1e-8 deg ~ 1 mm)
    assert (centre.lat0, centre.lon0) == pytest.approx((45.0, 10.0), abs=1e-8)
    b = load_world(str(p), site=SiteConfig(datum=(45.0, 10.0))).bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    wet = np.isfinite(b.depth)
    assert wet[(abs(gx) < 48) & (abs(gy) < 48)].all()    # the hull's edge nodes may fall either side
    np.testing.assert_allclose(b.depth[wet], (3 + 0.04 * (gx + 50) + 0.07 * (gy + 50))[wet], atol=1e-6)


def test_csv_in_a_projected_crs_with_named_columns(tmp_path):
    from pyproj import Transformer

    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32632", always_xy=True)
    datum = Datum(45.0, 10.0)
    pts = np.array(_plane_rows(10), dtype=float)
    lat, lon, _ = LocalFrame(datum).to_geodetic(pts[:, 0], pts[:, 1], np.zeros(len(pts)))
    east, north = to_utm.transform(lon, lat)
    p = tmp_path / "utm.csv"
    p.write_text("E,N,Z\n" + "".join(f"{e:.17g},{n:.17g},{-d:.17g}\n" for e, n, d in zip(east, north, pts[:, 2])))
    site = SiteConfig(crs="EPSG:32632", columns=("E", "N", "Z"), datum=(45.0, 10.0))
    b = load_world(str(p), site=site).bathymetry          # Z is elevation: "auto" flips it
    gx, gy = np.meshgrid(b.x, b.y)
    wet = np.isfinite(b.depth)
    np.testing.assert_allclose(b.depth[wet], (3 + 0.04 * gx + 0.07 * gy)[wet], atol=1e-6)


def test_boundary_makes_land_and_islands(tmp_path):
    from tests.world.test_boundary import FRAME, lake_rings, write_geojson

    rings = lake_rings(outer_m=60.0, island_m=10.0)       # lake +-60 m, island at (30, 0) +-10 m
    pts = np.array(_plane_rows(), dtype=float)
    pts[:, :2] = (pts[:, :2] - 50.0) * 0.8                # soundings over +-40 m only
    lat, lon, _ = FRAME.to_geodetic(pts[:, 0], pts[:, 1], np.zeros(len(pts)))
    p = tmp_path / "s.csv"
    p.write_text("lat,lon,depth\n" + "".join(f"{a:.17g},{o:.17g},{d:.17g}\n" for a, o, d in zip(lat, lon, pts[:, 2])))
    bpath = write_geojson(tmp_path / "lake.geojson", rings)
    w = load_world(str(p), site=SiteConfig(boundary=str(bpath), datum=(FRAME.datum.lat0, FRAME.datum.lon0)))
    b = w.bathymetry
    assert w.boundary is not None
    assert not b.in_water(30.0, 0.0)                       # the island
    assert b.in_water(-50.0, 0.0)                          # beyond the soundings' hull, inside the lake
    # There the nearest sounding's depth: the hull's west edge at x = -40 m, y = 0.
    assert b.depth_at(-50.0, 0.0) == pytest.approx(3 + 0.04 * 0 + 0.07 * 50, abs=0.3)
    assert not b.in_water(-70.0, 0.0)                      # outside the lake


def test_nearest_gridding_takes_the_nearest_sounding(tmp_path):
    g = np.random.default_rng(5)
    pts = g.uniform(0, 60, size=(50, 2))
    depth = g.uniform(1, 9, size=50)
    p = tmp_path / "s.csv"
    p.write_text("x,y,depth\n" + "".join(f"{a:.17g},{b:.17g},{d:.17g}\n" for (a, b), d in zip(pts, depth)))
    b = load_world(str(p), site=SiteConfig(gridding="nearest", cell_m=2.0)).bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    d2 = (gx.ravel()[:, None] - pts[None, :, 0]) ** 2 + (gy.ravel()[:, None] - pts[None, :, 1]) ** 2
    np.testing.assert_array_equal(b.depth.ravel(), depth[np.argmin(d2, axis=1)])     # brute force


@pytest.mark.parametrize("text,match", [
    ("lat,lon,depth\n45,10,3\n45.001,10,3\n95,10.001,3\n", r"line 4: lat 95, lon 10.001 out of range"),
    ("lat,lon,depth\n45,10,3\n45,200,3\n", r"line 3: lat 45, lon 200 out of range"),
    ("a,b,c\n1,2,3\n", "header must have lat,lon,depth or x,y,depth"),
])
def test_bad_soundings_name_the_line(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(WorldError, match=match):
        load_world(str(p))


def test_topobathy_is_a_lake_sized_crop_of_the_sample():
    w = load_world("topobathy")
    b = w.bathymetry
    xmin, xmax, ymin, ymax = b.bounds
    assert xmax - xmin == pytest.approx(bio.TOPOBATHY_WIDTH_M, abs=lake.SPACING_M)
    assert 150 < ymax - ymin < 190                      # isotropic scaling of a ~square crop
    wet = np.isfinite(b.depth)
    assert 0.3 < wet.mean() < 0.8                       # both land and water
    assert np.nanmax(b.depth) <= lake.MAX_DEPTH_M + 1e-9
    assert np.nanmax(b.depth) > 0.9 * lake.MAX_DEPTH_M
    # Land/water follow the source: map each source node to the world and compare.
    src = np.asarray(cbook.get_sample_data("topobathy.npz")["topo"], float)[bio.TOPOBATHY_ROWS, bio.TOPOBATHY_COLS]
    ny, nx = src.shape
    xs = xmin + np.linspace(0.0, bio.TOPOBATHY_WIDTH_M, nx)   # the source nodes, in world metres
    ys = np.linspace(ymin, ymax, ny)                            # (to within one 1.5 m cell)
    agree = []
    for j in range(1, ny - 1):
        for i in range(1, nx - 1):
            if np.all(src[j - 1:j + 2, i - 1:i + 2] < bio.TOPOBATHY_LAND_ELEVATION_M):
                agree.append(bool(b.in_water(xs[i], ys[j])))
            elif src[j, i] >= bio.TOPOBATHY_LAND_ELEVATION_M:
                agree.append(not bool(b.in_water(xs[i], ys[j])))
    assert np.mean(agree) > 0.97
    # Depth ordering survives the scaling: deepest world point is near the deepest source node.
    js, is_ = np.unravel_index(np.argmax(np.where(src < 0, -src, 0)), src.shape)
    assert b.depth_at(xs[is_], ys[js]) > 0.9 * lake.MAX_DEPTH_M


def test_eval_grid_stride_and_values():
    b = lake.make_lake()
    grid = EvalGrid.of(b, 2048)
    assert grid.mask.size <= 2048
    assert EvalGrid.of(b, 4 * grid.mask.size).stride < grid.stride   # smallest stride that fits
    np.testing.assert_array_equal(grid.values(b), b.depth_at(grid.points[:, 0], grid.points[:, 1]))
    m = grid.to_map(grid.values(b))
    np.testing.assert_array_equal(m, b.depth[::grid.stride, ::grid.stride])


@pytest.mark.parametrize("content, message", [
    (b"not a zip at all", "not a readable .npz"),
])
def test_malformed_npz(tmp_path, content, message):
    p = tmp_path / "bad.npz"
    p.write_bytes(content)
    _fails_naming_file(p, message)


@pytest.mark.parametrize("arrays, message", [
    (dict(x=np.arange(3.0), y=np.arange(2.0)), "missing array 'depth'"),
    (dict(depth=np.full((2, 3), np.nan), x=np.arange(3.0), y=np.arange(2.0)), "all NaN"),
    (dict(depth=np.ones((3, 2)), x=np.arange(3.0), y=np.arange(2.0)), "shape"),
    (dict(depth=-np.ones((2, 3)), x=np.arange(3.0), y=np.arange(2.0)), "negative"),
    (dict(depth=np.ones((2, 3)), x=np.array([0.0, 2.0, 1.0]), y=np.arange(2.0)), "increasing"),
    (dict(depth=np.ones((2, 3)), x=np.arange(3.0), y=np.arange(2.0), lat0=1.0), "lat0"),
    (dict(depth=np.ones((2, 3)), x=np.arange(3.0), y=np.arange(2.0), lat0=95.0, lon0=0.0), "lat0"),
    (dict(depth=np.array([["a", "b", "c"], ["d", "e", "f"]]), x=np.arange(3.0), y=np.arange(2.0)), "real numbers"),
    (dict(depth=np.ones((2, 3)) + 1j, x=np.arange(3.0), y=np.arange(2.0)), "'depth' must hold real numbers"),
])
def test_bad_npz_names_the_problem(tmp_path, arrays, message):
    p = tmp_path / "bad.npz"
    np.savez(p, **arrays)
    _fails_naming_file(p, message)


def _fails_naming_file(path, message):
    with pytest.raises(WorldError, match=message) as info:
        load_world(str(path))
    assert path.name in str(info.value)


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    ("a,b,c\n1,2,3\n", "header"),
    ("x,y,depth\n1,2\n", "line 2"),
    ("x,y,depth\n1,2,deep\n", "line 2: not a number"),
    ("x,y,depth\n0,0,1\n1,0,nan\n0,1,nan\n", "at least 3"),
    ("x,y,depth\n0,0,1\n1,1,1\n2,2,1\n3,3,1\n", "triangulate|no area"),
    ("x,y,depth\n0,0,1\n1,0,1\ninf,1,1\n", "finite"),
])
def test_bad_csv_names_the_problem(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    _fails_naming_file(p, message)


@pytest.mark.parametrize("spec, message", [
    ("sea", "unknown world"),
    ("lake:abc", "seed"),
    ("dynamic:-1", "seed"),
    ("/no/such/file.npz", "not found"),
    ("/no/such/file.csv", "not found"),
    ("", "non-empty"),
])
def test_bad_world_names(spec, message):
    with pytest.raises(WorldError, match=message):
        load_world(spec)


def test_start_on_land_is_refused(tmp_path):
    p = tmp_path / "g.npz"
    _grid_npz(p)
    w = load_world(str(p))
    with pytest.raises(WorldError, match="on land"):
        w.check_start((0.0, 28.0))
    with pytest.raises(WorldError, match="on land or outside"):
        w.check_start((500.0, 0.0))
    with pytest.raises(WorldError, match="two finite"):
        w.check_start((np.nan, 0.0))


def test_csv_with_a_byte_order_mark_reads_as_without(tmp_path):
    """Spreadsheet programs write a UTF-8 byte-order mark before the header; it is not part of
    the first column's name."""
    text = "x,y,depth\n" + "".join(f"{x},{y},{d!r}\n" for x, y, d in _plane_rows(10))
    plain, marked = tmp_path / "plain.csv", tmp_path / "marked.csv"
    plain.write_text(text, encoding="utf-8")
    marked.write_text(text, encoding="utf-8-sig")
    assert marked.read_bytes().startswith(b"\xef\xbb\xbf")
    a, b = bio.read_soundings(plain), bio.read_soundings(marked)
    np.testing.assert_array_equal(a.xy, b.xy)
    np.testing.assert_array_equal(a.depth, b.depth)


@pytest.mark.parametrize("name", ["grid.npz", "soundings.csv"])
def test_a_folder_given_as_a_world_file_is_named_a_folder(tmp_path, name):
    (tmp_path / name).mkdir()
    with pytest.raises(WorldError, match=f"{name}: is a folder, not a"):
        load_world(str(tmp_path / name))
    with pytest.raises(WorldError, match="missing.npz: bathymetry file not found"):
        load_world(str(tmp_path / "missing.npz"))
