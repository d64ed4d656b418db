"""informative-path in the mission: selectable by name, pings priced as the platform pings,
the candidate layouts as configured, and a short trial that never pings over land."""

import math

import numpy as np
import pytest

from asvsim.errors import ConfigError
from asvsim.mission.config import (
    PLANNER_NAMES,
    KinematicConfig,
    PlanningConfig,
    TrialConfig,
)
from asvsim.mission.loop import build_planner, kinematic_step, run_mission
from asvsim.mission.run import load_trial_world
from asvsim.mission.trial import Recorder
from asvsim.world.geofence import Geofence
from planning import InformativePathPlanner
from tests.mission.test_mission_levels import _pond_world


def _planner(cfg, world):
    return build_planner(cfg, world, Geofence(world.bathymetry, world.default_start))


@pytest.fixture(scope="module")
def lake():
    return load_trial_world(TrialConfig(platform="kinematic", samples=10))


def test_pings_are_priced_at_the_platforms_spacing(lake):
    assert "informative-path" in PLANNER_NAMES
    kin = TrialConfig(planner="informative-path", platform="kinematic", samples=10)
    planner = _planner(kin, lake)
    assert isinstance(planner, InformativePathPlanner)
    assert planner.legs.ping_spacing == kinematic_step(kin, lake) == min(lake.bathymetry.dx, lake.bathymetry.dy)
    stepped = TrialConfig(planner="informative-path", platform="kinematic", samples=10,
                          kinematic=KinematicConfig(step_m=3.0))
    assert _planner(stepped, lake).legs.ping_spacing == 3.0
    boat = TrialConfig(planner="informative-path", platform="mujoco", speed_mps=1.2, ping_hz=2.0)
    assert _planner(boat, lake).legs.ping_spacing == pytest.approx(0.6)


def test_candidate_layouts_follow_the_config(lake):
    margin = PlanningConfig().lawnmower_margin_m
    path = _planner(TrialConfig(planner="informative-path", platform="kinematic", samples=10), lake)
    assert path.grid.layout == "edge" and path.grid.margin == margin and path.objective == "variance"
    mi = _planner(TrialConfig(planner="informative-path", platform="kinematic", samples=10,
                              planning=PlanningConfig(path_objective="information")), lake)
    assert mi.objective == "information"
    xmin = lake.bathymetry.bounds[0]
    assert path.grid.points[:, 0].min() == pytest.approx(xmin + margin)
    paper = _planner(TrialConfig(planner="informative", platform="kinematic", samples=10), lake)
    assert paper.grid.layout == "centres"
    edge = _planner(TrialConfig(planner="informative", platform="kinematic", samples=10,
                                planning=PlanningConfig(informative_layout="edge")), lake)
    assert edge.grid.layout == "edge"
    with pytest.raises(ConfigError, match="planning.path_layout"):
        TrialConfig(planning=PlanningConfig(path_layout="ring"))
    with pytest.raises(ConfigError, match="planning.path_objective"):
        TrialConfig(planning=PlanningConfig(path_objective="entropy"))
    with pytest.raises(ConfigError, match="planning.path_legs"):
        TrialConfig(planning=PlanningConfig(path_legs=0))


def test_a_short_trial_samples_only_water(tmp_path):
    world = _pond_world(tmp_path)                     # land west of x = 18 m
    cfg = TrialConfig(world=str(tmp_path / "w.npz"), planner="informative-path", platform="kinematic",
                      samples=120, start_xy=(60.0, 40.0))
    rec = Recorder(world)
    run_mission(cfg, world, rec)
    pings = [r.ping for r in rec.pings]
    assert sum(r.sample is not None for r in rec.pings) == 120
    assert all(math.isfinite(p.depth_measured) for p in pings)
    assert min(p.x_true for p in pings) >= 18.0        # never over the land
    assert np.ptp([p.x_true for p in pings]) > 20.0      # it moved across the pond
