"""``asvsim export`` refuses a route the boat cannot fly, and bad run-folder input, naming the
file, the line and the position, with exit status 2 and no output folder.

The world is a small .npz lake built here with known land: an island (NaN nodes) and a pond
cut off from the start by a ring of land, so "on land" and "not reachable" are known without
the code under test. The waypoint positions below are chosen from that construction.
"""

import dataclasses
import json
import shutil

import numpy as np
import pytest

from asvsim.cli import main
from asvsim.core.geo import LocalFrame
from asvsim.errors import RunFolderError, WorldError
from asvsim.mission.config import PlanningConfig, TrialConfig
from asvsim.mission.export import read_run, rectangle_fence, route_of
from asvsim.mission.run import run_trial
from asvsim.mission.runfolder import read_waypoints

#: The world's axes [m]: 2 m nodes over x, y in -40..40.
AXIS = np.arange(-40.0, 41.0, 2.0)
ISLAND = (20.0, 20.0)   # land within 6 m of it
POND = (-20.0, -20.0)   # water within 5 m of it, ringed by land from 5 to 10 m
#: Points whose status the construction fixes: outside the grid, on the island, in the pond.
OUTSIDE, ON_ISLAND, IN_POND = (500.0, 0.0), ISLAND, POND


def _lake_npz(path):
    gx, gy = np.meshgrid(AXIS, AXIS)
    depth = 5.0 + 0.05 * gx + 0.02 * gy
    depth[np.hypot(gx - ISLAND[0], gy - ISLAND[1]) <= 6.0] = np.nan
    ring = np.hypot(gx - POND[0], gy - POND[1])
    depth[(ring > 5.0) & (ring <= 10.0)] = np.nan
    np.savez(path, x=AXIS, y=AXIS, depth=depth)
    return path


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("export_checks")
    cfg = TrialConfig(world=str(_lake_npz(root / "lake.npz")), platform="kinematic", samples=8, capacity=10,
                      eval_max_nodes=400, planning=PlanningConfig(n_waypoints=3, grid_shape=(5, 5)))
    run_trial(cfg, root / "run", progress=False, figures=False)
    return root / "run"


def _copy_with_waypoint(run, tmp_path, xy, row=1):
    """A copy of ``run`` whose waypoints.csv data row ``row`` (0-based) is moved to ``xy``."""
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    path = copy / "waypoints.csv"
    lines = path.read_text().splitlines()
    cells = lines[row + 1].split(",")
    cells[2:4] = [repr(float(xy[0])), repr(float(xy[1]))]
    lines[row + 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return copy


def _refused(argv, capsys, out):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert not out.exists() and not list(out.parent.glob(f".{out.name}.partial-*"))
    return err


def test_the_trial_s_own_route_exports(run, tmp_path, capsys):
    """The positive control: a route the mission planned lies inside its fence and water."""
    out = tmp_path / "exp"
    assert main(["export", str(run), "--format", "qgc", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["mean.tif", "route.plan", "std.tif"]
    plan = json.loads((out / "route.plan").read_text())
    assert len(plan["mission"]["items"]) >= len(read_waypoints(run).xy)


@pytest.mark.parametrize("xy, what, wet", [
    (OUTSIDE, "outside the geofence (the rectangle of world '{world}', x -40..40 m, y -40..40 m)", None),
    (ON_ISLAND, "off the world's water reachable from the start", False),
    (IN_POND, "off the world's water reachable from the start", True),  # water, but cut off
])
def test_a_waypoint_off_the_fence_or_water_is_refused_naming_file_line_and_position(
        run, tmp_path, capsys, xy, what, wet):
    if wet is not None:  # the construction, read back from the world file itself
        depth = np.load(run.parent / "lake.npz")["depth"]
        node = depth[np.flatnonzero(AXIS == xy[1])[0], np.flatnonzero(AXIS == xy[0])[0]]
        assert bool(np.isfinite(node)) == wet
    copy = _copy_with_waypoint(run, tmp_path, xy)
    out = tmp_path / "exp"
    err = _refused(["export", str(copy), "--out", str(out)], capsys, out)
    assert err.startswith(f"asvsim export: error: {copy / 'waypoints.csv'}: line 3 (waypoint 1) "
                          f"at x {xy[0]:.2f} m, y {xy[1]:.2f} m (lat ")
    assert what.format(world=run.parent / "lake.npz") in err


def test_a_home_on_land_is_refused_naming_summary_json(run, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    summary = json.loads((copy / "summary.json").read_text())
    summary["start"].update(x_m=ON_ISLAND[0], y_m=ON_ISLAND[1])
    (copy / "summary.json").write_text(json.dumps(summary))
    out = tmp_path / "exp"
    err = _refused(["export", str(copy), "--out", str(out)], capsys, out)
    assert f"{copy / 'summary.json'}: home (the trial's start) at x 20.00 m, y 20.00 m" in err


def test_a_lake_boundary_is_the_fence_the_waypoints_are_checked_against(run):
    """With a boundary, the fence is that polygon: a 30 m square round the start, drawn here,
    leaves the trial's waypoints beyond it outside (counted independently in ENU)."""
    r = read_run(run)
    frame = LocalFrame(r.datum)
    square = rectangle_fence(frame, np.array([-15.0, 15.0]), np.array([-15.0, 15.0]), "square.geojson")
    xy = r.waypoints.xy
    beyond = np.flatnonzero((np.abs(xy) > 15.0).any(axis=1))
    assert len(beyond) > 0, "the test needs a waypoint beyond the square"
    with pytest.raises(WorldError, match=rf"line {beyond[0] + 2} \(waypoint {beyond[0]}\) .* outside the "
                                         r"geofence \(the lake boundary square\.geojson\)"):
        route_of(dataclasses.replace(r, boundary=square), None)


@pytest.mark.parametrize("text, message", [
    ("0,0,nan,nan,nan,nan", "line 3: x_m = nan (must be a finite number)"),
    ("0,0,1.0,inf,34.0,-117.8", "line 3: y_m = inf (must be a finite number)"),
    ("0,0,1.0", "line 3: 3 values for 6 columns (plan_index,sample_index,x_m,y_m,lat_deg,lon_deg)"),
    ("0,0,one,2.0,34.0,-117.8", "line 3: not a row of numbers (0,0,one,2.0,34.0,-117.8)"),
    ("0.5,0,1.0,2.0,34.0,-117.8", "line 3: plan_index = 0.5 (must be a whole number >= 0)"),
])
def test_a_malformed_waypoint_row_is_refused_naming_the_line(run, tmp_path, capsys, text, message):
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    path = copy / "waypoints.csv"
    lines = path.read_text().splitlines()
    lines[2] = text
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RunFolderError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_waypoints(copy)
    out = tmp_path / "exp"
    err = _refused(["export", str(copy), "--out", str(out)], capsys, out)
    assert err == f"asvsim export: error: {path}: {message}"


def test_a_junk_model_npz_is_refused_naming_it(run, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    (copy / "model.npz").write_text("junk")
    out = tmp_path / "exp"
    err = _refused(["export", str(copy), "--out", str(out)], capsys, out)
    assert f"{copy / 'model.npz'}: not a readable .npz file" in err and "pickled" not in err


def test_a_bad_out_is_refused_before_anything_is_written(run, tmp_path, capsys):
    full = tmp_path / "full"
    full.mkdir()
    (full / "route.plan").write_text("the mission flown yesterday\n")
    a_file = tmp_path / "afile"
    a_file.write_text("x\n")
    for out, message in ((full, "output directory exists and is not empty"),
                         (a_file, "is a file, not a directory"),
                         (a_file / "sub", f"cannot create the output directory ({a_file} is a file)")):
        code = main(["export", str(run), "--out", str(out)])
        err = capsys.readouterr().err.strip()
        assert code == 2 and err == f"asvsim export: error: {out}: {message}" + (
            " (choose another --out or remove it)" if out == full else
            " (choose another --out)" if out == a_file else ""), err
    assert [p.name for p in full.iterdir()] == ["route.plan"]
    assert (full / "route.plan").read_text() == "the mission flown yesterday\n"
    assert a_file.read_text() == "x\n" and sorted(p.name for p in tmp_path.iterdir()) == ["afile", "full"]


def test_a_leg_across_the_island_is_exported_as_the_detour_the_mission_flies(run, tmp_path, capsys):
    """Two waypoints either side of the island: the straight leg between them passes over its
    centre; the exported route goes around it (every exported leg stays > 4 m from the centre,
    the island's land reaching 6 m), visits both waypoints in order, and tags the added points."""
    copy = _copy_with_waypoint(_copy_with_waypoint(run, tmp_path / "a", (10.0, 20.0), row=0),
                               tmp_path / "b", (30.0, 20.0), row=1)
    out = tmp_path / "exp"
    assert main(["export", str(copy), "--format", "geojson", "--out", str(out)]) == 0, capsys.readouterr().err
    features = json.loads((out / "route.geojson").read_text())["features"]
    points = [f for f in features if f["properties"].get("kind") == "waypoint"]
    run_ = read_run(copy)
    lon, lat = np.array([p["geometry"]["coordinates"] for p in points]).T
    x, y, _ = LocalFrame(run_.datum).to_enu(lat, lon, np.zeros(len(lat)))
    path = np.vstack([run_.start_xy, np.column_stack([x, y])])
    t = np.linspace(0.0, 1.0, 200)[:, None]
    along = np.vstack([a + t * (b - a) for a, b in zip(path[:-1], path[1:], strict=True)])
    assert np.min(np.hypot(along[:, 0] - ISLAND[0], along[:, 1] - ISLAND[1])) > 4.0
    flown = [p["properties"] for p in points]
    assert any(m["detour"] for m in flown)
    ends = np.column_stack([x, y])[[not m["detour"] for m in flown]]
    np.testing.assert_allclose(ends[:2], [(10.0, 20.0), (30.0, 20.0)], atol=1e-6)


def test_an_empty_format_list_is_refused_not_a_maps_only_export(run, tmp_path, capsys):
    out = tmp_path / "exp"
    err = _refused(["export", str(run), "--format", "", "--out", str(out)], capsys, out)
    assert "--format" in err and "qgc" in err
