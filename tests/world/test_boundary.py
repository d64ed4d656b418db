"""Lake boundaries: GeoJSON and .plan geofences, islands, point-in-polygon, bad polygons."""

import json

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from asvsim.core.geo import Datum, LocalFrame
from asvsim.errors import WorldError
from asvsim.world.boundary import inside_rings, read_boundary

LAT0, LON0 = 45.0, 10.0
FRAME = LocalFrame(Datum(LAT0, LON0))


def lake_rings(outer_m=100.0, island_m=20.0):
    """A square lake of half-side ``outer_m`` with a square island, as (lat, lon) rings."""
    def square(h, cx=0.0):
        e = np.array([-h, h, h, -h]) + cx
        n = np.array([-h, -h, h, h])
        lat, lon, _ = FRAME.to_geodetic(e, n, np.zeros(4))
        return np.column_stack([lat, lon])
    return square(outer_m), square(island_m, cx=30.0)


def write_geojson(path, rings):
    coords = [[[lon, lat] for lat, lon in np.vstack([r, r[:1]])] for r in rings]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": coords}}]}))
    return path


def write_plan_fence(path, rings):
    polys = [{"inclusion": k == 0, "polygon": r.tolist(), "version": 1} for k, r in enumerate(rings)]
    path.write_text(json.dumps({"fileType": "Plan", "geoFence": {"polygons": polys, "version": 2}}))
    return path


@pytest.mark.parametrize("writer,name", [(write_geojson, "lake.geojson"), (write_plan_fence, "lake.plan")])
def test_both_formats_give_the_lake_with_its_island(tmp_path, writer, name):
    rings = lake_rings()
    b = read_boundary(writer(tmp_path / name, rings))
    assert len(b.rings()) == 2
    np.testing.assert_allclose(b.rings()[0], rings[0], atol=1e-12)
    g = np.random.default_rng(0)
    x, y = g.uniform(-120, 120, 2000), g.uniform(-120, 120, 2000)
    expected = (np.maximum(abs(x), abs(y)) < 100) & ~((abs(x - 30) < 20) & (abs(y) < 20))
    margin = (abs(np.maximum(abs(x), abs(y)) - 100) > 0.5) & (abs(np.maximum(abs(x - 30), abs(y)) - 20) > 0.5)
    np.testing.assert_array_equal(b.contains(FRAME, x, y)[margin], expected[margin])


def test_even_odd_rule_matches_matplotlib_on_a_concave_polygon():
    g = np.random.default_rng(3)
    angles = np.sort(g.uniform(0, 2 * np.pi, 12))
    ring = np.column_stack([np.cos(angles), np.sin(angles)]) * g.uniform(0.3, 1.0, (12, 1))
    x, y = g.uniform(-1, 1, 3000), g.uniform(-1, 1, 3000)
    ours = inside_rings([ring], x, y)
    theirs = MplPath(ring).contains_points(np.column_stack([x, y]))
    assert np.mean(ours == theirs) == 1.0


def test_bad_boundaries_fail_naming_file_and_problem(tmp_path):
    outer, _ = lake_rings()
    bowtie = outer[[0, 2, 1, 3]]                         # edges 0 and 2 cross
    with pytest.raises(WorldError, match=r"bow\.geojson, polygon 0: the polygon intersects itself"):
        read_boundary(write_geojson(tmp_path / "bow.geojson", [bowtie]))
    swapped = outer.copy()
    swapped[1] = [120.0, 10.0]                           # latitude 120
    with pytest.raises(WorldError, match=r"far\.geojson.*out of range"):
        read_boundary(write_geojson(tmp_path / "far.geojson", [swapped]))
    (tmp_path / "none.plan").write_text(json.dumps({"fileType": "Plan", "mission": {"items": []}}))
    with pytest.raises(WorldError, match=r"none\.plan: the \.plan has no geofence polygon"):
        read_boundary(tmp_path / "none.plan")
    (tmp_path / "point.geojson").write_text(json.dumps({"type": "Point", "coordinates": [10, 45]}))
    with pytest.raises(WorldError, match=r"point\.geojson: no Polygon"):
        read_boundary(tmp_path / "point.geojson")
