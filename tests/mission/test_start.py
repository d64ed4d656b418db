"""The trial's start and the kinematic platform's seeded start jitter (asvsim.mission.start)."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from asvsim.errors import ConfigError, WorldError
from asvsim.mission.config import KinematicConfig, TrialConfig, load_config
from asvsim.mission.run import load_trial_world, run_trial
from asvsim.mission.start import trial_start

BASE = TrialConfig(platform="kinematic", samples=200)


def _with_jitter(cfg, jitter):
    return replace(cfg, kinematic=replace(cfg.kinematic, start_jitter_m=jitter))


def test_without_jitter_the_start_is_the_one_asked_for_whatever_the_seed():
    world = load_trial_world(BASE)
    for seed in (0, 1, 7):
        assert np.array_equal(trial_start(replace(BASE, seed=seed), world), world.default_start)
    asked = replace(BASE, start_xy=(10.0, -5.0))
    assert np.array_equal(trial_start(asked, world), [10.0, -5.0])


def test_jitter_moves_the_kinematic_start_within_its_bound_by_the_seed():
    world = load_trial_world(BASE)
    cfg = _with_jitter(replace(BASE, start_xy=(10.0, -5.0)), 0.001)
    starts = np.array([trial_start(replace(cfg, seed=seed), world) for seed in range(20)])
    offsets = starts - [10.0, -5.0]
    assert np.all(np.abs(offsets) <= 0.001) and np.all(offsets != 0.0)
    assert len({tuple(s) for s in starts}) == 20  # every seed its own start
    np.testing.assert_array_equal(trial_start(replace(cfg, seed=3), world), starts[3])  # and the same again
    # Uniform on the square: over many seeds the offsets fill it (mean ~0, spread ~ j / sqrt(3)).
    many = np.array([trial_start(replace(cfg, seed=s), world) for s in range(400)]) - [10.0, -5.0]
    assert np.all(np.abs(many.mean(axis=0)) < 1e-4)
    np.testing.assert_allclose(many.std(axis=0), 0.001 / np.sqrt(3), rtol=0.15)
    # The boat's start is never moved: there the seed already drives the sensors' noise.
    boat = replace(cfg, platform="mujoco")
    assert np.array_equal(trial_start(boat, world), [10.0, -5.0])


def test_a_jittered_start_stays_on_the_water_and_a_start_on_land_is_refused():
    world = load_trial_world(BASE)
    xmin = world.bathymetry.bounds[0]
    edge = _with_jitter(replace(BASE, start_xy=(xmin, 0.0)), 0.5)  # on the box's west edge
    starts = np.array([trial_start(replace(edge, seed=seed), world) for seed in range(40)])
    # Half the square is outside: those draws are drawn again, so every start is inside,
    # within the bound, and spread over the inside half.
    assert np.all(starts[:, 0] >= xmin) and np.all(np.abs(starts - (xmin, 0.0)) <= 0.5)
    assert np.all([world.bathymetry.in_water(*s) for s in starts])
    assert 0.15 < np.median(starts[:, 0] - xmin) < 0.35
    with pytest.raises(WorldError, match="start_xy"):  # the start asked for is checked first
        trial_start(replace(edge, start_xy=(xmin - 1.0, 0.0)), world)


def test_jitter_gives_up_naming_the_option_when_no_draw_lands_on_water():
    class Shore:  # a world whose start is water but every point around it land
        name = "pinhole"
        default_start = np.array([1.0, 2.0])

        def check_start(self, xy):
            return np.asarray(xy, dtype=float)

        class bathymetry:
            @staticmethod
            def in_water(x, y):
                return False

    with pytest.raises(WorldError, match=r"kinematic.start_jitter_m = 0.001: 64 draws .* 'pinhole'"):
        trial_start(_with_jitter(BASE, 0.001), Shore())


@pytest.mark.parametrize("value", [-0.001, 1.5, float("nan")])
def test_a_bad_jitter_is_refused_naming_the_key(tmp_path, value):
    path = tmp_path / "t.toml"
    path.write_text(f'platform = "kinematic"\n[kinematic]\nstart_jitter_m = {value}\n')
    with pytest.raises(ConfigError, match="kinematic.start_jitter_m"):
        load_config(path)
    with pytest.raises(ConfigError, match="start_jitter_m"):
        KinematicConfig(start_jitter_m=value)


def test_seeds_give_the_deterministic_planner_independent_realisations(tmp_path):
    # The informative planner draws no random numbers: without jitter two seeds run the same
    # trial; with 1 mm they are two realisations of the chaotic loop, each recorded with its start.
    runs = {}
    for jitter in (0.0, 0.001):
        for seed in (0, 1):
            cfg = _with_jitter(replace(BASE, seed=seed, planner="informative"), jitter)
            out = tmp_path / f"j{jitter}-s{seed}"
            run_trial(cfg, out, progress=False, figures=False)
            nmse = [float(r["nmse"]) for r in csv.DictReader((out / "metrics.csv").open())]
            start = json.loads((out / "summary.json").read_text())["start"]
            runs[jitter, seed] = (nmse, (start["x_m"], start["y_m"]))
    world = load_trial_world(BASE)
    assert runs[0.0, 0] == runs[0.0, 1]
    assert runs[0.0, 0][1] == tuple(world.default_start)
    for seed in (0, 1):
        assert np.all(np.abs(np.subtract(runs[0.001, seed][1], world.default_start)) <= 0.001)
    assert runs[0.001, 0][0] != runs[0.001, 1][0]  # the curves part
