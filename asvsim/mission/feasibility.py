"""Before a trial starts: can its world, planner and settings produce a route, and is there a map to learn?

:func:`check_trial` runs in seconds and raises, naming what to change, where the trial
could only fail or hang later:

* the world (WorldError): no reachable water deeper than the sounder's minimum range (the
  boat's transducer depth; 0 m on the ideal kinematic platform), or, on the boat, reachable
  water smaller than the boat itself;
* the planner's settings (ConfigError, naming the dotted key): ``planning.n_waypoints`` above
  the informative planner's candidate cells on reachable water, a ``planning.grid_shape`` with
  none, or whose dynamic programme (or the grid itself) cannot fit in this machine's memory,
  refused before the grid is built; ``capacity``, when the SOGP and the map scoring of that
  many basis vectors cannot fit;
  ``planning.lawnmower_margin_m`` leaving no sweep line; the random planner's water a vanishing
  part of the world's box.

It warns (returned, for the caller to log) when a plan will be slow (the DP's cost estimated
from the grid size: :func:`planning.dp_cost`) and when the field is constant over the
evaluation grid (NMSE, the MSE over the field's variance, is then undefined and reported as
null). The checks read the field's values only relative to the sounder and each other, never
as depths in a plausible range, so a non-depth field (the ocean's grey levels) passes.
"""

from __future__ import annotations

import os
import resource
from dataclasses import dataclass

import numpy as np
from learning import sogp_memory_bytes
from planning import CandidateGrid, NoSweepError, dp_cost, grid_memory_bytes, make_planner

from asvsim.errors import ConfigError, WorldError
from asvsim.mission.config import TrialConfig
from asvsim.mission.loop import build_planner
from asvsim.mission.scoring import scorer_memory_bytes
from asvsim.mission.start import trial_start
from asvsim.world.catalogue import World
from asvsim.world.geofence import Geofence

#: Wall seconds per DP gain evaluation (planning.dp_cost), measured on the 2-core CI-class
#: machine under load with one BLAS thread: 3.4e-7 to 6.6e-7 over k = 144..2500 cells and
#: n = 5..20 waypoints. An estimate for a warning, not a promise.
DP_SECONDS_PER_GAIN = 5e-7
#: The planners that pick candidates of a grid, and the planning key naming its layout.
GRID_PLANNERS = {"informative": "informative_layout", "informative-path": "path_layout"}
#: A lower estimate of the share of a fine candidate grid's cells on reachable water, as a
#: fraction of the reachable share of the world's nodes (about 1 on a fine grid): the DP's
#: memory is estimated with it before the grid is built, and checked exactly after.
GRID_FILL_LOWER = 0.5
#: A plan estimated to take longer than this [s] of wall time is warned about (the default
#: 12 x 12 grid with 10 waypoints: about 0.1 s).
SLOW_PLAN_S = 10.0


@dataclass(frozen=True)
class Checked:
    """What :func:`check_trial` found: the start [m] (2,), the geofence from it, the planner
    ``cfg`` names built over it (None when the caller brings its own), and the warnings."""

    start: np.ndarray
    fence: Geofence
    planner: object | None
    warnings: tuple[str, ...]


def check_trial(cfg: TrialConfig, world: World, *, planner: bool = True,
                memory_bytes: int | None = None) -> Checked:
    """Check ``cfg`` on ``world`` before anything runs (see the module docstring).

    ``planner`` False skips the planner's checks (a trial given its own planner);
    ``memory_bytes``: the memory the learner and a plan may use (None: :func:`memory_limit`).
    """
    start = trial_start(cfg, world)
    fence = Geofence(world.bathymetry, start)
    check_water(cfg, world, fence)
    have = memory_limit() if memory_bytes is None else memory_bytes
    check_learner_memory(cfg, world, have)
    warnings = [w for w in (constant_field_warning(world),) if w]
    built = None
    if planner:
        built = checked_planner(cfg, world, fence, have)
        warnings += [w for w in (slow_plan_warning(cfg, built),) if w]
    return Checked(start, fence, built, tuple(warnings))


def check_water(cfg: TrialConfig, world: World, fence: Geofence) -> None:
    """WorldError if the water reachable from the start has nothing to sound, or (on the boat)
    is smaller than the boat.

    The shallowest bottom a sounder returns from is the boat's transducer depth below the
    waterline (its model's sounder site: asvsim.physics.vessel_params.footprint), and the
    surface (0 m) for the ideal kinematic platform, which reads the field itself.
    """
    boat = None
    if cfg.platform == "mujoco":
        from asvsim.physics.vessel_params import footprint  # MuJoCo only for the boat

        boat = footprint(cfg.mujoco.loop.vessel.model)
    b = world.bathymetry
    floor = 0.0 if boat is None else boat.transducer_depth_m
    depths = b.depth[fence.reachable]
    deepest = float(np.nanmax(depths)) if depths.size else float("nan")
    if not deepest > floor:
        where = "the surface" if boat is None else "the boat's transducer depth"
        raise WorldError(f"world {world.name!r}: no reachable water is deeper than {floor:.3g} m "
                         f"({where}), the deepest is {deepest:.3g} m: the sounder would get no "
                         "return; choose a world with deeper water")
    if boat is None:
        return
    gx, gy = np.meshgrid(b.x, b.y)
    # A node in water stands for the cell it opens (Bathymetry.in_water), one step more.
    span = sorted((float(np.ptp(gx[fence.reachable])) + b.dx, float(np.ptp(gy[fence.reachable])) + b.dy))
    if span[1] < boat.length_m or span[0] < boat.width_m:
        raise WorldError(f"world {world.name!r}: the reachable water ({span[1]:.3g} m x "
                         f"{span[0]:.3g} m) is smaller than the boat ({boat.length_m:.3g} m x "
                         f"{boat.width_m:.3g} m); choose a larger world")


def constant_field_warning(world: World) -> str | None:
    """A warning when the field reads one value at every evaluation node (NMSE undefined)."""
    values = world.eval_grid.values(world.bathymetry)
    if np.ptp(values) > 0:
        return None
    return (f"world {world.name!r}: the field is constant ({float(values[0]):g} at every "
            "evaluation node), so NMSE (MSE / the field's variance) is undefined and reported as null")


def checked_planner(cfg: TrialConfig, world: World, fence: Geofence, memory_bytes: int | None):
    """The planner ``cfg`` names over ``fence``, or ConfigError / WorldError naming what to change
    (``memory_bytes``: what a plan may use; None: no limit)."""
    planning = cfg.planning
    if cfg.planner == "random":
        _check_random(cfg, world, fence)
    if cfg.planner in GRID_PLANNERS:
        _check_grid_memory(cfg, fence, memory_bytes)  # before the grid is built
    try:
        planner = build_planner(cfg, world, fence)
    except NoSweepError:
        raise ConfigError(f"planning.lawnmower_margin_m = {planning.lawnmower_margin_m:g} m: no "
                          f"sweep line crosses the reachable water of world {world.name!r} with "
                          "that clearance from the shore at both ends; lower "
                          "planning.lawnmower_margin_m or choose a larger world") from None
    except ValueError as exc:
        if cfg.planner not in GRID_PLANNERS:
            raise
        # The candidate grid has no cell on reachable water, or fewer than n_waypoints.
        raise ConfigError(_grid_message(cfg, world, fence, exc)) from None
    if cfg.planner == "informative":
        _check_dp_memory(cfg, planner.grid.size, memory_bytes)
    return planner


def _grid_message(cfg: TrialConfig, world: World, fence: Geofence, exc: ValueError) -> str:
    """What to change when an informative planner's candidate grid cannot be built or used."""
    planning = cfg.planning
    shape = list(planning.grid_shape)
    layout = GRID_PLANNERS[cfg.planner]
    try:
        free = CandidateGrid(world.bathymetry.bounds, shape=planning.grid_shape, mask=fence.contains,
                             layout=getattr(planning, layout), margin=planning.lawnmower_margin_m).size
    except ValueError:
        return (f"planning.grid_shape = {shape} (planning.{layout} = {getattr(planning, layout)!r}): "
                f"no candidate of the grid lies on water reachable from the start in world "
                f"{world.name!r}; use a finer planning.grid_shape (or, with the 'edge' layout, a "
                "smaller planning.lawnmower_margin_m)")
    if cfg.planner == "informative" and planning.n_waypoints > free:
        return (f"planning.n_waypoints = {planning.n_waypoints} exceeds the {free} cells of the "
                f"planning.grid_shape = {shape} candidate grid on water reachable from the start "
                f"in world {world.name!r}; lower planning.n_waypoints to at most {free} or use a "
                "finer planning.grid_shape")
    return f"planning: {exc}"


def check_learner_memory(cfg: TrialConfig, world: World, have: int | None) -> None:
    """ConfigError naming ``capacity`` if the SOGP of ``cfg.capacity`` basis vectors and the map
    scoring over the world's evaluation nodes need more than ``have`` bytes (None: no limit)."""
    nodes = len(world.eval_grid.points)
    need = sogp_memory_bytes(cfg.capacity) + scorer_memory_bytes(nodes, cfg.capacity)
    _refuse_over(have, need, f"capacity = {cfg.capacity}: the SOGP of {cfg.capacity} basis vectors and "
                             f"its scoring over {nodes} evaluation nodes", "lower capacity")


def _check_grid_memory(cfg: TrialConfig, fence: Geofence, have: int | None) -> None:
    """ConfigError naming ``planning.grid_shape`` if the informative DP over the cells the grid
    would hold (a lower estimate: GRID_FILL_LOWER) or building the grid itself would need more
    than ``have`` bytes (None: no limit); run before the grid is built."""
    ny, nx = cfg.planning.grid_shape
    if cfg.planner == "informative":
        cells = max(1, int(GRID_FILL_LOWER * ny * nx * float(np.mean(fence.reachable))))
        _check_dp_memory(cfg, cells, have, estimated=True)
    _refuse_over(have, grid_memory_bytes((ny, nx)),
                 f"planning.grid_shape = {[ny, nx]}: building the candidate grid of {ny * nx} nodes",
                 "use a coarser planning.grid_shape")


def _check_dp_memory(cfg: TrialConfig, cells: int, have: int | None, estimated: bool = False) -> None:
    """ConfigError if the DP's working memory over ``cells`` cells (``estimated``: before the
    grid is built) exceeds ``have`` bytes (None: no limit)."""
    n = cfg.planning.n_waypoints
    _refuse_over(have, dp_cost(cells, n).memory_bytes,
                 f"planning.grid_shape = {list(cfg.planning.grid_shape)}: the plan's dynamic "
                 f"programme over {'about ' if estimated else ''}{cells} cells and {n} waypoints",
                 "use a coarser planning.grid_shape or fewer planning.n_waypoints")


def _refuse_over(have: int | None, need: int, what: str, fix: str) -> None:
    """ConfigError "{what} needs N GiB, more than the M GiB of memory here; {fix}" if ``need``
    bytes exceed ``have`` (None: no limit)."""
    if have is not None and need > have:
        raise ConfigError(f"{what} needs {need / 2**30:.3g} GiB, more than the {have / 2**30:.3g} "
                          f"GiB of memory here; {fix}")


def memory_limit() -> int | None:
    """Bytes this process may use: the physical memory, or the address-space limit (``ulimit
    -v``) if lower; None where the OS says neither."""
    limits = []
    try:
        limits.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        limits.append(soft)
    return min(limits) if limits else None


def slow_plan_warning(cfg: TrialConfig, planner) -> str | None:
    """A warning when each informative plan is estimated to take over SLOW_PLAN_S of wall time."""
    if cfg.planner != "informative":
        return None
    cost = dp_cost(planner.grid.size, cfg.planning.n_waypoints)
    seconds = cost.gains * DP_SECONDS_PER_GAIN
    if seconds <= SLOW_PLAN_S:
        return None
    return (f"planning.grid_shape = {list(cfg.planning.grid_shape)} gives {planner.grid.size} "
            f"candidate cells: each plan with planning.n_waypoints = {cfg.planning.n_waypoints} "
            f"is estimated at {seconds:.3g} s ({cost.memory_bytes / 2**20:.3g} MiB); a coarser "
            "grid plans faster (the paper's is [12, 12])")


def _check_random(cfg: TrialConfig, world: World, fence: Geofence) -> None:
    """WorldError if the random planner cannot draw its waypoints on the reachable water.

    The draw uses its own generator, so the trial's random stream is left untouched."""
    probe = make_planner("random", n_waypoints=cfg.planning.n_waypoints, rng=np.random.default_rng(0),
                         bounds=world.bathymetry.bounds, mask=fence.contains)
    try:
        probe.sample()
    except ValueError:
        raise WorldError(f"world {world.name!r}: the water reachable from the start is too small "
                         "a part of the world's box for the random planner to draw waypoints in; "
                         "choose a world with more water or another planner") from None
