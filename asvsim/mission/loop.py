"""The paper's Algorithm 2 over a platform: plan, order, travel, sample, learn, re-estimate, re-plan.

::

    SOGP with the initial hyperparameters (prior mean: the first sounding's depth)
    while the budget lasts:
        rho = 0                                     (replacements since the last plan)
        start = position, or the nearest reachable water node if off the water
        waypoints = planner.plan(SOGP, start)       (informative: MI + DP + open TSP)
        route = the waypoints, detoured around land (asvsim.world.geofence)
        park for the re-planning time (MuJoCo platform; charged as simulated time)
        for each ping along the route:
            SOGP.update(estimated position, measured depth)   (dropouts skipped)
            if rho > rho0: re-centre the prior mean and re-estimate the hyperparameters
                           by LOO-CV on the BV set, inside physical bounds (refit_bounds),
                           and break to re-plan (unless the planner is a fixed sweep)
        (a finished route also re-plans; an exhausted sweep is started again)

A "sample" is one SOGP update; metrics are recorded after each one (see
:class:`~asvsim.mission.trial.Recorder`). The budget is ``samples`` (if set) and
``duration_s`` of simulated time (if > 0), whichever ends first.

Only this module (with asvsim.cli, asvsim.mission.trial and asvsim.platforms.carriers) brings
the physical core, ``learning`` and ``planning`` together.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from learning import SparseOnlineGP, SquaredExponentialARD
from planning import make_planner

from asvsim.core import rng
from asvsim.errors import ConfigError
from asvsim.core.config import bounds, check_bounds
from asvsim.core.geo import Datum, LocalFrame
from asvsim.world.geofence import Geofence
from asvsim.platforms.carriers import KinematicPlatform, MujocoConfig, MujocoPlatform
from asvsim.mission.trial import Recorder, RunFolder, write_outputs
from asvsim.world.catalogue import World, load_world

log = logging.getLogger(__name__)

PLANNER_NAMES = ("informative", "lawnmower-high", "lawnmower-low", "random")
PLATFORM_NAMES = ("kinematic", "mujoco")


@dataclass(frozen=True)
class GPConfig:
    """Initial SOGP hyperparameters: the paper's lake trial.

    signal_var sf2 [m^2] = e^4, noise_var sn2 [m^2] = e^-2, and the lengthscale
    e^-8 degrees, converted to metres at the world's datum (east: along a
    parallel, north: along a meridian; 31 m and 37 m at the paper's site).
    ``lengthscales_m`` (east, north) replaces the conversion when given.
    novelty_tol: a ping joins the BV set when its novelty exceeds this fraction
    of sf2. refit_method: the LOO-CV optimiser ("lbfgs" or the paper's
    "gradient_ascent"). min_refit_bv: no re-estimation on a BV set smaller than
    this (LOO-CV on a handful of points is noise); rho then keeps growing until
    it is allowed.

    Re-estimation box (see :func:`refit_bounds`), with v the variance [m^2] of
    the depths sampled so far, floored at ``refit_min_var`` [m^2]:
    sf2 in ``refit_signal_var_factors`` x v; each lengthscale between
    ``refit_min_lengthscale_m`` [m] and the world's larger side; sn2 between
    ``refit_min_noise_var`` [m^2] and v.
    """

    signal_var: float = field(default=math.exp(4.0), metadata=bounds(gt=0))
    noise_var: float = field(default=math.exp(-2.0), metadata=bounds(gt=0))
    lengthscale_deg: float = field(default=math.exp(-8.0), metadata=bounds(gt=0, lt=1))
    lengthscales_m: tuple[float, float] | None = field(default=None, metadata=bounds(gt=0))
    novelty_tol: float = field(default=1e-6, metadata=bounds(ge=0, lt=1))
    refit_method: str = field(default="lbfgs", metadata=bounds(choices=("lbfgs", "gradient_ascent")))
    min_refit_bv: int = field(default=10, metadata=bounds(ge=2))
    refit_signal_var_factors: tuple[float, float] = field(default=(0.1, 4.0), metadata=bounds(gt=0))
    refit_min_var: float = field(default=1.0, metadata=bounds(gt=0))
    refit_min_lengthscale_m: float = field(default=5.0, metadata=bounds(gt=0))
    refit_min_noise_var: float = field(default=1e-4, metadata=bounds(gt=0))

    def __post_init__(self) -> None:
        low, high = self.refit_signal_var_factors
        if low >= high:
            raise ConfigError(f"gp.refit_signal_var_factors: need low < high, got {self.refit_signal_var_factors}")
        if self.refit_min_noise_var >= self.refit_min_var:
            raise ConfigError(f"gp.refit_min_noise_var ({self.refit_min_noise_var:g}) must be below "
                              f"gp.refit_min_var ({self.refit_min_var:g})")


@dataclass(frozen=True)
class PlanningConfig:
    """Planner options.

    n_waypoints: sampling locations per plan (informative, random);
    grid_shape: (ny, nx) candidate grid of the informative planner (the paper's 12 x 12);
    replan_charge: how long the boat parks per re-plan (MuJoCo platform), charged
    as simulated time. "fixed" (default) charges ``replan_fixed_s`` per re-plan,
    which keeps the run independent of the machine (same seed and config,
    identical files); "wall" charges the measured wall time of re-estimation plus
    planning, which is realistic for this computer but not reproducible.
    lawnmower_margin_m: the lawnmower's lines stop this far [m] short of the
    shore (or the world's edge) at both ends. The boat overshoots its turns by
    a metre or two and its sounder, which reports the shallowest return in its
    cone, then echoes off the edge: pings several metres too shallow.
    """

    n_waypoints: int = field(default=10, metadata=bounds(ge=1))
    grid_shape: tuple[int, int] = field(default=(12, 12), metadata=bounds(ge=1))
    replan_charge: str = field(default="fixed", metadata=bounds(choices=("wall", "fixed")))
    replan_fixed_s: float = field(default=1.0, metadata=bounds(ge=0))
    lawnmower_margin_m: float = field(default=5.0, metadata=bounds(ge=0))


@dataclass(frozen=True)
class KinematicConfig:
    """The ideal platform: one ping per ``step_m`` [m]; None = one cell of the world's grid."""

    step_m: float | None = field(default=None, metadata=bounds(gt=0))


@dataclass(frozen=True)
class TrialConfig:
    """One closed-loop trial. Defaults: the paper's lake trial on the MuJoCo boat, 1200 s.

    world: see asvsim.world.catalogue; planner: one of PLANNER_NAMES; platform: one of
    PLATFORM_NAMES; samples: stop after this many SOGP updates (None: no limit);
    duration_s: stop after this much simulated time (0: no limit); seed: the one
    integer every random stream derives from; rho0: re-estimation threshold on
    rho = BV replacements / capacity; capacity: BV set size m; speed_mps,
    ping_hz: cruise speed and sounder rate; start_xy: start [m, ENU] (None: the
    world's default, mid-lake); eval_max_nodes: evaluation grid size limit;
    dynamic_period_samples: samples per frame of a dynamic world.
    """

    world: str = "lake"
    planner: str = field(default="informative", metadata=bounds(choices=PLANNER_NAMES))
    platform: str = field(default="mujoco", metadata=bounds(choices=PLATFORM_NAMES))
    samples: int | None = field(default=None, metadata=bounds(ge=1))
    duration_s: float = field(default=1200.0, metadata=bounds(ge=0))
    seed: int = field(default=0, metadata=bounds(ge=0))
    rho0: float = field(default=0.6, metadata=bounds(gt=0, le=1))
    capacity: int = field(default=100, metadata=bounds(ge=2))
    speed_mps: float = field(default=1.5, metadata=bounds(gt=0))
    ping_hz: float = field(default=1.0, metadata=bounds(gt=0))
    start_xy: tuple[float, float] | None = None
    eval_max_nodes: int = field(default=2048, metadata=bounds(ge=4))
    dynamic_period_samples: int = field(default=200, metadata=bounds(ge=1))
    gp: GPConfig = field(default_factory=GPConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)
    kinematic: KinematicConfig = field(default_factory=KinematicConfig)
    mujoco: MujocoConfig = field(default_factory=MujocoConfig)

    def __post_init__(self) -> None:
        if self.samples is None and self.duration_s == 0:
            raise ConfigError("samples / duration_s: give a sample count or a duration > 0 (the trial must end)")
        check_bounds(self)  # names, types and ranges, also for a TrialConfig built in code


def lengthscales_m(gp: GPConfig, datum: Datum) -> np.ndarray:
    """The SE lengthscales (east, north) [m]: ``gp.lengthscales_m`` or e^-8 degrees at ``datum``."""
    if gp.lengthscales_m is not None:
        return np.array(gp.lengthscales_m, dtype=float)
    d = gp.lengthscale_deg
    e, n, _ = LocalFrame(datum).to_enu([datum.lat0, datum.lat0 + d], [datum.lon0 + d, datum.lon0], [0.0, 0.0])
    return np.array([float(e[0]), float(n[1])])


def initial_model(cfg: TrialConfig, world: World, prior_mean: float = 0.0) -> SparseOnlineGP:
    """The SOGP with the configured initial hyperparameters and ``prior_mean`` [m] (inputs: ENU metres)."""
    kernel = SquaredExponentialARD(cfg.gp.signal_var, lengthscales_m(cfg.gp, world.datum))
    return SparseOnlineGP(kernel, cfg.gp.noise_var, capacity=cfg.capacity, novelty_tol=cfg.gp.novelty_tol,
                          prior_mean=prior_mean)


def refit_bounds(cfg: TrialConfig, world: World, depths) -> np.ndarray:
    """(4, 2) box of [log sf2, log l_east, log l_north, log sn2] for a re-estimation after ``depths`` [m].

    With v = max(var(depths), gp.refit_min_var) [m^2]: sf2 in
    gp.refit_signal_var_factors x v (the map's prior spread is about the
    spread of the soundings); each lengthscale [m] between
    gp.refit_min_lengthscale_m and the world's larger side (shorter cannot be
    resolved by the sampling, longer than the world is a plane); sn2 [m^2]
    between gp.refit_min_noise_var and v (the noise cannot exceed the spread).
    """
    v = max(float(np.var(depths)), cfg.gp.refit_min_var)
    low_f, high_f = cfg.gp.refit_signal_var_factors
    xmin, xmax, ymin, ymax = world.bathymetry.bounds
    extent = max(xmax - xmin, ymax - ymin)
    l_min = min(cfg.gp.refit_min_lengthscale_m, extent)
    rows = [(low_f * v, high_f * v), (l_min, extent), (l_min, extent), (cfg.gp.refit_min_noise_var, v)]
    return np.log(np.array(rows))


def kinematic_step(cfg: TrialConfig, world: World) -> float:
    """Distance [m] between the kinematic platform's samples: ``kinematic.step_m`` or one grid cell."""
    if cfg.kinematic.step_m is not None:
        return cfg.kinematic.step_m
    return min(world.bathymetry.dx, world.bathymetry.dy)


def build_planner(cfg: TrialConfig, world: World, fence: Geofence):
    """The named planner over the world's bounds, restricted to water reachable from the start.

    The lawnmower's lines end planning.lawnmower_margin_m [m] short of the shore.
    Its presets are sized in samples: a sweep of length L [m] takes
    L ping_hz / speed_mps pings on the boat and L / step on the kinematic
    platform (passed as speed = step [m] at 1 Hz: one sample per step).
    """
    common = dict(bounds=world.bathymetry.bounds, mask=fence.contains)
    if cfg.planner == "informative":
        return make_planner("informative", n_waypoints=cfg.planning.n_waypoints,
                            shape=cfg.planning.grid_shape, **common)
    if cfg.planner == "random":
        return make_planner("random", n_waypoints=cfg.planning.n_waypoints,
                            rng=rng.stream(cfg.seed, "planning.random"), **common)
    if cfg.platform == "kinematic":
        speed, ping_rate = kinematic_step(cfg, world), 1.0
    else:
        speed, ping_rate = cfg.speed_mps, cfg.ping_hz
    return make_planner(cfg.planner, speed=speed, ping_rate=ping_rate,
                        margin=cfg.planning.lawnmower_margin_m, **common)


def make_platform(cfg: TrialConfig, world: World, start: np.ndarray):
    """The configured platform at ``start``."""
    if cfg.platform == "kinematic":
        return KinematicPlatform(world, start, kinematic_step(cfg, world), cfg.speed_mps)
    return MujocoPlatform(cfg.mujoco, world, start, cfg.seed, cfg.speed_mps, cfg.ping_hz)


def planning_start(fence: Geofence, world: World, position) -> tuple[np.ndarray, bool]:
    """Where to plan from: ``position`` [m] if it is reachable water, else the nearest reachable node.

    The boat's estimated position can leave the water (pushed out of the world by
    a current, or onto a shore): then the plan starts from the nearest grid node
    of reachable water (logged as a warning) and the route goes there first.
    Returns (start (2,) [m], snapped).
    """
    p = np.asarray(position, dtype=float)
    if bool(fence.contains(p[0], p[1])):
        return p, False
    b = world.bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    d2 = np.where(fence.contains(gx, gy), (gx - p[0]) ** 2 + (gy - p[1]) ** 2, np.inf)
    j, i = np.unravel_index(int(np.argmin(d2)), d2.shape)
    start = np.array([gx[j, i], gy[j, i]])
    log.warning("position (%.1f, %.1f) m is outside the reachable water of %s: planning from (%.1f, %.1f) m",
                p[0], p[1], world.name, start[0], start[1])
    return start, True


class Budget:
    """When the trial ends: ``samples`` SOGP updates or ``duration_s`` simulated seconds."""

    def __init__(self, cfg: TrialConfig):
        self.samples = cfg.samples
        self.duration_s = cfg.duration_s if cfg.duration_s > 0 else math.inf

    def spent(self, samples: int, sim_time: float) -> bool:
        return (self.samples is not None and samples >= self.samples) or sim_time >= self.duration_s

    def time_left(self, sim_time: float) -> float:
        return max(0.0, self.duration_s - sim_time)


#: Consecutive plans that yield neither a sample nor simulated time before the loop gives up.
MAX_IDLE_PLANS = 5


def run_mission(cfg: TrialConfig, world: World, recorder, progress=None) -> SparseOnlineGP:
    """Run Algorithm 2 of ``cfg`` on ``world``, feeding ``recorder``; returns the final SOGP.

    ``recorder`` receives ``ping(ping, sample_index_or_None)``, ``sample(model,
    platform, reestimated)``, ``replan(samples, wall_s, charged_s)`` and ``refit(info)``;
    ``progress(samples, sim_time_s)``, if given, is called after every sample.
    """
    start = world.check_start(cfg.start_xy if cfg.start_xy is not None else world.default_start)
    fence = Geofence(world.bathymetry, start)
    model = initial_model(cfg, world)
    planner = build_planner(cfg, world, fence)
    budget = Budget(cfg)
    platform = make_platform(cfg, world, start)
    depths: list[float] = []  # every sample's measured depth [m], for the re-estimation bounds
    samples, idle, compute_s = 0, 0, 0.0
    try:
        while not budget.spent(samples, platform.time):
            model.reset_replacements()  # rho = 0 (Algorithm 2, line 3)
            t0 = time.perf_counter()
            here, snapped = planning_start(fence, world, platform.position)
            waypoints = planner.plan(model, here)
            if len(waypoints) == 0 and planner.exhausted:
                planner.reset()  # a finished sweep starts over while the budget lasts
                waypoints = planner.plan(model, here)
            route = fence.route(here, waypoints)
            if snapped:
                route = np.vstack([here, route])  # back to water first
            compute_s += time.perf_counter() - t0
            charge = compute_s if cfg.planning.replan_charge == "wall" else cfg.planning.replan_fixed_s
            charge = min(charge, budget.time_left(platform.time))
            recorder.replan(samples, compute_s, platform.hold(charge))
            compute_s = 0.0
            before = (samples, platform.time)
            for ping in platform.travel(route):
                if not math.isfinite(ping.measured):
                    recorder.ping(ping, None)
                    if budget.spent(samples, platform.time):
                        break  # a run of dropouts must not outlast the time budget
                    continue
                recorder.ping(ping, samples)
                if samples == 0:
                    # The map starts from the first sounding's depth, not 0 m (the model is still empty).
                    model = initial_model(cfg, world, prior_mean=ping.measured)
                model.update((ping.est_x, ping.est_y), ping.measured)
                depths.append(ping.measured)
                samples += 1
                # rho = BV replacements since the reset / capacity (learning.SparseOnlineGP.rho)
                reestimated = model.rho > cfg.rho0 and model.n_bv >= cfg.gp.min_refit_bv
                if reestimated:
                    t0 = time.perf_counter()
                    box = refit_bounds(cfg, world, depths)
                    recorder.refit(model.refit_hyperparameters(method=cfg.gp.refit_method, bounds=box))
                    model.reset_replacements()  # "since the last re-estimation", also if the path goes on
                    compute_s += time.perf_counter() - t0
                recorder.sample(model, platform, reestimated)
                if progress is not None:
                    progress(samples, platform.time)
                if budget.spent(samples, platform.time):
                    break
                if reestimated:
                    if not planner.exhausted:
                        break  # Algorithm 2: re-plan with the new hyperparameters
                    compute_s = 0.0  # a fixed sweep goes on: the boat fits on the move, unparked
            idle = idle + 1 if (samples, platform.time) == before else 0
            if idle >= MAX_IDLE_PLANS:
                raise RuntimeError(f"planner {cfg.planner!r} produced {MAX_IDLE_PLANS} plans in a row "
                                   f"that neither sampled nor moved the platform (at {platform.position})")
    finally:
        platform.close()
    return model


def run_trial(cfg: TrialConfig, out_dir: str | Path, progress: bool = True, figures: bool = True) -> dict:
    """Run the trial ``cfg`` and write its folder ``out_dir`` (see asvsim.mission.trial); returns summary.json's dict.

    The world is loaded (and the start checked) before any folder exists; the
    folder is assembled under a temporary sibling name and renamed into place
    only when every file is written, so a failed run leaves no folder that
    looks complete.
    """
    if not isinstance(cfg, TrialConfig):
        raise TypeError(f"cfg must be a TrialConfig, got {type(cfg).__name__}")
    world = load_trial_world(cfg)
    world.check_start(cfg.start_xy if cfg.start_xy is not None else world.default_start)
    # The bar counts samples when they are the budget, else simulated seconds.
    by_samples = cfg.samples is not None
    total = cfg.samples if by_samples else cfg.duration_s
    with RunFolder(out_dir) as folder:
        recorder = Recorder(world)
        wall0 = time.perf_counter()
        with tqdm(total=total, disable=not progress, unit="sample" if by_samples else "sim s",
                  desc=f"trial {cfg.planner}/{cfg.platform}", leave=False) as bar:
            def advance(samples: int, sim_time: float) -> None:
                # Whole simulated seconds keep the bar's counter readable.
                bar.update((samples if by_samples else int(min(sim_time, total))) - bar.n)

            model = run_mission(cfg, world, recorder, progress=advance)
        wall = time.perf_counter() - wall0
        summary = recorder.summary(cfg, model, wall_time_s=wall)
        write_outputs(folder.path, cfg, world, recorder, model, summary, figures=figures)
    return summary


def load_trial_world(cfg: TrialConfig) -> World:
    """The world of ``cfg`` with its evaluation-grid and dynamic-frame options."""
    return load_world(cfg.world, eval_max_nodes=cfg.eval_max_nodes,
                      dynamic_period_samples=cfg.dynamic_period_samples)
