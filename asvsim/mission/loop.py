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

The steps are :class:`Mission`'s: ``plan`` (plan, route, park), ``travel`` (follow the route,
``absorb`` each ping) and ``reestimate``. The planner, the platform and the initial model can be
passed to :func:`run_mission` (defaults: the ones the config names).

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
from collections import deque
from dataclasses import replace

import numpy as np

from asvsim.core import rng
from asvsim.core.geo import Datum, LocalFrame
from asvsim.errors import SimulationDiverged
from asvsim.mission.config import GPConfig, TrialConfig
from asvsim.mission.start import trial_start
from asvsim.platforms.carriers import KinematicPlatform, MujocoPlatform
from asvsim.sensors.sounder import Ping
from asvsim.world.catalogue import World
from asvsim.world.geofence import Geofence
from learning import SOGPBreakdown, SparseOnlineGP, SquaredExponentialARD
from planning import make_planner

log = logging.getLogger(__name__)

def lengthscales_m(gp: GPConfig, datum: Datum) -> np.ndarray:
    """The SE lengthscales (east, north) [m]: ``gp.lengthscales_m`` or e^-8 degrees at ``datum``."""
    if gp.lengthscales_m is not None:
        return np.array(gp.lengthscales_m, dtype=float)
    d = gp.lengthscale_deg
    e, n, _ = LocalFrame(datum).to_enu([datum.lat0, datum.lat0 + d], [datum.lon0 + d, datum.lon0], [0.0, 0.0])
    return np.array([float(e[0]), float(n[1])])


def initial_model(cfg: TrialConfig, world: World, prior_mean: float = 0.0) -> SparseOnlineGP:
    """The SOGP with the configured initial hyperparameters and ``prior_mean`` [m] (inputs: ENU metres).

    The constant mean is uncertain with variance gp.mean_var_factor x sf2 (see GPConfig).
    """
    sf2 = cfg.gp.signal_var
    kernel = SquaredExponentialARD(sf2, lengthscales_m(cfg.gp, world.datum),
                                   mean_var=cfg.gp.mean_var_factor * sf2)
    return SparseOnlineGP(kernel, cfg.gp.noise_var, capacity=cfg.capacity, novelty_tol=cfg.gp.novelty_tol,
                          prior_mean=prior_mean, history=cfg.gp.history)


def with_world_gp_defaults(cfg: TrialConfig, world: World) -> TrialConfig:
    """``cfg`` with the world's own initial GP hyperparameters where ``gp`` leaves them at their defaults.

    The ocean supplies the paper's sn2 = e^-2, sf2 = e^2, l = e^1 px; the lakes supply none
    and keep GPConfig's. The resolved values are what config.toml records.
    """
    own = world.gp_defaults
    if own is None:
        return cfg
    gp, default = cfg.gp, GPConfig()
    changes = {}
    if gp.signal_var == default.signal_var:
        changes["signal_var"] = float(own.signal_var)
    if gp.noise_var == default.noise_var:
        changes["noise_var"] = float(own.noise_var)
    if gp.lengthscales_m is None and gp.lengthscale_deg == default.lengthscale_deg:
        changes["lengthscales_m"] = tuple(float(v) for v in own.lengthscales_m)
    return replace(cfg, gp=replace(gp, **changes)) if changes else cfg


def refit_bounds(cfg: TrialConfig, world: World, depths) -> np.ndarray:
    """(4, 2) box of [log sf2, log l_east, log l_north, log sn2] for a re-estimation after ``depths`` [m].

    With v = max(var(depths), gp.refit_min_var) [m^2]: sf2 in
    gp.refit_signal_var_factors x v (the map's prior spread is about the
    spread of the soundings); each lengthscale [m] between
    gp.refit_min_lengthscale_m and the world's larger side (shorter cannot be
    resolved by the sampling, longer than the world is a plane); sn2 [m^2]
    between max(gp.refit_min_noise_var, gp.refit_min_noise_ratio v) and v (the noise cannot
    exceed the spread, nor be so far below it that the SOGP's updates lose their accuracy). The
    noise row's low end is a stated floor (the re-estimation accepts a fit on it, see
    Mission.reestimate); the mean's variance moves with sf2 (gp.mean_var_factor x sf2).
    """
    v = max(float(np.var(depths)), cfg.gp.refit_min_var)
    low_f, high_f = cfg.gp.refit_signal_var_factors
    xmin, xmax, ymin, ymax = world.bathymetry.bounds
    extent = max(xmax - xmin, ymax - ymin)
    l_min = min(cfg.gp.refit_min_lengthscale_m, extent)
    sf2_low = low_f * v
    # A noise far below the signal makes K(BV, BV) + sn2 I near-singular and the SOGP's
    # rank-one updates diverge (measured: sn2 = 3e-4 against sf2 = 4000 on the ocean's grey
    # scale blew the map up to 1e250 within 5 samples), so the floor scales with the spread.
    sn2_low = max(cfg.gp.refit_min_noise_var, cfg.gp.refit_min_noise_ratio * v)
    rows = [(sf2_low, max(high_f * v, sf2_low)), (l_min, extent), (l_min, extent),
            (sn2_low, max(v, sn2_low))]
    return np.log(np.array(rows))


def kinematic_step(cfg: TrialConfig, world: World) -> float:
    """Distance [m] between the kinematic platform's samples: ``kinematic.step_m`` or one grid cell."""
    if cfg.kinematic.step_m is not None:
        return cfg.kinematic.step_m
    return min(world.bathymetry.dx, world.bathymetry.dy)


def build_planner(cfg: TrialConfig, world: World, fence: Geofence):
    """The named planner over the world's bounds, restricted to water reachable from the start.

    The lawnmower's lines end planning.lawnmower_margin_m [m] short of the shore, and the
    "edge" candidates of the informative planners come as near it. The lawnmower's presets
    are sized in samples and informative-path prices every ping: on the boat one ping per
    speed_mps / ping_hz metres, on the kinematic platform one per step (passed to the
    lawnmower as speed = step [m] at 1 Hz).
    """
    common = {"bounds": world.bathymetry.bounds, "mask": fence.contains}
    planning = cfg.planning
    if cfg.planner == "informative":
        return make_planner("informative", n_waypoints=planning.n_waypoints, shape=planning.grid_shape,
                            layout=planning.informative_layout, margin=planning.lawnmower_margin_m,
                            **common)
    if cfg.planner == "random":
        return make_planner("random", n_waypoints=planning.n_waypoints,
                            rng=rng.stream(cfg.seed, "planning.random"), **common)
    if cfg.platform == "kinematic":
        speed, ping_rate = kinematic_step(cfg, world), 1.0
    else:
        speed, ping_rate = cfg.speed_mps, cfg.ping_hz
    if cfg.planner == "informative-path":
        return make_planner("informative-path", ping_spacing=speed / ping_rate, shape=planning.grid_shape,
                            layout=planning.path_layout, margin=planning.lawnmower_margin_m,
                            n_legs=planning.path_legs, max_leg=planning.path_max_leg,
                            objective=planning.path_objective, **common)
    return make_planner(cfg.planner, speed=speed, ping_rate=ping_rate,
                        margin=planning.lawnmower_margin_m, **common)


def sounder_noise_var(cfg: TrialConfig) -> float:
    """Variance [m^2] of a sounding about the true depth that the sounder itself adds: 0 for the
    kinematic platform (exact soundings); on the boat its white noise plus the rounding to its
    resolution (uniform: resolution^2 / 12)."""
    if cfg.platform == "kinematic":
        return 0.0
    sounder = cfg.mujoco.loop.sensors.sounder
    return sounder.noise_m ** 2 + sounder.resolution_m ** 2 / 12.0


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


def run_mission(cfg: TrialConfig, world: World, recorder, progress=None, *, planner=None, platform=None,
                model: SparseOnlineGP | None = None) -> SparseOnlineGP:
    """Run Algorithm 2 of ``cfg`` on ``world``, feeding ``recorder``; returns the final SOGP.

    ``recorder`` receives ``ping(ping, sample_index_or_None)``, ``sample(model,
    platform, reestimated)``, ``plan(samples, waypoints)``, ``replan(samples, wall_s,
    charged_s)`` and ``refit(info)``;
    ``progress(samples, sim_time_s)``, if given, is called after every sample.

    The collaborators default to the ones ``cfg`` names; pass them to run the mission with others:
    ``planner`` (``plan(model, start)``, ``exhausted``, ``reset()``; default build_planner),
    ``platform`` (the interface of asvsim.platforms.carriers; default make_platform at the start:
    a platform passed in is left open, one built here is closed) and ``model`` (the SOGP to start
    from, used as given; the default, initial_model, takes the first sounding's depth as its
    prior mean).
    """
    start = trial_start(cfg, world)
    fence = Geofence(world.bathymetry, start)
    if planner is None:
        planner = build_planner(cfg, world, fence)
    own_platform = platform is None
    if own_platform:
        platform = make_platform(cfg, world, start)
    try:
        return Mission(cfg, world, recorder, fence, planner, platform, model, progress).run()
    finally:
        if own_platform:
            platform.close()


class Mission:
    """Algorithm 2 on one platform, in its steps: :meth:`plan`, :meth:`travel` (which absorbs
    each ping, :meth:`absorb`) and :meth:`reestimate`; :meth:`run` loops them over the budget.

    State shared by the steps: ``model`` (the SOGP), ``samples`` (SOGP updates so far),
    ``depths`` (every sample's measured depth [m], for the re-estimation bounds) and
    ``compute_s`` (planning and re-estimation wall time [s] not yet charged to a plan).
    ``model`` None: initial_model, re-centred on the first sounding's depth.
    """

    def __init__(self, cfg: TrialConfig, world: World, recorder, fence: Geofence, planner, platform,
                 model: SparseOnlineGP | None = None, progress=None):
        self.cfg, self.world, self.recorder, self.fence = cfg, world, recorder, fence
        self.planner, self.platform, self.progress = planner, platform, progress
        self.model = initial_model(cfg, world) if model is None else model
        self._prior_from_first_sounding = model is None
        self.budget = Budget(cfg)
        self.depths: list[float] = []
        self.innovations: deque[float] = deque(maxlen=max(cfg.gp.calibration_window, 1))
        self.samples = 0
        self.compute_s = 0.0

    def run(self) -> SparseOnlineGP:
        """Plan and travel until the budget is spent; returns the final SOGP."""
        idle = 0
        while not self._spent():
            route = self.plan()
            before = (self.samples, self.platform.time)
            self.travel(route)
            if self.planner.exhausted and not self._spent():
                self.recorder.sweep_end(self.samples)  # a sweeping planner's pass is done
            idle = idle + 1 if (self.samples, self.platform.time) == before else 0
            if idle >= MAX_IDLE_PLANS:
                raise RuntimeError(f"planner {self.cfg.planner!r} produced {MAX_IDLE_PLANS} plans in a row "
                                   f"that neither sampled nor moved the platform (at {self.platform.position})")
        return self.model

    def _spent(self) -> bool:
        return self.budget.spent(self.samples, self.platform.time)

    # ----------------------------------------------------------------- plan
    def plan(self) -> np.ndarray:
        """A route (k, 2) [m] from where the platform is, after parking for the re-planning time.

        rho restarts at 0 (Algorithm 2, line 3); a finished sweep starts over while the budget
        lasts; a start off the reachable water is snapped to it and the route goes there first.
        """
        self.model.reset_replacements()
        t0 = time.perf_counter()
        here, snapped = planning_start(self.fence, self.world, self.platform.position)
        waypoints = self.planner.plan(self.model, here)
        if len(waypoints) == 0 and self.planner.exhausted:
            self.planner.reset()
            waypoints = self.planner.plan(self.model, here)
        self.recorder.plan(self.samples, waypoints)
        route = self.route(here, snapped, waypoints)
        self.compute_s += time.perf_counter() - t0
        self._park_for_replanning()
        return route

    def route(self, here: np.ndarray, snapped: bool, waypoints) -> np.ndarray:
        """``waypoints`` (n, 2) [m] as a route (k, 2) from ``here``, detoured around land; a
        ``snapped`` start (:func:`planning_start`) is its first node, so the platform goes there first."""
        route = self.fence.route(here, waypoints)
        return np.vstack([here, route]) if snapped else route

    def _park_for_replanning(self) -> None:
        """Charge the compute since the last plan as simulated time the platform spends parked.

        planning.replan_charge "wall": the wall time measured; "fixed": planning.replan_fixed_s;
        either capped at the time left in the budget.
        """
        planning = self.cfg.planning
        charge = self.compute_s if planning.replan_charge == "wall" else planning.replan_fixed_s
        charge = min(charge, self.budget.time_left(self.platform.time))
        self.recorder.replan(self.samples, self.compute_s, self.platform.hold(charge))
        self.compute_s = 0.0

    # ----------------------------------------------------------------- travel / absorb
    def travel(self, route: np.ndarray) -> None:
        """Follow ``route``, absorbing its pings, until it ends, the budget is spent, or a
        re-estimation calls for a new plan (Algorithm 2; a fixed sweep goes on, unparked)."""
        for ping in self.platform.travel(route):
            if not math.isfinite(ping.depth_measured):
                self.recorder.ping(ping, None)
                if self._spent():
                    break  # a run of dropouts must not outlast the time budget
                continue
            reestimated = self.absorb(ping)
            if self._spent():
                break
            if reestimated:
                if not self.planner.exhausted:
                    break  # Algorithm 2: re-plan with the new hyperparameters
                self.compute_s = 0.0  # a fixed sweep goes on: the boat fits on the move, unparked

    def absorb(self, ping: Ping) -> bool:
        """One sample: the SOGP learns the measured depth at the estimated position; re-estimates
        if rho passed rho0; records and reports it. Returns whether a re-estimation was accepted."""
        self.recorder.ping(ping, self.samples)
        if self.samples == 0 and self._prior_from_first_sounding:
            # The map starts from the first sounding's depth, not 0 m (the model is still empty).
            self.model = initial_model(self.cfg, self.world, prior_mean=ping.depth_measured)
        self._record_innovation(ping)
        try:
            self.model.update((ping.x_est, ping.y_est), ping.depth_measured)
        except SOGPBreakdown as err:
            raise SimulationDiverged(f"the map's SOGP broke down at sample {self.samples + 1}: {err}; "
                                     f"raise gp.refit_min_noise_ratio (now {self.cfg.gp.refit_min_noise_ratio:g})"
                                     ) from err
        self.depths.append(ping.depth_measured)
        self.samples += 1
        # rho = BV replacements since the reset / capacity (learning.SparseOnlineGP.rho)
        due = (self.model.rho > self.cfg.rho0 or self._miscalibrated()) \
            and self.model.n_bv >= self.cfg.gp.min_refit_bv
        reestimated = self.reestimate() if due else False
        self.recorder.sample(self.model, self.platform, reestimated)
        if self.progress is not None:
            self.progress(self.samples, self.platform.time)
        return reestimated

    def _record_innovation(self, ping: Ping) -> None:
        """Keep the sounding's standardised innovation z^2 under the model before it learns it."""
        if self.cfg.gp.calibration_window == 0 or self.samples == 0:
            return  # the first sounding sets the prior mean: no prediction to test
        mean, var = self.model.predict(np.array([[ping.x_est, ping.y_est]]))
        z2 = np.square(ping.depth_measured - mean[0]) / (var[0] + self.model.noise_var)
        self.innovations.append(float(z2) if np.isfinite(z2) else math.inf)  # inf: miscalibrated

    def _miscalibrated(self) -> bool:
        """Whether the mean z^2 over a full calibration window lies outside gp.calibration_band."""
        window = self.cfg.gp.calibration_window
        if window == 0 or len(self.innovations) < window:
            return False
        low, high = self.cfg.gp.calibration_band
        return not low <= float(np.mean(self.innovations)) <= high

    # ----------------------------------------------------------------- re-estimate
    def reestimate(self) -> bool:
        """Re-estimate the hyperparameters by LOO-CV on the BV set, inside refit_bounds; returns
        whether the fit was accepted.

        learning's rules refuse a fit that pins a hyperparameter at a bound of the box or does
        not improve the LOO objective (the model is then left as it was, and the refusal is
        logged); an accepted fit re-centres the prior mean and replays the buffered pings into
        the model. Either way rho restarts ("since the last re-estimation", also if the path
        goes on), so a refused fit is not retried at once. The rule never reads the truth.
        """
        t0 = time.perf_counter()
        box = refit_bounds(self.cfg, self.world, self.depths)
        # The box's noise floor is stated (refit_bounds), not searched: a fit on it is sound. The
        # mean's variance stays gp.mean_var_factor x sf2, whatever sf2 the fit finds.
        report = self.model.refit_hyperparameters(method=self.cfg.gp.refit_method, bounds=box,
                                                  noise_floor=True, tie_mean_var=True)
        self.recorder.refit(report.to_dict())
        if not report.accepted:
            log.info("re-estimation after sample %d refused (%s; pinned: %s)", self.samples,
                     report.reason, ", ".join(report.pinned) or "none")
        self.model.reset_replacements()
        self.innovations.clear()
        self.compute_s += time.perf_counter() - t0
        return report.accepted
