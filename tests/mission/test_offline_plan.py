"""``asvsim plan``: the learner and planner on real soundings, offline; and its bad inputs."""

import json
from itertools import pairwise

import numpy as np
import pytest

from asvsim.cli import main
from asvsim.core.geo import Datum, LocalFrame
from asvsim.errors import WorldError
from asvsim.mission.config import TrialConfig
from asvsim.mission.offline import plan_offline
from asvsim.world.boundary import inside_rings
from asvsim.world.catalogue import load_world
from asvsim.world.config import SiteConfig
from tests.mission.field_worlds import write_polygon_geojson

pytest.importorskip("rasterio")

DATUM = Datum(46.0, 7.0)
FRAME = LocalFrame(DATUM)
#: The lake: 200 m x 140 m about the datum, with a 30 m square island east of centre [m, ENU].
OUTER = np.array([[-100.0, -70.0], [100.0, -70.0], [100.0, 70.0], [-100.0, 70.0]])
ISLAND = np.array([[30.0, -15.0], [30.0, 15.0], [60.0, 15.0], [60.0, -15.0]])
POSITION_XY = (-80.0, -50.0)
#: A 4 m water grid keeps the maps small (the default, 1/150 of the longer side, is 1.3 m).
CFG = TrialConfig(planner="informative", samples=1, site=SiteConfig(cell_m=4.0))


def _latlon(xy):
    lat, lon, _ = FRAME.to_geodetic(xy[:, 0], xy[:, 1], np.zeros(len(xy)))
    return np.column_stack([lat, lon])


def _depth(x, y):
    return 6.0 + 3.0 * np.sin(x / 40.0) * np.cos(y / 30.0)


@pytest.fixture(scope="module")
def lake_files(tmp_path_factory):
    root = tmp_path_factory.mktemp("offline")
    boundary = write_polygon_geojson(root / "lake.geojson", [_latlon(OUTER), _latlon(ISLAND)])
    # A survey so far: a zig-zag in the lake's west half, one ping every ~3 m; two missing pings.
    t = np.linspace(0.0, 1.0, 120)
    x = -90.0 + 80.0 * t
    y = -60.0 + 120.0 * np.abs(((t * 4) % 2) - 1)
    ll = _latlon(np.column_stack([x, y]))
    lines = ["lat,lon,depth"] + [f"{a:.12f},{o:.12f},{d:.3f}" for (a, o), d in zip(ll, _depth(x, y))]
    lines[10] = lines[10].rsplit(",", 1)[0] + ","
    lines[50] = lines[50].rsplit(",", 1)[0] + ",nan"
    soundings = root / "soundings.csv"
    soundings.write_text("\n".join(lines) + "\n")
    return root, boundary, soundings


def _position():
    lat, lon = _latlon(np.array([POSITION_XY]))[0]
    return float(lat), float(lon)


@pytest.fixture(scope="module")
def planned(lake_files):
    root, boundary, soundings = lake_files
    out = root / "plan"
    return out, plan_offline(soundings, boundary, _position(), out, cfg=CFG, n_waypoints=6)


def test_plan_goes_where_the_map_is_uncertain_inside_the_lake(planned):
    out, result = planned
    assert sorted(p.name for p in out.iterdir()) == ["map.png", "mean.tif", "route.geojson", "route.plan", "std.tif"]
    # The datum: the centre of the boundary's lat/lon box (the lake is centred on DATUM in ENU).
    assert (result.datum.lat0, result.datum.lon0) == pytest.approx((DATUM.lat0, DATUM.lon0), abs=1e-8)
    wps = result.waypoints_xy
    assert wps.shape == (6, 2)
    rings = [OUTER, ISLAND]
    assert inside_rings(rings, wps[:, 0], wps[:, 1]).all()                      # water: not the island
    # Every leg of the route stays over water (sampled every 0.5 m against the polygons).
    pts = np.vstack([result.start_xy, result.route_xy])
    for a, b in pairwise(pts):
        s = np.linspace(0, 1, int(np.hypot(*(b - a)) / 0.5) + 2)[:, None]
        leg = a + s * (b - a)
        assert inside_rings(rings, leg[:, 0], leg[:, 1]).all()
    # LOO-CV re-estimation ran on the soundings (accepted or refused by learning's rules).
    assert result.refits and "accepted" in result.refits[0]
    # The mutual-information planner heads for the unsurveyed east: the model's spread is larger there.
    _, var_wp = result.model.predict(wps)
    _, var_seen = result.model.predict(np.array([[-50.0, 0.0], [-80.0, -50.0], [-20.0, 50.0]]))
    assert np.median(var_wp) > 2 * np.median(var_seen)
    assert np.mean(wps[:, 0] > 0) >= 0.5


def test_plan_files_carry_the_route_home_and_fence(planned, lake_files):
    out, result = planned
    plan = json.loads((out / "route.plan").read_text())
    items = plan["mission"]["items"]
    got = np.array([i["params"][4:6] for i in items])
    np.testing.assert_allclose(got, result.route_latlon, atol=1e-12)
    assert plan["mission"]["plannedHomePosition"][:2] == pytest.approx(_position(), abs=1e-12)
    polys = plan["geoFence"]["polygons"]
    assert [p["inclusion"] for p in polys] == [True, False]                     # the lake and its island
    e, n, _ = FRAME.to_enu(*np.array(polys[1]["polygon"]).T, np.zeros(4))
    np.testing.assert_allclose(np.column_stack([e, n]), ISLAND, atol=1e-6)
    # The .plan is itself a boundary for the next plan (its geofence).
    root, _, soundings = lake_files
    again = plan_offline(soundings, out / "route.plan", _position(), root / "again", cfg=CFG, n_waypoints=6)
    np.testing.assert_allclose(again.waypoints_xy, result.waypoints_xy, atol=1e-6)
    # mean.tif is the model's map: read back as a world, it equals the prediction at its nodes.
    b = load_world(str(out / "mean.tif"), site=SiteConfig(datum=(result.datum.lat0, result.datum.lon0),
                                                          vertical="depth", cell_m=4.0)).bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    wet = np.isfinite(b.depth)
    mean, _ = result.model.predict(np.column_stack([gx[wet], gy[wet]]))
    np.testing.assert_allclose(b.depth[wet], mean, atol=1e-4)


def test_bad_inputs_fail_naming_the_problem_and_write_nothing(lake_files, tmp_path):
    _, boundary, soundings = lake_files
    out = tmp_path / "none"
    lat, lon = _latlon(np.array([[0.0, 100.0]]))[0]                              # north of the lake
    with pytest.raises(WorldError, match="--position .* is outside the boundary"):
        plan_offline(soundings, boundary, (lat, lon), out)
    swapped = tmp_path / "swapped.csv"
    head, *rows = soundings.read_text().splitlines()
    swapped.write_text("\n".join([head] + [",".join([r.split(",")[1], r.split(",")[0], r.split(",")[2]])
                                           for r in rows]) + "\n")
    with pytest.raises(WorldError, match=r"swapped\.csv: 118 of 118 soundings lie outside the boundary"):
        plan_offline(swapped, boundary, _position(), out)
    bare = tmp_path / "bare.plan"
    bare.write_text(json.dumps({"fileType": "Plan", "mission": {"items": []}}))
    with pytest.raises(WorldError, match=r"bare\.plan: the \.plan has no geofence"):
        plan_offline(soundings, bare, _position(), out)
    bowtie = write_polygon_geojson(tmp_path / "bowtie.geojson", [_latlon(OUTER[[0, 2, 1, 3]])])
    with pytest.raises(WorldError, match="intersects itself"):
        plan_offline(soundings, bowtie, _position(), out)
    assert not out.exists()
    # The command: one line on stderr, exit status 2.
    assert main(["plan", "--soundings", str(soundings), "--boundary", str(bare),
                 "--position", f"{_position()[0]},{_position()[1]}", "--out", str(out)]) == 2
    assert not out.exists()


def test_a_non_empty_or_file_out_is_refused_as_trial_refuses_it(lake_files, tmp_path, capsys):
    """An export folder as --out: refused before any fitting, its files untouched, nothing added."""
    _, boundary, soundings = lake_files
    full = tmp_path / "export"
    full.mkdir()
    (full / "route.plan").write_text("the mission flown yesterday\n")
    a_file = tmp_path / "afile"
    a_file.write_text("x\n")
    position = f"{_position()[0]},{_position()[1]}"
    for out, message in ((full, "output directory exists and is not empty (choose another --out or remove it)"),
                         (a_file, "is a file, not a directory (choose another --out)"),
                         (a_file / "sub", f"cannot create the output directory ({a_file} is a file)")):
        code = main(["plan", "--soundings", str(soundings), "--boundary", str(boundary),
                     "--position", position, "--out", str(out)])
        assert (code, capsys.readouterr().err.strip()) == (2, f"asvsim plan: error: {out}: {message}")
    assert [p.name for p in full.iterdir()] == ["route.plan"]
    assert (full / "route.plan").read_text() == "the mission flown yesterday\n" and a_file.read_text() == "x\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "export"]


@pytest.mark.parametrize("change, key", [
    ({"planning": {"grid_shape": (20000, 20000)}}, "planning.grid_shape = [20000, 20000]"),
    ({"capacity": 1_000_000_000}, "capacity = 1000000000"),
])
def test_plan_checks_memory_as_a_trial_does_before_allocating(lake_files, tmp_path, change, key):
    """A config asking for a grid or a learner larger than the machine is refused naming the key,
    before the fit or the grid is built (the trial's feasibility checks), and nothing is written."""
    import dataclasses

    from asvsim.errors import ConfigError
    _, boundary, soundings = lake_files
    planning = change.pop("planning", None)
    cfg = dataclasses.replace(CFG, **change)
    if planning:
        cfg = dataclasses.replace(cfg, planning=dataclasses.replace(cfg.planning, **planning))
    with pytest.raises(ConfigError, match="^" + key.replace("[", r"\[").replace("]", r"\]") + ".*more than"):
        plan_offline(soundings, boundary, _position(), tmp_path / "out", cfg=cfg)
    assert not (tmp_path / "out").exists()
