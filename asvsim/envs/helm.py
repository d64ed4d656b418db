"""``asvsim/Helm-v0``: the MuJoCo boat's thrusters as a Gymnasium control task along a course.

One step = one period of the controller (``control_rate_hz``, 10 Hz by default) of
:class:`asvsim.platforms.loop.PhysicalLoop`: physics, IMU, heading, GNSS and the EKF run as in a
trial; the agent's action takes the waypoint controller's place. The observation is the estimate
the loop hands a controller at a control tick (that instant's sensors included), so a step runs
from one physics step after a tick to one physics step after the next: the action is in force one
physics step (10 ms) later than a controller's would be, and an episode starts one physics step in.

Action: ``Box([-1, 1]^2)``, the (left, right) thruster commands, held for the step. An action
outside the box, NaN or of the wrong shape is a ValueError raised before the boat moves (never
clipped): the episode goes on as if the step had not been asked for.

Observation: ``Box`` (9,) float64, from the EKF's estimate (the truth is never observed):
``[u, v, r, wx, wy, sx, sy, roll, pitch]``: surge and sway [m/s], yaw rate [rad/s], the current
waypoint (wx, wy) and the start of its leg (sx, sy) in the body frame (FLU: x forward, y left) [m],
roll and pitch [rad]; clipped to the Box (OBS_LIMITS). After the last waypoint the current one
stays the last.

Render (``render_mode="rgb_array"``): ``render_view="map"`` (default) draws the course and the true
track with numpy; ``"scene"`` is MuJoCo's 3-D view following the boat, where an OpenGL context is
available (``MUJOCO_GL=egl`` on a headless machine).

Course, weather, ends and reward: :class:`asvsim.envs.config.HelmConfig` (the closed-loop
benchmark's lawnmower; reward = progress along the leg - cross-track error - effort). Seeding:
``reset(seed=s)`` draws the current, the wind and the boat's noise seed from s
(``asvsim.platforms.tuning.draw_scenarios``, stream ``tuning.helm``); ``reset()`` draws s from the
episode's generator; ``options={"scenario": Scenario(...)}`` sets them instead.
:meth:`HelmEnv.trace` gives the episode as an ``asvsim.platforms.control_eval.Trace``, so its
cross-track figures are those of the closed-loop benchmark (``track_figures``).
"""

from __future__ import annotations

import math
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from asvsim.control.guidance import leg_coordinates
from asvsim.core.frames import into_axes_xy
from asvsim.envs.config import HelmConfig, with_keys
from asvsim.envs.render import SceneView, frame
from asvsim.platforms.control_eval import Trace, lawnmower_course
from asvsim.platforms.tuning import Scenario, draw_scenarios, physical_loop_factory

#: Observation bounds: surge and sway [m/s], yaw rate [rad/s], body-frame points [m], roll and pitch [rad].
OBS_LIMITS = np.array([20.0, 20.0, 10.0, 1e4, 1e4, 1e4, 1e4, math.pi, math.pi])
#: Frames of ``render()``: "map" (the course and the track, numpy) or "scene" (MuJoCo's 3-D view).
RENDER_VIEWS = ("map", "scene")
#: Largest noise seed drawn by ``reset()`` without a seed.
MAX_SEED = 2 ** 31 - 2


class HeldCommand:
    """The loop's controller: holds the agent's (left, right) and keeps the estimate and time [s]
    the loop showed it at its last control tick (what a controller would have steered by)."""

    def __init__(self) -> None:
        self.value = (0.0, 0.0)
        self.estimate = None
        self.time = 0.0

    def command(self, estimate, t: float) -> tuple[float, float]:
        self.estimate, self.time = estimate, t
        return self.value


def helm_config(config: HelmConfig | None, overrides: dict) -> HelmConfig:
    """``config`` (default HelmConfig()) with ``overrides`` (HelmConfig keys)."""
    return with_keys(HelmConfig() if config is None else config, HelmConfig, overrides)


def to_body(point, position, yaw: float) -> tuple[float, float]:
    """``point`` (2,) ENU [m] in the body frame FLU of a boat at ``position`` (2,) with ``yaw`` [rad]."""
    return into_axes_xy(yaw, float(point[0]) - float(position[0]), float(point[1]) - float(position[1]))


class HelmEnv(gym.Env):
    """``asvsim/Helm-v0``; see the module doc. ``config``: HelmConfig (its keys also as keywords)."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, config: HelmConfig | None = None, *, render_mode: str | None = None,
                 render_view: str = "map", **overrides):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: {render_mode!r} is not None or one of {self.metadata['render_modes']}")
        if render_view not in RENDER_VIEWS:
            raise ValueError(f"render_view: {render_view!r} is not one of {list(RENDER_VIEWS)}")
        self.cfg = helm_config(config, overrides)
        self.render_mode, self.render_view = render_mode, render_view
        self._scene = None
        self.make_loop = physical_loop_factory(self.cfg.boat, controller_model=self.cfg.controller.model)
        self.observation_space = spaces.Box(-OBS_LIMITS, OBS_LIMITS, dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float64)
        self.loop = None
        self._held = HeldCommand()
        self._over = True

    # ----------------------------------------------------------------- episode
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        scenario = options.pop("scenario", None)
        if options:
            raise ValueError(f"reset: unknown option(s) {sorted(options)} (known: scenario)")
        if scenario is None:
            draw = int(seed) if seed is not None else int(self.np_random.integers(0, MAX_SEED))
            cfg = self.cfg
            scenario = draw_scenarios(draw, 1, "helm", cfg.current_max_mps, cfg.wind_range_mps)[0]
        elif not isinstance(scenario, Scenario):
            raise ValueError(f"reset: options['scenario'] must be an asvsim.platforms.tuning.Scenario, "
                             f"got {type(scenario).__name__}")
        self.scenario = scenario
        self._close_scene()  # its renderer belongs to the old boat's model
        self.loop, self.model = self.make_loop(scenario)
        self.dt = 1.0 / self.loop.cfg.control_rate_hz
        # Steps end one physics step past a control tick, so that the observation is the estimate
        # the loop hands a controller at the tick (sensors of that instant included).
        self._held.value = (0.0, 0.0)
        self.loop.run_for(self.loop.sim.dt, self._held)
        start = np.array(self.loop.truth.position[:2], dtype=float)
        c = self.cfg
        self.course = lawnmower_course(c.course_length_m, c.course_spacing_m, c.course_rows, origin=tuple(start))
        self.course.setflags(write=False)
        corners = np.vstack([start, self.course])
        self._box = (corners.min(axis=0) - c.fence_margin_m, corners.max(axis=0) + c.fence_margin_m)
        self.start = start
        self._index = 0
        self._leg_start = start
        self._records: dict[str, list] = {"t": [], "position": [], "velocity": [], "index": [], "commands": []}
        self._over = False
        return self._observation(), self._info(0.0, 0.0)

    def step(self, action):
        if self.loop is None:
            raise RuntimeError("Helm-v0: call reset() before step()")
        if self._over:
            raise RuntimeError("Helm-v0: the episode is over: call reset()")
        a = np.asarray(action, dtype=float)
        if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1.0):
            raise ValueError(f"Helm-v0 action must be two finite thruster commands in [-1, 1], got {action!r}")
        c = self.cfg
        leg = (tuple(self._leg_start), tuple(self.course[min(self._index, len(self.course) - 1)]))
        along_before = leg_coordinates(*self.loop.truth.position[:2], *leg)[0]
        self._over = True  # until the step completes: a step that raised leaves no half episode
        self._held.value = (float(a[0]), float(a[1]))
        self.loop.command = self._held.value  # in force from now: one physics step after the tick
        self.loop.run_for(self.dt, self._held)
        truth = self.loop.truth
        along, cross, _, _ = leg_coordinates(*truth.position[:2], *leg)
        progress = along - along_before
        effort = 0.5 * float(a[0] ** 2 + a[1] ** 2)
        reward = c.w_progress * progress - (c.w_xte * abs(cross) + c.w_effort * effort) * self.dt
        self._advance(self._held.estimate.position)
        self._record(truth, a)
        done = self._index >= len(self.course)
        terminated = bool(done or self._outside(truth.position) or self._capsized(truth.rpy))
        truncated = bool(not terminated and self.loop.time >= c.time_limit_s - 1e-9)
        self._over = terminated or truncated
        return self._observation(), float(reward), terminated, truncated, self._info(abs(cross), progress)

    def _advance(self, position) -> None:
        """Count the waypoints the EKF's ``position`` is within the hit radius of (several at once too)."""
        radius = self.cfg.controller.hit_radius
        while self._index < len(self.course) and \
                math.hypot(*(self.course[self._index] - np.asarray(position[:2]))) <= radius:
            self._leg_start = np.array(self.course[self._index])
            self._index += 1

    def _outside(self, position) -> bool:
        low, high = self._box
        return bool(np.any(position[:2] < low) or np.any(position[:2] > high))

    def _capsized(self, rpy) -> bool:
        limit = math.radians(self.cfg.capsize_deg)
        return abs(float(rpy[0])) > limit or abs(float(rpy[1])) > limit

    def _record(self, truth, action) -> None:
        r = self._records
        r["t"].append(self.loop.time)
        r["position"].append(np.array(truth.position[:2], dtype=float))
        r["velocity"].append(np.array(truth.velocity_world[:2], dtype=float))
        r["index"].append(self._index)
        r["commands"].append(np.array(action, dtype=float))

    def trace(self) -> Trace:
        """The episode so far: true time, position, velocity, waypoint index and commands per step."""
        r = self._records
        return Trace(np.array(r["t"]), np.array(r["position"]).reshape(-1, 2), np.array(r["velocity"]).reshape(-1, 2),
                     np.array(r["index"], dtype=int), np.array(r["commands"]).reshape(-1, 2), self.start.copy(),
                     np.array(self.course))

    # ----------------------------------------------------------------- observation, info, render
    @property
    def estimate(self):
        """The EKF's estimate at the last control tick (the observation's source; a NavEstimate)."""
        return self._held.estimate

    @property
    def estimate_time(self) -> float:
        """The time [s] of :attr:`estimate`."""
        return self._held.time

    def _observation(self) -> np.ndarray:
        est = self._held.estimate
        waypoint = self.course[min(self._index, len(self.course) - 1)]
        obs = np.array([*est.nu[:3], *to_body(waypoint, est.position, est.yaw),
                        *to_body(self._leg_start, est.position, est.yaw), est.roll, est.pitch], dtype=np.float64)
        return np.clip(obs, -OBS_LIMITS, OBS_LIMITS)

    def _info(self, xte: float, progress: float) -> dict:
        return {"time_s": float(self.loop.time), "waypoint": int(self._index), "xte_m": float(xte),
                "progress_m": float(progress)}

    def render(self):
        """An RGB frame (h, w, 3) uint8 (:mod:`asvsim.envs.render`): with ``render_view="map"`` the
        fence's box with the course, the true track, the boat and its current waypoint; with
        "scene" MuJoCo's 3-D view following the boat (needs ``MUJOCO_GL=egl`` when headless)."""
        if self.render_mode != "rgb_array" or self.loop is None:
            return None
        if self.render_view == "scene":
            if self._scene is None:
                self._scene = SceneView(self.loop.sim)
            return self._scene.frame(self.loop.sim)
        low, high = self._box
        track = np.vstack([self.start, *self._records["position"]])
        target = self.course[min(self._index, len(self.course) - 1)]
        return frame((low[0], high[0], low[1], high[1]), track, self.loop.truth.position[:2], target,
                     course=np.vstack([self.start, self.course]))

    def _close_scene(self) -> None:
        if self._scene is not None:
            self._scene.close()
            self._scene = None

    def close(self) -> None:
        self._close_scene()
