"""Helm-v0: the reference LOS policy against the closed-loop benchmark, the reward, frames, ends."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

pytest.importorskip("gymnasium")
from asvsim.envs.helm import HelmEnv
from asvsim.envs.policies import LosPolicy, los_against_benchmark, run_episode
from asvsim.platforms.tuning import BENCHMARK_SCENARIO, draw_scenarios


@pytest.mark.slow
def test_los_policy_within_5_percent_of_the_closed_loop_benchmark_xte():
    """The benchmark's course and weather, first 70 s (the first leg, the turn and the start of
    the second; measured 2.3 %; first 100 s: 1.1 %; the whole course, scripts/env_baselines.py:
    1.4 %). Not identical: the env's action acts one physics step after the controller's would."""
    ours, bench = los_against_benchmark(HelmEnv(time_limit_s=70.0), BENCHMARK_SCENARIO)
    assert ours["reached"] == bench["reached"] >= 2
    assert ours["xte_mean"] == pytest.approx(bench["xte_mean"], rel=0.05)


def test_reward_is_progress_minus_xte_and_effort_recomputed_from_the_trace():
    env = HelmEnv(w_progress=1.3, w_xte=0.7, w_effort=0.4, course_length_m=5.0, course_spacing_m=5.0,
                  course_rows=2)
    env.reset(seed=5)
    actions = [np.array([1.0, 0.9])] * 40 + [np.array([0.2, 1.0])] * 20
    rewards = [env.step(a)[1] for a in actions]
    tr = env.trace()
    points = np.vstack([tr.start, tr.waypoints])
    positions = np.vstack([tr.start, tr.position])
    index = np.concatenate([[0], tr.index])
    for k, (a, reward) in enumerate(zip(actions, rewards)):
        i = index[k]  # the leg in force when step k began
        a0, b0 = points[i], points[i + 1]
        u = (b0 - a0) / np.linalg.norm(b0 - a0)
        gained = float(np.dot(positions[k + 1] - positions[k], u))
        offset = positions[k + 1] - a0
        xte = abs(u[0] * offset[1] - u[1] * offset[0])
        expected = 1.3 * gained - (0.7 * xte + 0.4 * 0.5 * float(a @ a)) * 0.1
        assert reward == pytest.approx(expected, abs=1e-9)
    assert index[-1] >= 1  # the check crossed a waypoint switch


def test_observation_is_the_waypoint_and_leg_start_in_the_body_frame():
    env = HelmEnv()
    obs, _ = env.reset(seed=2)
    for _ in range(30):
        obs, *_ = env.step(np.array([0.3, 1.0]))  # turning left
    est = env.estimate
    c, s = math.cos(est.yaw), math.sin(est.yaw)
    world_to_body = np.array([[c, s], [-s, c]])
    assert np.allclose(obs[3:5], world_to_body @ (env.course[0] - est.position))
    assert np.allclose(obs[5:7], world_to_body @ (env.start - est.position))
    assert np.allclose(obs[:3], est.nu[:3]) and est.yaw > 0.2  # the turn is seen in the frame


def test_episode_ends_course_done_fence_and_time_limit():
    done = HelmEnv(course_length_m=6.0, course_rows=1)
    episode = run_episode(done, LosPolicy(done), seed=1)
    assert episode["terminated"] and not episode["truncated"] and episode["info"]["waypoint"] == 1
    fence = HelmEnv(fence_margin_m=2.0)
    episode = run_episode(fence, lambda o, i: np.array([-1.0, -1.0]), seed=1, max_steps=200)
    assert episode["terminated"] and fence.loop.truth.position[0] < fence.start[0] - 2.0
    timed = HelmEnv(time_limit_s=1.0)
    episode = run_episode(timed, lambda o, i: np.zeros(2), seed=1)
    assert episode["truncated"] and not episode["terminated"] and episode["steps"] == 10


def test_weather_is_drawn_from_the_seed():
    env = HelmEnv()
    env.reset(seed=11)
    assert env.scenario == draw_scenarios(11, 1, "helm", 0.4, (2.0, 7.0))[0]
    first = env.scenario
    env.reset()
    assert env.scenario != first
    env.reset(options={"scenario": BENCHMARK_SCENARIO})
    assert env.scenario == BENCHMARK_SCENARIO
    with pytest.raises(ValueError, match="unknown option"):
        env.reset(options={"wind": 3.0})


def test_an_unknown_render_view_is_refused():
    with pytest.raises(ValueError, match="render_view"):
        HelmEnv(render_view="3d")


@pytest.mark.skipif(not os.environ.get("MUJOCO_GL"),
                    reason="the 3-D view needs MUJOCO_GL (egl, osmesa) set before mujoco is imported")
def test_scene_view_shows_the_hull_in_the_middle_of_the_frame():
    env = HelmEnv(render_mode="rgb_array", render_view="scene")
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    # the tracking camera keeps the lit hull in the middle; the void around it renders black
    assert image[80:160, 100:220].max() > 100 and image[:30].max() < 30
    env.close()
