"""Bad input names its culprit; divergence stops with when and what."""

from __future__ import annotations

import math

import pytest

from asvsim.config import ConfigError, from_mapping
from asvsim.environment import WindConfig
from asvsim.vessel import SimulationDiverged, VesselConfig, VesselSim
from asvsim.vessel_params import ModelError


@pytest.fixture(scope="module")
def sim():
    return VesselSim(VesselConfig(), seed=0)


@pytest.mark.parametrize("left,right,culprit", [(math.nan, 0, "left"), (0, math.inf, "right"),
                                                (1.5, 0, "left"), (0, -1.01, "right"), ("x", 0, "left")])
def test_bad_commands_name_the_thruster(sim, left, right, culprit):
    with pytest.raises(ValueError, match=f"command {culprit}"):
        sim.step(left, right)


def test_bad_durations(sim):
    with pytest.raises(ValueError, match="duration"):
        sim.advance(0, 0, 0.015)
    with pytest.raises(ValueError, match="duration"):
        sim.advance(0, 0, -1.0)
    with pytest.raises(ValueError, match="duration"):
        sim.advance(0, 0, math.nan)


@pytest.mark.parametrize("mapping,key", [({"wind": {"gusts": 1.0}}, "wind.gusts"),
                                         ({"timestep": 0.2}, "timestep"),
                                         ({"current": {"speed": -1.0}}, "current.speed"),
                                         ({"bogus": 1}, "bogus"),
                                         ({"wind": {"mean_speed": math.nan}}, "wind.mean_speed")])
def test_config_errors_name_the_key(mapping, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        from_mapping(VesselConfig, mapping)


def test_code_built_configs_are_checked_too():
    with pytest.raises(ConfigError, match="timestep"):
        VesselSim(VesselConfig(timestep=-0.01))
    with pytest.raises(ConfigError, match="wind.gust_std"):
        VesselSim(VesselConfig(wind=WindConfig(gust_std=-1.0)))


def test_missing_model_file():
    with pytest.raises(ModelError, match="not found"):
        VesselSim(VesselConfig(model="/nonexistent/boat.xml"))


def test_malformed_mjcf_names_the_file(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body name='hull'>")
    with pytest.raises(ModelError, match="broken.xml"):
        VesselSim(VesselConfig(model=str(bad)))


def test_incomplete_mjcf_names_the_missing_item(tmp_path):
    import importlib.resources
    text = importlib.resources.files("asvsim.models").joinpath("asv.xml").read_text()
    missing = tmp_path / "nodamp.xml"
    missing.write_text(text.replace('<numeric name="linear_damping"', '<numeric name="linear_dampingX"'))
    with pytest.raises(ModelError, match="linear_damping"):
        VesselSim(VesselConfig(model=str(missing)))
    nosite = tmp_path / "nosite.xml"
    nosite.write_text(text.replace('site name="sounder"', 'site name="sonar"'))
    with pytest.raises(ModelError, match="sounder"):
        VesselSim(VesselConfig(model=str(nosite)))
    negative = tmp_path / "neg.xml"
    negative.write_text(text.replace('name="crossflow_cd" data="1.3"', 'name="crossflow_cd" data="-1.3"'))
    with pytest.raises(ModelError, match="crossflow_cd"):
        VesselSim(VesselConfig(model=str(negative)))


def test_nan_state_stops_with_time_and_what():
    sim = VesselSim(VesselConfig(), seed=0)
    sim.advance(0.5, 0.5, 1.0)
    sim.data.qvel[0] = math.nan
    with pytest.raises(SimulationDiverged, match=r"t = 1\.000 s.*velocity"):
        sim.step(0.5, 0.5)


def test_capsize_stops_with_time_and_angle():
    # a low capsize threshold and a strong beam wind: the heel crosses it
    cfg = VesselConfig(capsize_tilt_deg=2.0, wind=WindConfig(mean_speed=25.0, toward_deg=90.0))
    sim = VesselSim(cfg, seed=0)
    with pytest.raises(SimulationDiverged, match=r"capsized at t = .* roll"):
        sim.advance(0.0, 0.0, 30.0)


def test_unknown_site(sim):
    with pytest.raises(ValueError, match="unknown site 'mast'"):
        sim.site_pose("mast")
