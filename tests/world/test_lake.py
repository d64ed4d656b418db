"""The default lake, its seeded variants and the dynamic lake: geometry, depths, features, seeds."""

import numpy as np
import pytest
from pyproj import Geod
from scipy.ndimage import gaussian_filter, minimum_filter

from asvsim.world import lake
from asvsim.core.geo import LocalFrame
from asvsim.world.catalogue import load_world

GEOD = Geod(ellps="WGS84")


def test_lake_spans_the_papers_box_measured_geodesically():
    # Independent of the ENU conversion: geodesic lengths of the box's mid-lines.
    (lat_s, lat_n), (lon_w, lon_e) = lake.LAT_RANGE, lake.LON_RANGE
    lat_c, lon_c = lake.DATUM.lat0, lake.DATUM.lon0
    _, _, width = GEOD.inv(lon_w, lat_c, lon_e, lat_c)
    _, _, height = GEOD.inv(lon_c, lat_s, lon_c, lat_n)
    b = lake.make_lake()
    xmin, xmax, ymin, ymax = b.bounds
    assert xmax - xmin == pytest.approx(width, abs=lake.SPACING_M)
    assert ymax - ymin == pytest.approx(height, abs=lake.SPACING_M)
    assert 160 < height < 175 and 175 < width < 190   # "about 170 m x 165 m"
    # The grid's corners map back inside the box (datum at its centre).
    lat, lon, _ = LocalFrame(lake.DATUM).to_geodetic([xmin, xmax], [ymin, ymax], [0.0, 0.0])
    assert lat_s - 1e-5 <= lat[0] < lat[1] <= lat_n + 1e-5
    assert lon_w - 1e-5 <= lon[0] < lon[1] <= lon_e + 1e-5


def test_lake_depths_all_water_up_to_19_m():
    b = lake.make_lake()
    assert np.all(np.isfinite(b.depth))
    assert b.depth.max() == pytest.approx(lake.MAX_DEPTH_M)
    assert b.depth.min() >= lake.MIN_DEPTH_M * lake.MAX_DEPTH_M / b.depth.max() - 1e-9
    assert b.dx == pytest.approx(lake.SPACING_M) and b.dy == pytest.approx(lake.SPACING_M)


@pytest.mark.parametrize("seed", [None, 0, 1, 6, 7, 14])
def test_three_shallow_areas_west_and_the_deep_area_east(seed):
    b = lake.make_lake(seed)
    gx, _ = np.meshgrid(b.x, b.y)
    smooth = gaussian_filter(b.depth, 3, mode="nearest")   # look past the roughness
    window = int(round(20 / lake.SPACING_M))
    minima = (smooth == minimum_filter(smooth, size=window, mode="nearest")) & (smooth < np.median(smooth) - 3.5)
    minima[:3, :] = minima[-3:, :] = minima[:, :3] = minima[:, -3:] = False   # edge artefacts
    assert minima.sum() == 3
    assert np.all(gx[minima] < 0), "every shallow area lies on the west side"
    j, i = np.unravel_index(np.argmax(smooth), smooth.shape)
    assert b.x[i] > 0, "the deepest area lies on the east side"
    assert smooth[j, i] > np.median(smooth) + 4


def test_small_scale_roughness_is_present_and_small():
    b = lake.make_lake()
    residual = b.depth - gaussian_filter(b.depth, 4.0 / lake.SPACING_M * 2)
    assert 0.05 < residual.std() < 1.0


def test_seeded_variants_are_reproducible_and_distinct():
    a1, a2, c = lake.make_lake(3), lake.make_lake(3), lake.make_lake(4)
    np.testing.assert_array_equal(a1.depth, a2.depth)
    assert np.mean((a1.depth - c.depth) ** 2) > 0.1
    assert np.mean((a1.depth - lake.make_lake().depth) ** 2) > 0.1


def test_world_names_for_the_lake():
    w = load_world("lake:5")
    np.testing.assert_array_equal(w.bathymetry.depth, lake.make_lake(5).depth)
    assert w.datum == lake.DATUM
    np.testing.assert_allclose(w.default_start, [0.0, 0.0])   # the paper starts mid-lake


def test_reflect_keeps_drifting_features_inside():
    for v in np.linspace(-500, 500, 101):
        r = lake._reflect(v, -10.0, 20.0)
        assert -10.0 <= r <= 20.0
    assert lake._reflect(25.0, -10.0, 20.0) == pytest.approx(15.0)
    assert lake._reflect(-12.0, -10.0, 20.0) == pytest.approx(-8.0)


def test_dynamic_world_is_piecewise_static_with_period_k():
    k = 50
    w = load_world("dynamic:2", dynamic_period_samples=k)
    assert w.dynamic
    f0 = w.truth(0).depth
    np.testing.assert_array_equal(w.truth(k - 1).depth, f0)          # static within a frame
    f1 = w.truth(k).depth
    assert np.mean((f1 - f0) ** 2) > 1e-3                             # changes at the boundary
    np.testing.assert_array_equal(w.truth(2 * k - 1).depth, f1)
    # Frame 0 is the seeded lake itself; frames are reproducible.
    np.testing.assert_allclose(f0, lake.make_lake(2).depth, rtol=1e-12)
    np.testing.assert_array_equal(load_world("dynamic:2", dynamic_period_samples=k).truth(3 * k).depth,
                                  w.truth(3 * k).depth)


def test_dynamic_frames_drift_further_from_the_first_over_time():
    frames = [lake.make_dynamic_frame(0, n).depth for n in range(0, 9, 2)]
    drift = [np.mean((f - frames[0]) ** 2) for f in frames[1:]]
    assert drift[0] > 0 and drift[-1] > drift[0]


def test_bad_frame_index():
    with pytest.raises(ValueError, match="frame"):
        lake.drifted_layout(0, -1)
