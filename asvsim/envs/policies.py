"""Reference policies for the environments, and one episode's run.

A policy is called ``policy(observation, info) -> action`` after ``policy.reset(observation,
info)`` at the start of each episode. The reference policies are privileged: they read the
environment's internals (the SOGP, the EKF estimate) through ``env.unwrapped``, as the mission's
planner and the boat's controller do, where a learned policy sees only the observation.

* :class:`InformativePolicy` (Survey-v0): the paper's planner (MI over the planning grid, DP,
  open TSP), ``env.plan_length`` waypoints per plan, re-planning after each accepted
  re-estimation: Algorithm 2, so on the kinematic platform the episode is ``asvsim trial``'s.
* :class:`LawnmowerPolicy` (Survey-v0): the trial's lawnmower sweep, one end point per step (on
  the discrete variant each is the nearest water cell of the planning grid), repeated while the
  budget lasts; a step cut short by a re-estimation is asked for again.
* :class:`RandomPolicy`: uniform actions from the action space, seeded.
* :class:`LosPolicy` (Helm-v0): the waypoint controller with ILOS guidance on the course.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from asvsim.control.waypoint import WaypointController
from asvsim.mission.loop import build_planner, planning_start
from asvsim.platforms.control_eval import fly, track_figures
from planning import InformativePlanner


class InformativePolicy:
    """Algorithm 2's planner over a Survey-v0 env (either action variant)."""

    def __init__(self, env):
        self.env = env.unwrapped
        self.planner = InformativePlanner(self.env.plan_length, grid=self.env.grid)
        self._queue: list[np.ndarray] = []

    def reset(self, observation, info) -> None:
        self._queue = []

    def __call__(self, observation, info):
        env = self.env
        if info["reestimated"] or not self._queue:
            here, _ = planning_start(env.fence, env.world, observation["position"])
            self._queue = list(self.planner.plan(env.model, here))
        return env.action_for(self._queue.pop(0))


class LawnmowerPolicy:
    """The trial's ``lawnmower-<level>`` sweep ("high" or "low") over a Survey-v0 env."""

    def __init__(self, env, level: str = "low"):
        self.env = env.unwrapped
        self.planner = build_planner(replace(self.env.cfg, planner=f"lawnmower-{level}"), self.env.world,
                                     self.env.fence)
        self._queue: list[np.ndarray] = []
        self._current = None

    def reset(self, observation, info) -> None:
        self.planner.reset()
        self._queue, self._current = [], None

    def __call__(self, observation, info):
        env = self.env
        if self._current is not None and info["reestimated"]:
            return env.action_for(self._current)  # cut short: go on to the same end point
        if not self._queue:
            if self.planner.exhausted:
                self.planner.reset()
            here, _ = planning_start(env.fence, env.world, observation["position"])
            self._queue = list(self.planner.plan(None, here))
        self._current = self._queue.pop(0)
        return env.action_for(self._current)


class RandomPolicy:
    """Uniform actions of ``env.action_space``, seeded by ``seed``."""

    def __init__(self, env, seed: int = 0):
        self.space = env.action_space
        self.space.seed(seed)

    def reset(self, observation, info) -> None:
        """The stream goes on across episodes (seeded once)."""

    def __call__(self, observation, info):
        return self.space.sample()


class LosPolicy:
    """The waypoint controller (``HelmConfig.controller``, ILOS by default) on a Helm-v0 env's course."""

    def __init__(self, env):
        self.env = env.unwrapped
        self.controller = None

    def reset(self, observation, info) -> None:
        env = self.env
        self.controller = WaypointController(env.cfg.controller, env.model)
        self.controller.set_waypoints(env.course)

    def __call__(self, observation, info):
        env = self.env
        return np.array(self.controller.command(env.estimate, env.estimate_time), dtype=float)


def run_episode(env, policy, seed: int | None = None, options: dict | None = None, max_steps: int | None = None) -> dict:
    """One episode of ``policy`` on ``env`` from ``reset(seed=seed, options=options)``.

    Returns {"return", "steps", "terminated", "truncated", "info" (the last step's)}.
    """
    observation, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):  # a plain function is a policy too
        policy.reset(observation, info)
    total, steps, terminated, truncated = 0.0, 0, False, False
    while not (terminated or truncated) and (max_steps is None or steps < max_steps):
        observation, reward, terminated, truncated, info = env.step(policy(observation, info))
        total += reward
        steps += 1
    return {"return": total, "steps": steps, "terminated": terminated, "truncated": truncated, "info": info}


def los_against_benchmark(env, scenario) -> tuple[dict, dict]:
    """Track figures (``track_figures``) of :class:`LosPolicy` in the Helm-v0 ``env`` under
    ``scenario``, and of the closed-loop benchmark's run (``fly``: the same controller driving the
    loop itself) on the same course, weather and noise seed: (env's, benchmark's)."""
    env = env.unwrapped
    run_episode(env, LosPolicy(env), options={"scenario": scenario})
    ctl_cfg = env.cfg.controller
    ours = track_figures(env.trace(), ctl_cfg.speed, ctl_cfg.hit_radius)
    loop, model = env.make_loop(scenario)
    course = np.array(env.course) - env.start + np.asarray(loop.truth.position[:2])
    trace = fly(loop, WaypointController(ctl_cfg, model), course, max_time=env.cfg.time_limit_s)
    return ours, track_figures(trace, ctl_cfg.speed, ctl_cfg.hit_radius)
