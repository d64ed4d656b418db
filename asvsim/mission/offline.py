"""``asvsim plan``: the learner and the planner on real soundings, offline -- how the method goes to a lake.

Given the soundings so far (a CSV in lat/lon, read as world soundings are: asvsim.world.files),
the lake's boundary (GeoJSON or a ``.plan`` geofence) and the boat's position (lat, lon):

1. The local frame's datum is ``site.datum``, else the centre of the boundary's lat/lon box.
   A position outside the boundary, or soundings more than half of which fall outside it
   (swapped or wrong coordinates), are errors; a few outside are a warning.
2. The water is the boundary's inside on a grid of ``site.cell_m`` (default: the boundary's
   longer side / DEFAULT_CELLS) -- a water mask only (it holds a placeholder depth of 1 m: the
   depth is what the model learns), which bounds the planner and routes legs around islands.
3. The SOGP starts from the trial's initial hyperparameters (``gp``), absorbs every sounding in
   file order and re-estimates its hyperparameters by LOO-CV within ``refit_bounds`` and
   learning's acceptance rules (issue 10), up to MAX_REFITS times while fits are accepted.
4. The informative planner (MI + DP + open TSP, ``planning``) picks the next ``n_waypoints``
   from the position; legs are detoured around land.

Written into ``out``: ``route.plan`` (home = the position, geofence = the boundary),
``route.geojson`` (route, waypoints, soundings, boundary), ``mean.tif``/``std.tif`` (the
current map and its standard deviation [m], NaN outside the boundary) and ``map.png``.
``out`` must be absent or an empty folder (checked first); it appears only once complete.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.core.geo import Datum, LocalFrame
from asvsim.core.io import atomic_write_png
from asvsim.errors import WorldError
from asvsim.mission.config import TrialConfig
from asvsim.mission.export import write_route
from asvsim.mission.feasibility import check_learner_memory, checked_planner, memory_limit
from asvsim.mission.formats import Route, write_geotiff
from asvsim.mission.loop import (
    initial_model,
    planning_start,
    refit_bounds,
)
from asvsim.mission.trial import RunFolder
from asvsim.world.bathymetry import Bathymetry
from asvsim.world.boundary import Boundary, inside_rings, read_boundary
from asvsim.world.catalogue import EvalGrid, World
from asvsim.world.fields import StaticField
from asvsim.world.files import read_soundings
from asvsim.world.geofence import Geofence

log = logging.getLogger(__name__)

#: Grid cells along the boundary's longer side when site.cell_m is not given.
DEFAULT_CELLS = 150
#: Re-estimations tried in a row while each is accepted.
MAX_REFITS = 3
#: Soundings outside the boundary above this fraction are an error (wrong or swapped coordinates).
MAX_OUTSIDE_FRACTION = 0.5
#: The water grid's placeholder depth [m] (the mask is all that is used of it).
PLACEHOLDER_DEPTH_M = 1.0


@dataclass(frozen=True, eq=False)
class OfflinePlan:
    """The result: ``waypoints_xy`` (k, 2) ENU [m] as planned, ``route_xy`` (r, 2) with detours,
    ``route_latlon`` (r, 2) [deg], ``start_xy`` (2,) [m], the datum, the refit reports (dicts),
    the final model and the files written."""

    waypoints_xy: np.ndarray
    route_xy: np.ndarray
    route_latlon: np.ndarray
    start_xy: np.ndarray
    datum: Datum
    refits: list
    model: object
    files: list


def _datum(cfg: TrialConfig, boundary: Boundary) -> Datum:
    if cfg.site.datum is not None:
        return Datum(*cfg.site.datum)
    pts = np.vstack(boundary.rings())
    return Datum(lat0=0.5 * float(pts[:, 0].min() + pts[:, 0].max()),
                 lon0=0.5 * float(pts[:, 1].min() + pts[:, 1].max()))


def water_world(cfg: TrialConfig, boundary: Boundary, datum: Datum) -> World:
    """The boundary's inside as a world of placeholder depth (the planner's and the router's water)."""
    rings = boundary.local_rings(LocalFrame(datum))
    pts = np.vstack(rings)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    cell = cfg.site.cell_m if cfg.site.cell_m is not None else float(max(hi - lo)) / DEFAULT_CELLS
    x = lo[0] + cell * np.arange(int((hi[0] - lo[0]) / cell) + 2)
    y = lo[1] + cell * np.arange(int((hi[1] - lo[1]) / cell) + 2)
    gx, gy = np.meshgrid(x, y)
    depth = np.where(inside_rings(rings, gx, gy), PLACEHOLDER_DEPTH_M, np.nan)
    if np.isfinite(depth).sum() < 4:
        raise WorldError(f"{boundary.source}: the boundary holds fewer than 4 grid nodes of {cell:.3g} m "
                         "(give a smaller site.cell_m)")
    bathy = Bathymetry(x, y, depth, name=Path(boundary.source).name)
    return World(name=bathy.name, field=StaticField(bathy), datum=datum,
                 eval_grid=EvalGrid.of(bathy, cfg.eval_max_nodes),
                 default_start=np.array([0.0, 0.0]), boundary=boundary)


def _check_inside(boundary: Boundary, frame: LocalFrame, xy: np.ndarray, what: str, where: str) -> np.ndarray:
    inside = boundary.contains(frame, xy[:, 0], xy[:, 1])
    outside = int((~inside).sum())
    if outside > MAX_OUTSIDE_FRACTION * len(xy):
        raise WorldError(f"{where}: {outside} of {len(xy)} {what} lie outside the boundary {boundary.source} "
                         "(wrong lake, or latitude and longitude swapped?)")
    if outside:
        log.warning("%s: %d of %d %s lie outside the boundary %s", where, outside, len(xy), what, boundary.source)
    return inside


def fit_model(cfg: TrialConfig, world: World, xy: np.ndarray, depth: np.ndarray):
    """The SOGP on the soundings, with up to MAX_REFITS accepted LOO-CV re-estimations; (model, reports)."""
    model = initial_model(cfg, world, prior_mean=float(depth[0]))
    model.update_batch(xy, depth)
    reports = []
    while len(reports) < MAX_REFITS and model.n_bv >= cfg.gp.min_refit_bv:
        report = model.refit_hyperparameters(method=cfg.gp.refit_method, bounds=refit_bounds(cfg, world, depth))
        reports.append(report.to_dict())
        if not report.accepted:
            log.info("re-estimation %d refused (%s)", len(reports), report.reason)
            break
    return model, reports


def plan_offline(soundings: str | Path, boundary: str | Path, position: tuple[float, float], out: str | Path,
                 cfg: TrialConfig | None = None, n_waypoints: int | None = None) -> OfflinePlan:
    """Fit, plan and write (see the module docstring). ``position``: the boat's (lat, lon) [deg]."""
    target = RunFolder(out)  # a wrong --out fails before any work
    cfg = TrialConfig(planner="informative", samples=1) if cfg is None else cfg
    if n_waypoints is not None:
        cfg = dataclasses.replace(cfg, planning=dataclasses.replace(cfg.planning, n_waypoints=n_waypoints))
    fence_shape = read_boundary(boundary)
    datum = _datum(cfg, fence_shape)
    frame = LocalFrame(datum)
    lat, lon = (float(v) for v in position)
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise WorldError(f"--position: lat {lat:g}, lon {lon:g} is out of range (lat -90..90, lon -180..180)")
    e, n, _ = frame.to_enu(lat, lon, 0.0)
    here = np.array([e, n])
    if not bool(fence_shape.contains(frame, here[0], here[1])):
        raise WorldError(f"--position ({lat:g}, {lon:g}) is outside the boundary {fence_shape.source}")
    site = dataclasses.replace(cfg.site, datum=(datum.lat0, datum.lon0))
    data = read_soundings(soundings, site)
    _check_inside(fence_shape, frame, data.xy, "soundings", str(soundings))
    world = water_world(cfg, fence_shape, datum)
    fence = Geofence(world.bathymetry, here)
    start, snapped = planning_start(fence, world, here)  # a position by the shore: from the nearest water node
    # The trial's checks, before anything large is allocated (a config may ask for any size).
    cfg = dataclasses.replace(cfg, planner="informative")
    limit = memory_limit()
    check_learner_memory(cfg, world, limit)
    planner = checked_planner(cfg, world, fence, limit)
    model, reports = fit_model(cfg, world, data.xy, data.depth)
    waypoints = np.asarray(planner.plan(model, start), dtype=float).reshape(-1, 2)
    route = fence.route(start, waypoints)
    if snapped:
        route = np.vstack([start, route])
    rlat, rlon, _ = frame.to_geodetic(route[:, 0], route[:, 1], np.zeros(len(route)))
    route_ll = np.column_stack([np.atleast_1d(rlat), np.atleast_1d(rlon)])
    slat, slon, _ = frame.to_geodetic(data.xy[:, 0], data.xy[:, 1], np.zeros(len(data.xy)))
    with target:
        files = write_route(target.path, Route(route_ll, (lat, lon), fence_shape, cfg.speed_mps),
                            ("qgc", "geojson"), np.column_stack([slat, slon, data.depth]))
        files += _write_maps(target.path, world, model, data.xy, route, here)
    return OfflinePlan(waypoints, route, route_ll, here, datum, reports, model, target.final_paths(files))


def _write_maps(out: Path, world: World, model, soundings_xy: np.ndarray, route: np.ndarray,
                here: np.ndarray) -> list[Path]:
    """mean.tif, std.tif and map.png of the model on the water grid."""
    b = world.bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    wet = np.isfinite(b.depth)
    mean, std = np.full(b.depth.shape, np.nan), np.full(b.depth.shape, np.nan)
    mu, var = model.predict(np.column_stack([gx[wet], gy[wet]]))
    mean[wet], std[wet] = mu, np.sqrt(var)
    write_geotiff(out / "mean.tif", b.x, b.y, mean, world.datum)
    write_geotiff(out / "std.tif", b.x, b.y, std, world.datum)
    from matplotlib.figure import Figure

    from asvsim.mission.figures import DPI, LAND_COLOUR

    fig = Figure(figsize=(11.0, 4.8))
    for k, (values, label) in enumerate(((mean, "predicted depth [m]"), (std, "standard deviation [m]"))):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.set_facecolor(LAND_COLOUR)
        mesh = ax.pcolormesh(b.x, b.y, values, shading="nearest", cmap="viridis_r" if k == 0 else "magma")
        fig.colorbar(mesh, ax=ax, label=label)
        ax.plot(soundings_xy[:, 0], soundings_xy[:, 1], ".", color="white", ms=2, label="soundings")
        ax.plot(*np.vstack([here, route]).T, "-o", color="red", ms=3, lw=1, label="next route")
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_aspect("equal")
    fig.axes[0].legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    atomic_write_png(out / "map.png", fig, DPI)
    return [out / "mean.tif", out / "std.tif", out / "map.png"]
