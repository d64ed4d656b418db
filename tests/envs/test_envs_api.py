"""The environments' Gymnasium contract: registration, check_env, seeding, bad actions, renders."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env

import asvsim.envs  # noqa: F401  (registers the environments)
from asvsim.envs.survey import SurveyEnv
from asvsim.errors import ConfigError
from asvsim.mission.config import KinematicConfig, PlanningConfig

#: A short survey: few samples, a coarse evaluation grid, a small planning grid.
SMALL = {"samples": 12, "eval_max_nodes": 300, "capacity": 10}


def small_survey(**kw):
    return gym.make("asvsim/Survey-v0", **{"planning": PlanningConfig(grid_shape=(5, 6)), **SMALL, **kw})


def checked(env, skip_render_check: bool = False) -> None:
    """check_env with its warnings as errors (an observation outside its space is only a warning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=skip_render_check)


def test_make_with_module_prefix_registers_and_builds_both():
    assert {"asvsim/Survey-v0", "asvsim/Helm-v0"} <= set(gym.registry)
    env = gym.make("asvsim.envs:asvsim/Survey-v0", **SMALL)
    assert isinstance(env.unwrapped, SurveyEnv)


@pytest.mark.parametrize("action", ["discrete", "box"])
@pytest.mark.parametrize("reward", ["nmse", "variance"])
def test_check_env_survey_kinematic(action, reward):
    checked(small_survey(action=action, reward=reward, render_mode="rgb_array"))


@pytest.mark.parametrize("action, reward", [("discrete", "nmse"), ("box", "variance")])
def test_check_env_survey_mujoco(action, reward):
    """The MuJoCo boat on a static world (3 pings at 10 Hz, no re-planning park; the frames are
    the platform's position and the map, checked on the kinematic variants)."""
    checked(small_survey(platform="mujoco", samples=3, ping_hz=10.0, action=action, reward=reward,
                         planning=PlanningConfig(grid_shape=(5, 6), replan_fixed_s=0.0)),
            skip_render_check=True)


def test_check_env_helm():
    """The default boat (the otter's first loop costs ~4 s of one-time set-up; its episode was
    run by hand: docs/notes/issue-19.md)."""
    checked(gym.make("asvsim/Helm-v0", time_limit_s=1.0, render_mode="rgb_array"))


def observations(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    seq = [obs]
    for a in actions:
        seq.append(env.step(a)[0])
    return seq


def flat(seq) -> np.ndarray:
    return np.concatenate([np.concatenate([np.ravel(v) for v in (o.values() if isinstance(o, dict) else [o])])
                           for o in seq])


@pytest.mark.parametrize("name, actions", [
    ("asvsim/Survey-v0", [3, 17, 8]),
    ("asvsim/Helm-v0", [np.array([0.8, 0.6])] * 8 + [np.array([-0.2, 0.9])] * 4),
])
def test_same_seed_same_observations_other_seed_differs(name, actions):
    kwargs = {"samples": 60, "eval_max_nodes": 300, "capacity": 10,
              "kinematic": KinematicConfig(step_m=15.0)} if "Survey" in name else {}
    env = gym.make(name, **kwargs)
    first = flat(observations(env, 7, actions))
    again = flat(observations(env, 7, actions))
    other = flat(observations(env, 8, actions))
    assert np.array_equal(first, again)
    assert first.shape == other.shape and not np.array_equal(first, other)


@pytest.mark.parametrize("bad", [-1, 30, 2.5, np.nan, True, np.array([1, 2])])
def test_survey_discrete_bad_action_raises_and_leaves_the_episode_intact(bad):
    env = small_survey(random_start=False)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    # The refused step changed nothing: the next good step is a fresh env's first step.
    fresh = small_survey(random_start=False)
    fresh.reset(seed=0)
    assert np.array_equal(flat([env.step(4)[0]]), flat([fresh.step(4)[0]]))


@pytest.mark.parametrize("bad", [np.array([0.0, 1.5]), np.array([np.nan, 0.0]), np.zeros(3)])
def test_box_actions_out_of_the_box_raise(bad):
    survey = small_survey(action="box")
    survey.reset(seed=0)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        survey.step(bad)
    helm = gym.make("asvsim/Helm-v0")
    helm.reset(seed=0)
    t0 = helm.unwrapped.loop.time
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        helm.step(bad)
    assert helm.unwrapped.loop.time == t0  # nothing ran


def test_box_action_on_land_snaps_to_the_nearest_reachable_water_node():
    env = small_survey(action="box", world="ocean").unwrapped
    b = env.world.bathymetry
    gx, gy = np.meshgrid(b.x, b.y)
    wet = env.fence.contains(gx, gy)
    land = np.array([gx[~wet][0], gy[~wet][0]])  # the first node off the reachable water
    xmin, xmax, ymin, ymax = b.bounds
    action = 2.0 * (land - [xmin, ymin]) / np.array([xmax - xmin, ymax - ymin]) - 1.0
    d2 = np.where(wet, (gx - land[0]) ** 2 + (gy - land[1]) ** 2, np.inf)
    j, i = np.unravel_index(np.argmin(d2), d2.shape)
    assert np.array_equal(env.target_of(action), [gx[j, i], gy[j, i]])
    assert np.allclose(env.target_of(env.action_for(env.grid.points[4])), env.grid.points[4], rtol=0, atol=1e-12)


def test_mujoco_on_a_dynamic_world_is_refused_at_make():
    from asvsim.errors import WorldError

    with pytest.raises(WorldError, match="dynamic"):
        gym.make("asvsim/Survey-v0", world="dynamic", platform="mujoco", samples=5)


def test_unknown_config_key_is_a_config_error_naming_it():
    with pytest.raises(ConfigError, match="sampels"):
        gym.make("asvsim/Survey-v0", sampels=10)
    with pytest.raises(ConfigError, match="course_rowz"):
        gym.make("asvsim/Helm-v0", course_rowz=2)


def test_step_after_the_budget_is_spent_is_refused():
    env = small_survey(random_start=False)
    env.reset(seed=0)
    terminated = False
    for a in (0, 29, 0, 29, 0, 29):
        *_, terminated, _, _ = env.step(a)
        if terminated:
            break
    assert terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_frames_put_the_boat_and_the_target_where_they_are():
    from asvsim.envs.render import TARGET, TRACK, Canvas

    env = small_survey(world="ocean", render_mode="rgb_array").unwrapped
    env.reset(seed=2)
    env.step(7)
    image = env.render()
    xmin, xmax, ymin, ymax = env.world.bathymetry.bounds
    canvas = Canvas(env.world.bathymetry.bounds)
    assert image.shape == (round(320 * (ymax - ymin) / (xmax - xmin)), 320, 3) and image.dtype == np.uint8
    for xy, colour in ((env.mission.platform.position, TRACK), (env.grid.points[7], TARGET)):
        col = int((xy[0] - xmin) / (xmax - xmin) * 320)  # the module's pixel rule, written out
        row = int((ymax - xy[1]) / (ymax - ymin) * canvas.height)
        assert np.array_equal(image[min(row, canvas.height - 1), min(col, 319)], colour)
