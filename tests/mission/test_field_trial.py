"""A trial on a user's raster lake in UTM: where the run is on Earth, waypoints.csv, export round trips.

The exported files are parsed back with independent readers (json, ElementTree, pymavlink) and
their waypoints compared with waypoints.csv's ENU positions within 1 mm; the GeoTIFF maps are
read back as a world and compared with model.npz's maps.
"""

import csv
import json
import tomllib
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from asvsim.cli import main
from asvsim.core.config import load_toml
from asvsim.core.geo import Datum, LocalFrame
from asvsim.errors import WorldError
from asvsim.mission.config import PlanningConfig, TrialConfig
from asvsim.mission.export import export_run
from asvsim.mission.run import run_trial
from asvsim.mission.trial import WAYPOINTS_COLUMNS
from asvsim.world.catalogue import load_world
from asvsim.world.config import SiteConfig
from tests.mission.field_worlds import write_utm_lake

pytest.importorskip("rasterio")


def _dicts(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def utm_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("field")
    lake = write_utm_lake(root / "lake.tif")
    cfg = TrialConfig(world=str(lake), platform="kinematic", samples=60, capacity=30, seed=2,
                      planning=PlanningConfig(n_waypoints=4, grid_shape=(6, 6)))
    out = root / "run"
    summary = run_trial(cfg, out, progress=False, figures=False)
    return cfg, out, summary


def test_the_run_records_where_it_is(utm_run):
    cfg, out, summary = utm_run
    world = load_world(cfg.world)
    d = summary["datum"]
    assert Datum(d["lat0"], d["lon0"], d["h0"]) == world.datum
    frame = LocalFrame(world.datum)
    s = summary["start"]
    e, n, _ = frame.to_enu(s["lat_deg"], s["lon_deg"], 0.0)
    assert (e, n) == pytest.approx((s["x_m"], s["y_m"]), abs=1e-6)
    assert (s["x_m"], s["y_m"]) == pytest.approx(tuple(world.default_start))
    # config.toml: the datum and start in its header comment; it still loads back equal.
    text = (out / "config.toml").read_text()
    assert text.startswith(f"# datum: lat0 = {d['lat0']!r}, lon0 = {d['lon0']!r}")
    assert load_toml(TrialConfig, out / "config.toml") == cfg
    assert tomllib.loads(text)["world"] == cfg.world
    # samples.csv: lat/lon of the estimated position of every ping.
    rows = _dicts(out / "samples.csv")
    lat = np.array([float(r["lat_deg"]) for r in rows])
    lon = np.array([float(r["lon_deg"]) for r in rows])
    e, n, _ = frame.to_enu(lat, lon, np.zeros(len(lat)))
    np.testing.assert_allclose(e, [float(r["x_est"]) for r in rows], atol=1e-6)
    np.testing.assert_allclose(n, [float(r["y_est"]) for r in rows], atol=1e-6)


def test_waypoints_csv_lists_every_plan(utm_run):
    cfg, out, summary = utm_run
    with open(out / "waypoints.csv", newline="") as fh:
        assert tuple(next(csv.reader(fh))) == WAYPOINTS_COLUMNS
    rows = _dicts(out / "waypoints.csv")
    plans = [int(r["plan_index"]) for r in rows]
    assert sorted(set(plans)) == list(range(summary["replans"]))       # one plan per re-plan, from 0
    assert plans == sorted(plans)
    samples = {int(r["plan_index"]): int(r["sample_index"]) for r in rows}
    assert samples[0] == 0 and all(samples[k] <= samples[k + 1] for k in range(len(samples) - 1))
    assert all(plans.count(k) == cfg.planning.n_waypoints for k in set(plans))
    assert max(samples.values()) < summary["samples"]
    world = load_world(cfg.world)
    xy = np.array([[float(r["x_m"]), float(r["y_m"])] for r in rows])
    assert world.bathymetry.in_water(xy[:, 0], xy[:, 1]).all()
    lat, lon, _ = LocalFrame(world.datum).to_geodetic(xy[:, 0], xy[:, 1], np.zeros(len(xy)))
    np.testing.assert_allclose(lat, [float(r["lat_deg"]) for r in rows], atol=1e-12)
    np.testing.assert_allclose(lon, [float(r["lon_deg"]) for r in rows], atol=1e-12)


def _enu(frame, latlon):
    latlon = np.asarray(latlon, dtype=float)
    e, n, _ = frame.to_enu(latlon[:, 0], latlon[:, 1], np.zeros(len(latlon)))
    return np.column_stack([e, n])


def test_export_round_trips_within_a_millimetre(utm_run, tmp_path):
    from pymavlink import mavwp

    _, run, summary = utm_run
    out = tmp_path / "exp"
    written = export_run(run, out=out, plan=1)
    assert sorted(p.name for p in written) == sorted(["route.plan", "route.waypoints", "route.geojson",
                                                      "route.gpx", "mean.tif", "std.tif"])
    frame = LocalFrame(Datum(summary["datum"]["lat0"], summary["datum"]["lon0"]))
    rows = [r for r in _dicts(run / "waypoints.csv") if r["plan_index"] == "1"]
    planned = np.array([[float(r["x_m"]), float(r["y_m"])] for r in rows])
    # QGroundControl .plan, with the fields QGroundControl requires.
    plan = json.loads((out / "route.plan").read_text())
    assert plan["fileType"] == "Plan" and plan["groundStation"] == "QGroundControl" and "version" in plan
    m = plan["mission"]
    for key in ("version", "firmwareType", "vehicleType", "cruiseSpeed", "hoverSpeed", "plannedHomePosition"):
        assert key in m, key
    assert all(item["command"] == 16 and len(item["params"]) == 7 for item in m["items"])
    assert "polygons" in plan["geoFence"] and "points" in plan["rallyPoints"]
    home = _enu(frame, [m["plannedHomePosition"][:2]])[0]
    assert home == pytest.approx([summary["start"]["x_m"], summary["start"]["y_m"]], abs=1e-3)
    np.testing.assert_allclose(_enu(frame, [i["params"][4:6] for i in m["items"]]), planned, atol=1e-3)
    # The geofence: the world's rectangle (this world has no boundary file); holds every waypoint.
    fence = _enu(frame, plan["geoFence"]["polygons"][0]["polygon"])
    assert np.all(planned >= fence.min(axis=0) - 1e-6) and np.all(planned <= fence.max(axis=0) + 1e-6)
    # MAVLink WPL, loaded by pymavlink; >= 8 decimals.
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out / "route.waypoints")) == len(planned) + 1
    wpl = np.array([[loader.wp(k).x, loader.wp(k).y] for k in range(1, loader.count())])
    np.testing.assert_allclose(_enu(frame, wpl), planned, atol=1e-3)
    line = (out / "route.waypoints").read_text().splitlines()[2].split("\t")
    assert len(line[8].split(".")[1]) >= 8 and len(line[9].split(".")[1]) >= 8
    # GeoJSON ([lon, lat]) and GPX.
    features = json.loads((out / "route.geojson").read_text())["features"]
    wps = sorted((f for f in features if f["properties"]["kind"] == "waypoint"), key=lambda f: f["properties"]["order"])
    np.testing.assert_allclose(_enu(frame, [f["geometry"]["coordinates"][::-1] for f in wps]), planned, atol=1e-3)
    assert {f["properties"]["kind"] for f in features} == {"route", "home", "waypoint", "sample", "boundary"}
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    pts = ET.parse(out / "route.gpx").getroot().findall("g:rte/g:rtept", ns)
    np.testing.assert_allclose(_enu(frame, [(float(p.get("lat")), float(p.get("lon"))) for p in pts]),
                               planned, atol=1e-3)


def test_exported_geotiff_reads_back_as_the_predicted_map(utm_run, tmp_path):
    _, run, summary = utm_run
    export_run(run, formats=(), out=tmp_path)
    with np.load(run / "model.npz") as z:
        x, y, mean, var = z["x"], z["y"], z["mean"], z["var"]
    site = SiteConfig(datum=(summary["datum"]["lat0"], summary["datum"]["lon0"]), cell_m=float(x[1] - x[0]),
                      vertical="depth")
    for name, expected in (("mean.tif", mean), ("std.tif", np.sqrt(var))):
        b = load_world(str(tmp_path / name), site=site).bathymetry
        i = np.rint((b.x - x[0]) / (x[1] - x[0])).astype(int)
        j = np.rint((b.y - y[0]) / (y[1] - y[0])).astype(int)
        assert np.max(np.abs(b.x - x[i])) < 1e-4 and np.max(np.abs(b.y - y[j])) < 1e-4   # same nodes
        sub = expected[np.ix_(j, i)]
        wet = np.isfinite(b.depth)
        # Land where the map is NaN (and one node of shoreline, the bilinear stencil); equal elsewhere.
        assert wet.sum() > 0.8 * np.isfinite(sub).sum()
        np.testing.assert_allclose(b.depth[wet], sub[wet], atol=1e-6)


def test_export_refuses_a_plan_it_does_not_have_and_writes_nothing(utm_run, tmp_path, capsys):
    _, run, _ = utm_run
    with pytest.raises(WorldError, match=r"waypoints\.csv: no plan 99"):
        export_run(run, plan=99, out=tmp_path / "x")
    assert not (tmp_path / "x").exists()
    assert main(["export", str(run), "--format", "gpx,qgc", "--plan", "0", "--out", str(tmp_path / "y")]) == 0
    assert sorted(p.name for p in (tmp_path / "y").iterdir()) == ["mean.tif", "route.gpx", "route.plan", "std.tif"]
    assert main(["export", str(run), "--format", "kml", "--out", str(tmp_path / "z")]) == 2
    assert "kml" in capsys.readouterr().err and not (tmp_path / "z").exists()


@pytest.mark.slow
def test_the_utm_lake_runs_on_the_boat(utm_run, tmp_path):
    cfg, _, _ = utm_run
    boat = TrialConfig(world=cfg.world, platform="mujoco", duration_s=15.0, capacity=30, seed=2,
                       planning=cfg.planning)
    summary = run_trial(boat, tmp_path / "boat", progress=False, figures=False)
    assert summary["samples"] >= 5 and summary["distance_m"] > 5.0
    assert len(_dicts(tmp_path / "boat" / "waypoints.csv")) >= cfg.planning.n_waypoints


def test_a_plan_geofence_bounds_a_trial(utm_run, tmp_path):
    # A .plan's geofence (an inclusion rectangle and an exclusion island) as the trial's boundary.
    from matplotlib.path import Path as MplPath

    cfg, _, _ = utm_run
    datum = load_world(cfg.world).datum
    frame = LocalFrame(datum)
    lake = np.array([[-50.0, -35.0], [50.0, -35.0], [50.0, 35.0], [-50.0, 35.0]])
    island = np.array([[10.0, -10.0], [30.0, -10.0], [30.0, 10.0], [10.0, 10.0]])
    polys = []
    for inclusion, ring in ((True, lake), (False, island)):
        lat, lon, _ = frame.to_geodetic(ring[:, 0], ring[:, 1], np.zeros(4))
        polys.append({"inclusion": inclusion, "polygon": np.column_stack([lat, lon]).tolist(), "version": 1})
    fence = tmp_path / "fence.plan"
    fence.write_text(json.dumps({"fileType": "Plan", "geoFence": {"polygons": polys, "version": 2}}))
    fenced = TrialConfig(world=cfg.world, platform="kinematic", samples=40, capacity=30, seed=2,
                         planning=cfg.planning, site=SiteConfig(boundary=str(fence)), start_xy=(-30.0, 0.0))
    run_trial(fenced, tmp_path / "run", progress=False, figures=False)
    pings = np.array([[float(r["x_true"]), float(r["y_true"])] for r in _dicts(tmp_path / "run" / "samples.csv")])
    assert MplPath(lake).contains_points(pings).all() and not MplPath(island).contains_points(pings).any()
    export_run(tmp_path / "run", formats=("qgc",), out=tmp_path / "exp")
    got = json.loads((tmp_path / "exp" / "route.plan").read_text())["geoFence"]["polygons"]
    assert [p["inclusion"] for p in got] == [True, False]
    np.testing.assert_allclose(got[1]["polygon"], polys[1]["polygon"], atol=1e-12)
