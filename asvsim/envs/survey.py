"""``asvsim/Survey-v0``: informative path planning as a Gymnasium task, over the trial's own mission.

One step = the agent's next sampling waypoint. The platform travels there (detoured around land)
through :class:`asvsim.mission.loop.Mission`'s steps, and every ping on the way is absorbed into
the SOGP (re-estimating the hyperparameters when Algorithm 2 calls for it), exactly as in
``asvsim trial``. The step ends at the waypoint, when the budget is spent, or early after an
accepted re-estimation (Algorithm 2 re-plans then; ``info["reestimated"]``).

Actions (``action=``):

* ``"discrete"``: ``Discrete(k)``, the k water cells of the planning grid (the informative
  planner's ``planning.grid_shape`` grid over the world, only cells reachable from the start),
  numbered row-major from the south-west (``env.grid.points[i]`` is cell i's centre [m, ENU]);
  every action is valid.
* ``"box"``: ``Box([-1, 1]^2)``, a point of the world's bounding box (-1: west / south edge,
  +1: east / north edge) snapped to the nearest reachable water node of the world's grid.

An action outside its space (a number out of range, NaN, a wrong shape) is a ValueError raised
before anything moves: the episode goes on as if the step had not been asked for.

Observation (``Dict``, float64, ENU metres): ``mean`` and ``variance`` (ny, nx), the SOGP's
posterior mean depth [m] and latent variance [m^2] at the planning grid's cell centres (row 0
south, column 0 west; cells off the reachable water read 0; values clipped to the Box);
``position`` (2,), the platform's position (exact, or the EKF's on MuJoCo) [m], clipped to the
world's bounds; ``budget`` (1,), the fraction of the budget left (samples and simulated time,
whichever is scarcer).

Info: ``samples``, ``sim_time_s``, ``distance_m``, ``nmse`` and ``mean_var`` of the map now
(before the first sample: 1 and the empty model's), ``reestimated`` (the step ended on an accepted
re-estimation), ``reached`` (it ended at its waypoint).

Reward (``reward=``): ``"nmse"``, the step's reduction of the map's NMSE over the evaluation
grid (the trial's metric; before the first sample it counts as 1, the NMSE of a flat map at the
truth's mean), so an episode's return is 1 - final NMSE; or ``"variance"``, the reduction of
the mean predictive variance over the evaluation grid divided by the initial model's (no truth
needed), so the return is 1 - final / initial. A step that takes no sample earns 0.

Algorithm 2's rho (BV replacements since the last plan) restarts when a plan starts: every
``plan_length`` steps (default: ``planning.n_waypoints``) and at the first step after an accepted
re-estimation; the MuJoCo boat parks for the re-planning time then. An agent that plans
``plan_length`` waypoints at a time, and re-plans after a re-estimation, runs Algorithm 2 to the
sample: :class:`asvsim.envs.policies.InformativePolicy` reproduces ``asvsim trial``'s
metrics.csv on the kinematic platform.

Terminated when the budget is spent; never truncated (wrap in ``gymnasium.wrappers.TimeLimit``
to bound the steps). Seeding: ``reset(seed=s)`` runs the trial's seed s (sensor noise, weather
of the MuJoCo boat) and, with ``random_start``, draws the start among the grid's water cells
from the episode's generator; ``reset()`` draws the trial seed from that generator. Kinematic
platform on every world; the MuJoCo boat on static worlds.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from asvsim.envs.config import with_keys
from asvsim.envs.render import frame
from asvsim.errors import WorldError
from asvsim.mission.config import TrialConfig
from asvsim.mission.loop import (
    Mission,
    initial_model,
    make_platform,
    planning_start,
    with_world_gp_defaults,
)
from asvsim.mission.run import load_trial_world, trial_recorder
from asvsim.mission.trial import Recorder
from asvsim.world.geofence import Geofence
from planning import CandidateGrid

ACTIONS = ("discrete", "box")
REWARDS = ("nmse", "variance")
#: The episode budget when no config is given: kinematic platform, this many samples.
DEFAULT_SAMPLES = 300
#: Depth magnitude [m] bounding the observed mean map (deeper than any ocean; values are clipped).
MAX_DEPTH_M = 12_000.0
#: Bound of the observed variance [m^2] (the square of MAX_DEPTH_M; values are clipped).
MAX_VARIANCE_M2 = MAX_DEPTH_M ** 2
#: Largest trial seed drawn by ``reset()`` without a seed.
MAX_SEED = 2 ** 31 - 2


class AgentWaypoint:
    """The Mission's planner while an agent chooses: ``plan`` hands out the step's one waypoint."""

    exhausted = False  # an agent can always choose again, so a re-estimation ends the leg

    def __init__(self) -> None:
        self.target = np.zeros(2)

    def plan(self, model, start_xy) -> np.ndarray:
        return self.target.reshape(1, 2)

    def reset(self) -> None:
        """Nothing to re-arm."""


def trial_config(config: TrialConfig | None, overrides: dict) -> TrialConfig:
    """``config`` (default: kinematic, DEFAULT_SAMPLES samples) with ``overrides`` (TrialConfig keys)."""
    default = TrialConfig(platform="kinematic", samples=DEFAULT_SAMPLES) if config is None else config
    return with_keys(default, TrialConfig, overrides)


class SurveyEnv(gym.Env):
    """``asvsim/Survey-v0``; see the module doc.

    config: the trial (world, platform, budget, GP, planning grid, seed's role; default kinematic,
    DEFAULT_SAMPLES samples); further TrialConfig keys may be given as keywords (``world="lake:3"``).
    action: "discrete" or "box"; reward: "nmse" or "variance"; plan_length: steps per plan (None:
    ``planning.n_waypoints``); random_start: draw the start per episode (False: the trial's start);
    render_mode: None or "rgb_array" (the mean map, the track and the target).
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, config: TrialConfig | None = None, *, action: str = "discrete", reward: str = "nmse",
                 plan_length: int | None = None, random_start: bool = True, render_mode: str | None = None,
                 **overrides):
        if action not in ACTIONS:
            raise ValueError(f"action: {action!r} is not one of {list(ACTIONS)}")
        if reward not in REWARDS:
            raise ValueError(f"reward: {reward!r} is not one of {list(REWARDS)}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: {render_mode!r} is not None or one of {self.metadata['render_modes']}")
        cfg = trial_config(config, overrides)
        self.world = load_trial_world(cfg)
        if cfg.platform == "mujoco" and self.world.dynamic:
            raise WorldError(f"world {self.world.name!r} is dynamic: Survey-v0 runs it on the kinematic platform only")
        self.cfg = with_world_gp_defaults(cfg, self.world)
        self.plan_length = self.cfg.planning.n_waypoints if plan_length is None else int(plan_length)
        if self.plan_length < 1:
            raise ValueError(f"plan_length must be >= 1, got {plan_length!r}")
        self.action_kind, self.reward_kind = action, reward
        self.random_start, self.render_mode = bool(random_start), render_mode
        self.start = self.world.check_start(self.cfg.start_xy if self.cfg.start_xy is not None
                                            else self.world.default_start)
        self.fence = Geofence(self.world.bathymetry, self.start)
        self.grid = CandidateGrid(self.world.bathymetry.bounds, self.cfg.planning.grid_shape, mask=self.fence.contains)
        gx, gy = np.meshgrid(self.grid.xs, self.grid.ys)
        self._cell_centres = np.column_stack([gx.ravel(), gy.ravel()])
        b = self.world.bathymetry
        nx, ny = np.meshgrid(b.x, b.y)
        reachable = self.fence.contains(nx, ny)
        self._water_nodes = np.column_stack([nx[reachable], ny[reachable]])
        self._build_spaces()
        self.mission: Mission | None = None
        self.recorder: Recorder | None = None
        self._agent = AgentWaypoint()
        self._over = True

    def _build_spaces(self) -> None:
        xmin, xmax, ymin, ymax = self.world.bathymetry.bounds
        self._low, self._high = np.array([xmin, ymin]), np.array([xmax, ymax])
        shape = self.grid.shape
        self.observation_space = spaces.Dict({
            "mean": spaces.Box(-MAX_DEPTH_M, MAX_DEPTH_M, shape, dtype=np.float64),
            "variance": spaces.Box(0.0, MAX_VARIANCE_M2, shape, dtype=np.float64),
            "position": spaces.Box(self._low, self._high, dtype=np.float64),
            "budget": spaces.Box(0.0, 1.0, (1,), dtype=np.float64),
        })
        if self.action_kind == "discrete":
            self.action_space = spaces.Discrete(self.grid.size)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float64)

    # ----------------------------------------------------------------- episode
    @property
    def model(self):
        """The SOGP now (what the informative reference policy plans on)."""
        return self.mission.model

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new trial: seed ``seed`` (None: drawn from the episode generator); ``options``
        ``{"start_xy": (x, y)}`` fixes the start [m] (default: drawn, or the trial's)."""
        super().reset(seed=seed)
        options = dict(options or {})
        start_xy = options.pop("start_xy", None)
        if options:
            raise ValueError(f"reset: unknown option(s) {sorted(options)} (known: start_xy)")
        trial_seed = int(seed) if seed is not None else int(self.np_random.integers(0, MAX_SEED))
        if start_xy is not None:
            start = self.world.check_start(start_xy)
            if not bool(self.fence.contains(*start)):
                raise ValueError(f"reset: start_xy {tuple(start)} is not water reachable from {tuple(self.start)}")
        elif self.random_start:
            start = self.grid.points[int(self.np_random.integers(self.grid.size))]
        else:
            start = self.start
        cfg = replace(self.cfg, seed=trial_seed, start_xy=tuple(float(v) for v in start))
        if self.mission is not None:
            self.mission.platform.close()
        self.recorder = trial_recorder(cfg, self.world)  # as run_trial's
        platform = make_platform(cfg, self.world, np.asarray(start, dtype=float))
        self.mission = Mission(cfg, self.world, self.recorder, self.fence, self._agent, platform)
        self._plan_step = 0
        self._over = False
        self._last_target = None
        self._score = 1.0  # NMSE of a flat map at the truth's mean, or V / V0 of the initial model
        _, var = initial_model(cfg, self.world).predict(self.world.eval_grid.points)
        self._v0 = float(np.mean(var))
        return self._observation(), self._info(reestimated=False, reached=False)

    def step(self, action):
        if self.mission is None:
            raise RuntimeError("Survey-v0: call reset() before step()")
        if self._over:
            raise RuntimeError("Survey-v0: the episode is over (budget spent or a failed step): call reset()")
        target = self.target_of(action)
        m = self.mission
        before = m.samples
        self._over = True  # until the step completes: a step that raised leaves no half episode
        if self._plan_step % self.plan_length == 0:
            self._agent.target = target  # a plan starts: rho = 0 (Algorithm 2), park for re-planning
            route = m.plan()
        else:
            here, snapped = planning_start(self.fence, self.world, m.platform.position)
            route = m.route(here, snapped, target.reshape(1, 2))
        self._plan_step += 1
        m.travel(route)
        reestimated = m.samples > before and self.recorder.metrics[-1].reestimated
        if reestimated:
            self._plan_step = 0  # the agent re-plans: the next step starts a plan
        terminated = m.budget.spent(m.samples, m.platform.time)
        self._over = terminated
        self._last_target = target
        reward = self._reward() if m.samples > before else 0.0
        return (self._observation(), reward, terminated, False,
                self._info(reestimated=bool(reestimated), reached=not (reestimated or terminated)))

    # ----------------------------------------------------------------- actions
    def target_of(self, action) -> np.ndarray:
        """The waypoint (2,) [m, ENU] ``action`` names; ValueError for one outside the action space."""
        if self.action_kind == "discrete":
            if isinstance(action, np.ndarray) and action.shape == ():
                action = action.item()  # a 0-d array, as some vectorised agents hand out
            if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
                raise ValueError(f"Survey-v0 action must be an integer cell index, got {action!r}")
            index = int(action)
            if not 0 <= index < self.grid.size:
                raise ValueError(f"Survey-v0 action {index} is not a water cell index in [0, {self.grid.size})")
            return np.array(self.grid.points[index], dtype=float)
        a = np.asarray(action, dtype=float)
        if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1.0):
            raise ValueError(f"Survey-v0 action must be two finite numbers in [-1, 1], got {action!r}")
        point = self._low + (a + 1.0) * 0.5 * (self._high - self._low)
        if bool(self.fence.contains(point[0], point[1])):
            return point
        d2 = np.sum((self._water_nodes - point) ** 2, axis=1)
        return self._water_nodes[int(np.argmin(d2))].copy()

    def action_for(self, xy):
        """The action whose waypoint is (nearest to) ``xy`` [m]: the nearest water cell's index
        (discrete), or ``xy`` in the box's [-1, 1] coordinates (clipped to the world)."""
        p = np.asarray(xy, dtype=float).reshape(2)
        if self.action_kind == "discrete":
            return int(np.argmin(np.sum((np.asarray(self.grid.points) - p) ** 2, axis=1)))
        return np.clip(2.0 * (p - self._low) / (self._high - self._low) - 1.0, -1.0, 1.0)

    # ----------------------------------------------------------------- observation, reward, info
    def _observation(self) -> dict:
        mean, var = self.mission.model.predict(self._cell_centres)
        water = self.grid.feasible
        shape = self.grid.shape
        position = np.clip(self.mission.platform.position, self._low, self._high)
        return {
            "mean": np.where(water, np.clip(mean.reshape(shape), -MAX_DEPTH_M, MAX_DEPTH_M), 0.0),
            "variance": np.where(water, np.clip(var.reshape(shape), 0.0, MAX_VARIANCE_M2), 0.0),
            "position": position.astype(np.float64),
            "budget": np.array([self._budget_left()]),
        }

    def _budget_left(self) -> float:
        m = self.mission
        left = [1.0]
        if m.budget.samples is not None:
            left.append(1.0 - m.samples / m.budget.samples)
        if math.isfinite(m.budget.duration_s):
            left.append(1.0 - m.platform.time / m.budget.duration_s)
        return float(np.clip(min(left), 0.0, 1.0))

    def _reward(self) -> float:
        last = self.recorder.metrics[-1]
        score = last.nmse if self.reward_kind == "nmse" else last.mean_var / self._v0
        reward, self._score = self._score - score, score
        return float(reward)

    def _info(self, reestimated: bool, reached: bool) -> dict:
        m = self.mission
        last = self.recorder.metrics[-1] if self.recorder.metrics else None
        return {"samples": m.samples, "sim_time_s": float(m.platform.time),
                "distance_m": float(m.platform.distance_m),
                # before the first sample: what the rewards start from (flat map, empty model)
                "nmse": last.nmse if last else 1.0, "mean_var": last.mean_var if last else self._v0,
                "reestimated": reestimated, "reached": reached}

    # ----------------------------------------------------------------- render
    def render(self):
        """An RGB frame (h, w, 3) uint8 (:mod:`asvsim.envs.render`): the mean map on the planning grid,
        the true track and the target."""
        if self.render_mode != "rgb_array" or self.mission is None:
            return None
        mean = np.where(self.grid.feasible, self._observation()["mean"], np.nan)
        return frame(self.world.bathymetry.bounds, self.recorder.path("true"), self.mission.platform.position,
                     self._last_target, values=mean)

    def close(self) -> None:
        if self.mission is not None:
            self.mission.platform.close()
