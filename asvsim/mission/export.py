"""``asvsim export RUN``: a finished trial's planned route and maps for a real boat and GIS.

Reads the run folder (summary.json's datum and start, waypoints.csv, samples.csv, model.npz,
config.toml's ``site.boundary``) and writes, into ``out`` (default RUN/export/):

* ``route.plan`` (QGroundControl), ``route.waypoints`` (MAVLink WPL), ``route.geojson``,
  ``route.gpx``, as asked by ``formats``: the waypoints of plan ``K`` (``--plan K``) or of every
  plan in order (``--all``, the default), home = the trial's start, the geofence = the lake's
  boundary (site.boundary) or else the rectangle of the world's grid;
* ``mean.tif`` and ``std.tif``: the final predicted depth and its standard deviation [m] on the
  evaluation grid (see asvsim.mission.formats for the CRS).

Before anything is written, the home and every waypoint are checked inside the geofence
written with them and over the world's water reachable from the start (the world is loaded
again from config.toml: the boat is sent nowhere the trial could not go), and a straight leg
that would cross land is exported as the detour the mission flew around it (its vertices are
extra waypoints, ``"detour": true`` in the GeoJSON). Errors (a folder that
is no finished run, a malformed or non-finite row, a plan index out of range, a waypoint outside
the fence or on land) are WorldErrors / RunFolderErrors naming the file and row, raised before
anything is written; the output folder appears only once complete.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.core.geo import Datum, LocalFrame
from asvsim.core.io import atomic_write_text, read_npz
from asvsim.errors import ConfigError, RunFolderError, WorldError
from asvsim.mission.config import TrialConfig, load_config
from asvsim.mission.formats import (
    Route,
    geojson_text,
    gpx_text,
    plan_text,
    wpl_text,
    write_geotiff,
)
from asvsim.mission.runfolder import Waypoints, read_columns, read_waypoints
from asvsim.mission.trial import RunFolder
from asvsim.world.boundary import Boundary, read_boundary
from asvsim.world.catalogue import load_world
from asvsim.world.geofence import Geofence

#: --format name -> (file name, writer).
FORMATS = {"qgc": "route.plan", "mavlink": "route.waypoints", "geojson": "route.geojson", "gpx": "route.gpx"}
MAP_FILES = ("mean.tif", "std.tif")


@dataclass(frozen=True, eq=False)
class Run:
    """What export reads from a run folder: datum, start (x, y) [m], its waypoints, samples, maps,
    boundary and configuration."""

    folder: Path
    datum: Datum
    start_xy: np.ndarray
    waypoints: Waypoints
    samples: np.ndarray        # (n, 3): lat, lon, depth_measured
    maps: dict                 # x, y, mean, var
    boundary: Boundary | None
    cfg: TrialConfig


def read_run(folder: str | Path) -> Run:
    """The parts of a finished run folder that export needs (WorldError / RunFolderError naming
    a missing or malformed one)."""
    folder = Path(folder)
    summary_path = folder / "summary.json"
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise WorldError(f"{summary_path}: not a finished run ({exc})") from None
    if "datum" not in summary or "start" not in summary:
        raise WorldError(f"{summary_path}: no datum/start recorded (a run made before export existed)")
    try:
        cfg = load_config(folder / "config.toml")  # its ConfigErrors name the file already
    except OSError as exc:
        raise WorldError(f"{folder / 'config.toml'}: cannot read ({exc.strerror or exc})") from None
    d = summary["datum"]
    maps = read_npz(folder / "model.npz", ("x", "y", "mean", "var"), RunFolderError)
    waypoints = read_waypoints(folder)
    if waypoints is None:
        raise RunFolderError(f"{folder / 'waypoints.csv'}: not found (not a finished trial folder)")
    return Run(folder=folder, datum=Datum(d["lat0"], d["lon0"], d.get("h0", 0.0)),
               start_xy=np.array([summary["start"]["x_m"], summary["start"]["y_m"]], dtype=float),
               waypoints=waypoints,
               samples=read_columns(folder / "samples.csv", ("lat_deg", "lon_deg", "depth_measured"),
                                    finite=("lat_deg", "lon_deg")),
               maps=maps, boundary=read_boundary(cfg.site.boundary) if cfg.site.boundary else None, cfg=cfg)


def rectangle_fence(frame: LocalFrame, x: np.ndarray, y: np.ndarray, source: str) -> Boundary:
    """The rectangle of the axes x, y [m] as a one-ring Boundary (counter-clockwise, lat/lon)."""
    ex = np.array([x[0], x[-1], x[-1], x[0]], dtype=float)
    ny = np.array([y[0], y[0], y[-1], y[-1]], dtype=float)
    lat, lon, _ = frame.to_geodetic(ex, ny, np.zeros(4))
    return Boundary(((np.column_stack([lat, lon]),),), source=source)


def select_plans(run: Run, plan: int | None) -> np.ndarray:
    """Indices into waypoints.csv's rows of plan ``plan`` (None: every plan, in order)."""
    index = run.waypoints.plan_index
    if plan is None:
        return np.arange(len(index))
    n_plans = int(index.max()) + 1 if len(index) else 0
    if not 0 <= plan < n_plans:
        raise WorldError(f"{run.folder / 'waypoints.csv'}: no plan {plan} (the run made {n_plans}: 0..{n_plans - 1})")
    return np.flatnonzero(index == plan)


@dataclass(frozen=True)
class Fence:
    """What a route must stay inside: the geofence written with it, and the world's water."""

    shape: Boundary
    what: str          # the fence, for messages: "the lake boundary FILE" or "the world's rectangle ..."
    water: Geofence    # the mission's geofence: water reachable from the start


def fence_of(run: Run) -> Fence:
    """The run's fence: its lake boundary if it has one, else the rectangle of its world's grid,
    and the world's water reachable from the start (the world is loaded again from config.toml)."""
    world = load_world(run.cfg.world, site=run.cfg.site)
    water = Geofence(world.bathymetry, run.start_xy)
    if run.boundary is not None:
        return Fence(run.boundary, f"the lake boundary {run.boundary.source}", water)
    x, y = world.bathymetry.x, world.bathymetry.y
    shape = rectangle_fence(LocalFrame(run.datum), x, y, str(run.folder))
    return Fence(shape, f"the rectangle of world {world.name!r}, x {x[0]:g}..{x[-1]:g} m, "
                        f"y {y[0]:g}..{y[-1]:g} m", water)


def check_inside(fence: Fence, frame: LocalFrame, xy: np.ndarray, names: list[str]) -> None:
    """WorldError for the first of the points ``xy`` (k, 2) [m, ENU] outside ``fence``'s shape or
    water; ``names[i]`` says where point i comes from (file, row)."""
    inside = np.asarray(fence.shape.contains(frame, xy[:, 0], xy[:, 1]), dtype=bool)
    wet = np.asarray(fence.water.contains(xy[:, 0], xy[:, 1]), dtype=bool)
    for name, (x, y), ok_fence, ok_water in zip(names, xy, inside.ravel(), wet.ravel(), strict=True):
        if ok_fence and ok_water:
            continue
        lat, lon, _ = frame.to_geodetic(float(x), float(y), 0.0)
        where = (f"outside the geofence ({fence.what})" if not ok_fence else
                 "off the world's water reachable from the start (land, off its grid, or cut off)")
        raise WorldError(f"{name} at x {x:.2f} m, y {y:.2f} m (lat {float(lat):.7f}, lon {float(lon):.7f}) "
                         f"lies {where}: refusing to export a route the boat cannot fly")


def route_of(run: Run, plan: int | None) -> Route:
    """The export Route of ``run``'s plan ``plan`` (None: all), its home and every waypoint
    checked inside the fence it carries and over the world's water (WorldError naming the first
    that is not), and every leg that would cross land replaced by the mission's detour around it
    (the geofence's route; its vertices are waypoints with ``detour`` True in ``meta``)."""
    frame = LocalFrame(run.datum)
    rows = select_plans(run, plan)
    if len(rows) == 0:
        raise WorldError(f"{run.folder / 'waypoints.csv'}: the run planned no waypoint")
    fence = fence_of(run)
    xy = run.waypoints.xy[rows]
    wp_file = run.folder / "waypoints.csv"
    check_inside(fence, frame, np.vstack([run.start_xy, xy]),
                 [f"{run.folder / 'summary.json'}: home (the trial's start)"]
                 + [f"{wp_file}: line {i + 2} (waypoint {i})" for i in rows])
    # The boat must fly the legs the mission flew: a straight leg across land (an island, a
    # headland) becomes the mission's own detour, its vertices exported as waypoints too.
    points, meta = [], []
    for i, leg in zip(rows, fence.water.route_legs(run.start_xy, xy), strict=True):
        tag = {"plan_index": int(run.waypoints.plan_index[i]), "sample_index": int(run.waypoints.sample_index[i])}
        points.append(leg)
        meta += [{**tag, "detour": True}] * (len(leg) - 1) + [{**tag, "detour": False}]
    path = np.vstack(points)
    lat, lon, _ = frame.to_geodetic(path[:, 0], path[:, 1], np.zeros(len(path)))
    hlat, hlon, _ = frame.to_geodetic(float(run.start_xy[0]), float(run.start_xy[1]), 0.0)
    return Route(np.column_stack([lat, lon]), (hlat, hlon), fence.shape, run.cfg.speed_mps, tuple(meta))


def write_route(out: Path, route: Route, formats, samples: np.ndarray | None = None) -> list[Path]:
    """Write the route in each of ``formats`` (keys of FORMATS) into ``out``; returns the paths."""
    writers = {"qgc": plan_text, "mavlink": wpl_text, "gpx": gpx_text,
               "geojson": lambda r: geojson_text(r, samples)}
    return [atomic_write_text(out / FORMATS[f], writers[f](route)) for f in formats]


def export_run(folder: str | Path, formats=tuple(FORMATS), plan: int | None = None,
               out: str | Path | None = None) -> list[Path]:
    """Export the run in ``folder`` (see the module docstring); returns the files written.

    ``out`` (default RUN/export) must be absent or an empty folder; it is assembled under a
    temporary sibling name and appears only once every file is written."""
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise ConfigError(f"--format: {unknown[0]!r} is not one of {', '.join(FORMATS)}")
    out = Path(folder) / "export" if out is None else Path(out)
    target = RunFolder(out)  # checks out before any reading
    run = read_run(folder)
    route = route_of(run, plan)
    with target:
        written = write_route(target.path, route, formats, run.samples)
        x, y = run.maps["x"], run.maps["y"]
        for name, values in zip(MAP_FILES, (run.maps["mean"], np.sqrt(run.maps["var"])), strict=True):
            write_geotiff(target.path / name, x, y, values, run.datum)
            written.append(target.path / name)
    return target.final_paths(written)
