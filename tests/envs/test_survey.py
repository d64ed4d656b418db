"""Survey-v0: the observation's layout, the variance reward, the plan cycle, the reference policies."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")
from dataclasses import replace

from asvsim.envs.policies import LawnmowerPolicy, RandomPolicy, run_episode
from asvsim.envs.survey import SurveyEnv
from asvsim.mission.config import KinematicConfig, PlanningConfig
from asvsim.mission.loop import build_planner

SMALL = {"samples": 30, "eval_max_nodes": 300, "capacity": 10}


def test_observation_maps_are_the_model_on_the_grid_land_zero():
    env = SurveyEnv(planning=PlanningConfig(grid_shape=(5, 7)), world="ocean", **SMALL)
    env.reset(seed=3)
    obs, *_ = env.step(3)
    grid = env.grid
    assert obs["mean"].shape == (5, 7) and not grid.feasible.all()
    for row in range(5):
        for col in range(7):
            mean, var = env.model.predict(np.array([[grid.xs[col], grid.ys[row]]]))
            if grid.feasible[row, col]:
                assert obs["mean"][row, col] == pytest.approx(mean[0], rel=1e-12)
                assert obs["variance"][row, col] == pytest.approx(var[0], rel=1e-12)
            else:
                assert obs["mean"][row, col] == 0.0 and obs["variance"][row, col] == 0.0
    assert np.array_equal(obs["position"], env.mission.platform.position)
    assert obs["budget"][0] == pytest.approx(1.0 - env.mission.samples / 30)


def test_variance_reward_telescopes_from_the_empty_models_analytic_variance():
    env = SurveyEnv(reward="variance", **SMALL)
    episode = run_episode(env, RandomPolicy(env, seed=1), seed=4)
    gp = env.cfg.gp
    v0 = gp.signal_var * (1.0 + gp.mean_var_factor)  # k(x, x) + the constant mean's variance
    assert episode["return"] == pytest.approx(1.0 - env.recorder.metrics[-1].mean_var / v0, rel=1e-9)


def test_rho_restarts_every_plan_length_steps():
    env = SurveyEnv(plan_length=3, random_start=False, kinematic=KinematicConfig(step_m=15.0), **SMALL)
    env.reset(seed=0)
    plans = []
    for action in (5, 40, 9, 33, 2, 60, 17):
        before = env.recorder.replans
        *_, terminated, _, info = env.step(action)
        plans.append(env.recorder.replans - before)
        if terminated or info["reestimated"]:
            break
    assert plans[:6] == [1, 0, 0, 1, 0, 0]


def test_lawnmower_policy_follows_the_trials_sweep():
    """One sweep end point per step, in the trial's order; a step cut short by a re-estimation is
    asked for again."""
    env = SurveyEnv(action="box", random_start=False, samples=400, eval_max_nodes=300, capacity=10)
    policy = LawnmowerPolicy(env, "low")
    obs, info = env.reset(seed=0)
    policy.reset(obs, info)
    sweep = build_planner(replace(env.cfg, planner="lawnmower-low"), env.world, env.fence).plan(None, env.start)
    visited, cut = [], 0
    while len(visited) < 4:
        action = policy(obs, info)
        target = env.target_of(action)
        obs, _, terminated, _, info = env.step(action)
        assert not terminated
        cut += info["reestimated"]
        if info["reached"]:
            visited.append(target)
            assert np.allclose(obs["position"], target, rtol=0, atol=1e-9)  # the kinematic platform got there
    assert np.allclose(visited, sweep[:4], rtol=0, atol=1e-9)
    assert cut >= 1  # the repeat after a cut step was exercised
