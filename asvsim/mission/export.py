"""``asvsim export RUN``: a finished trial's planned route and maps for a real boat and GIS.

Reads the run folder (summary.json's datum and start, waypoints.csv, samples.csv, model.npz,
config.toml's ``site.boundary``) and writes, into ``out`` (default RUN/export/):

* ``route.plan`` (QGroundControl), ``route.waypoints`` (MAVLink WPL), ``route.geojson``,
  ``route.gpx``, as asked by ``formats``: the waypoints of plan ``K`` (``--plan K``) or of every
  plan in order (``--all``, the default), home = the trial's start, the geofence = the lake's
  boundary (site.boundary) or else the rectangle of the world's grid;
* ``mean.tif`` and ``std.tif``: the final predicted depth and its standard deviation [m] on the
  evaluation grid (see asvsim.mission.formats for the CRS).

Every file is written atomically; errors (a folder that is no finished run, a plan index out of
range) are WorldErrors naming the file, raised before anything is written.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.core.geo import Datum, LocalFrame
from asvsim.core.io import atomic_write_text
from asvsim.errors import ConfigError, WorldError
from asvsim.mission.config import load_config
from asvsim.mission.formats import (
    Route,
    geojson_text,
    gpx_text,
    plan_text,
    wpl_text,
    write_geotiff,
)
from asvsim.world.boundary import Boundary, read_boundary

#: --format name -> (file name, writer).
FORMATS = {"qgc": "route.plan", "mavlink": "route.waypoints", "geojson": "route.geojson", "gpx": "route.gpx"}
MAP_FILES = ("mean.tif", "std.tif")


@dataclass(frozen=True, eq=False)
class Run:
    """What export reads from a run folder: datum, start (x, y) [m], waypoints.csv rows, samples, maps."""

    folder: Path
    datum: Datum
    start_xy: np.ndarray
    waypoints: np.ndarray      # (k, 4): plan_index, sample_index, x_m, y_m
    samples: np.ndarray        # (n, 3): lat, lon, depth_measured
    maps: dict                 # x, y, mean, var
    boundary: Boundary | None
    speed_mps: float


def _csv(path: Path, columns: tuple[str, ...]) -> np.ndarray:
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise WorldError(f"{path}: cannot read ({exc})") from None
    try:
        return np.array([[float(r[c]) for c in columns] for r in rows], dtype=float).reshape(-1, len(columns))
    except (KeyError, TypeError, ValueError) as exc:
        raise WorldError(f"{path}: missing or bad column ({exc}); need {', '.join(columns)}") from None


def read_run(folder: str | Path) -> Run:
    """The parts of a finished run folder that export needs (WorldError naming a missing one)."""
    folder = Path(folder)
    summary_path = folder / "summary.json"
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise WorldError(f"{summary_path}: not a finished run ({exc})") from None
    if "datum" not in summary or "start" not in summary:
        raise WorldError(f"{summary_path}: no datum/start recorded (a run made before export existed)")
    try:
        cfg = load_config(folder / "config.toml")
    except (ConfigError, OSError) as exc:
        raise WorldError(f"{folder / 'config.toml'}: {exc}") from None
    d = summary["datum"]
    try:
        with np.load(folder / "model.npz", allow_pickle=False) as z:
            maps = {k: np.asarray(z[k]) for k in ("x", "y", "mean", "var")}
    except (OSError, KeyError, ValueError) as exc:
        raise WorldError(f"{folder / 'model.npz'}: cannot read the maps ({exc})") from None
    return Run(folder=folder, datum=Datum(d["lat0"], d["lon0"], d.get("h0", 0.0)),
               start_xy=np.array([summary["start"]["x_m"], summary["start"]["y_m"]], dtype=float),
               waypoints=_csv(folder / "waypoints.csv", ("plan_index", "sample_index", "x_m", "y_m")),
               samples=_csv(folder / "samples.csv", ("lat_deg", "lon_deg", "depth_measured")),
               maps=maps, boundary=read_boundary(cfg.site.boundary) if cfg.site.boundary else None,
               speed_mps=cfg.speed_mps)


def rectangle_fence(frame: LocalFrame, x: np.ndarray, y: np.ndarray, source: str) -> Boundary:
    """The rectangle of the axes x, y [m] as a one-ring Boundary (counter-clockwise, lat/lon)."""
    ex = np.array([x[0], x[-1], x[-1], x[0]], dtype=float)
    ny = np.array([y[0], y[0], y[-1], y[-1]], dtype=float)
    lat, lon, _ = frame.to_geodetic(ex, ny, np.zeros(4))
    return Boundary(((np.column_stack([lat, lon]),),), source=source)


def select_plans(run: Run, plan: int | None) -> np.ndarray:
    """waypoints.csv rows of plan ``plan`` (None: every plan, in order)."""
    if plan is None:
        return run.waypoints
    n_plans = int(run.waypoints[:, 0].max()) + 1 if len(run.waypoints) else 0
    if not 0 <= plan < n_plans:
        raise WorldError(f"{run.folder / 'waypoints.csv'}: no plan {plan} (the run made {n_plans}: 0..{n_plans - 1})")
    return run.waypoints[run.waypoints[:, 0] == plan]


def route_of(run: Run, plan: int | None) -> Route:
    """The export Route of ``run``'s plan ``plan`` (None: all)."""
    frame = LocalFrame(run.datum)
    rows = select_plans(run, plan)
    if len(rows) == 0:
        raise WorldError(f"{run.folder / 'waypoints.csv'}: the run planned no waypoint")
    lat, lon, _ = frame.to_geodetic(rows[:, 2], rows[:, 3], np.zeros(len(rows)))
    hlat, hlon, _ = frame.to_geodetic(float(run.start_xy[0]), float(run.start_xy[1]), 0.0)
    fence = run.boundary or rectangle_fence(frame, run.maps["x"], run.maps["y"], str(run.folder))
    meta = tuple({"plan_index": int(r[0]), "sample_index": int(r[1])} for r in rows)
    return Route(np.column_stack([lat, lon]), (hlat, hlon), fence, run.speed_mps, meta)


def write_route(out: Path, route: Route, formats, samples: np.ndarray | None = None) -> list[Path]:
    """Write the route in each of ``formats`` (keys of FORMATS) into ``out``; returns the paths."""
    writers = {"qgc": plan_text, "mavlink": wpl_text, "gpx": gpx_text,
               "geojson": lambda r: geojson_text(r, samples)}
    return [atomic_write_text(out / FORMATS[f], writers[f](route)) for f in formats]


def export_run(folder: str | Path, formats=tuple(FORMATS), plan: int | None = None,
               out: str | Path | None = None) -> list[Path]:
    """Export the run in ``folder`` (see the module docstring); returns the files written."""
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise ConfigError(f"--format: {unknown[0]!r} is not one of {', '.join(FORMATS)}")
    run = read_run(folder)
    route = route_of(run, plan)
    out = Path(folder) / "export" if out is None else Path(out)
    written = write_route(out, route, formats, run.samples)
    x, y = run.maps["x"], run.maps["y"]
    for name, values in zip(MAP_FILES, (run.maps["mean"], np.sqrt(run.maps["var"]))):
        write_geotiff(out / name, x, y, values, run.datum)
        written.append(out / name)
    return written
