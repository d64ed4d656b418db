"""Bad input names its culprit; divergence stops with when and what."""

from __future__ import annotations

import math

import pytest

from asvsim.errors import ConfigError
from asvsim.core.config import from_mapping
from asvsim.physics.config import CurrentConfig, WindConfig
from asvsim.errors import SimulationDiverged
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim
from asvsim.errors import ModelError
import asvsim.mission.config  # noqa: F401  (registers TrialConfig: the keys asserted are its paths)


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


@pytest.mark.parametrize("build,key", [
    (lambda: VesselConfig(initial_yaw=math.nan), "vessel.initial_yaw"),
    (lambda: VesselConfig(initial_xy=(math.inf, 0.0)), "vessel.initial_xy"),
    (lambda: VesselConfig(timestep=math.nan), "vessel.timestep"),
    (lambda: VesselConfig(timestep=-0.01), "vessel.timestep"),
    (lambda: WindConfig(gust_std=-1.0), "vessel.wind.gust_std"),
    (lambda: WindConfig(toward_deg=math.inf), "vessel.wind.toward_deg"),
    (lambda: WindConfig(mean_speed=math.nan), "vessel.wind.mean_speed"),
    (lambda: CurrentConfig(gyre_center=(math.nan, 0.0)), "vessel.current.gyre_center"),
    (lambda: CurrentConfig(toward_deg=-math.inf), "vessel.current.toward_deg"),
    (lambda: CurrentConfig(gyre_radius=0.0), "vessel.current.gyre_radius"),
])
def test_code_built_configs_are_checked_like_toml(build, key):
    """Non-finite and out-of-range values given in Python fail where the config is built."""
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        build()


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


@pytest.mark.parametrize("index,value", [(0, math.nan), (1, math.inf), (3, math.nan)])
def test_bad_position_or_attitude_stops_with_time_and_state(index, value):
    """x, y and the quaternion are checked too; MuJoCo alone would reset them to the origin silently."""
    sim = VesselSim(VesselConfig(), seed=0)
    sim.advance(0.5, 0.5, 1.0)
    when = sim.time
    sim.data.qpos[index] = value
    with pytest.raises(SimulationDiverged, match=rf"t = {when:.3f} s: position .*{value}"):
        sim.step(0.5, 0.5)


@pytest.fixture(scope="module")
def absurd_thrust_model(tmp_path_factory):
    """The default boat with thrusters so strong that MuJoCo's acceleration overflows its 1e10 limit."""
    import importlib.resources
    text = importlib.resources.files("asvsim.models").joinpath("asv.xml").read_text()
    old = '<numeric name="thruster_max_forward" data="45"/>'
    assert old in text
    path = tmp_path_factory.mktemp("absurd") / "absurd.xml"
    path.write_text(text.replace(old, '<numeric name="thruster_max_forward" data="1e18"/>'))
    return str(path)


@pytest.fixture
def mujoco_warnings():
    """MuJoCo's warning texts, captured instead of printed and appended to ./MUJOCO_LOG.TXT."""
    import mujoco
    previous, texts = mujoco.get_mju_user_warning(), []
    mujoco.set_mju_user_warning(texts.append)
    yield texts
    mujoco.set_mju_user_warning(previous)


def test_mujoco_instability_in_a_single_step_names_the_step(absurd_thrust_model, mujoco_warnings):
    sim = VesselSim(VesselConfig(model=absurd_thrust_model), seed=0)
    sim.advance(0.0, 0.0, 0.5)
    start = sim.time
    with pytest.raises(SimulationDiverged,
                       match=rf"from t = {start:.3f} s to t = {start + sim.dt:.3f} s.*bad qacc"):
        sim.step(1.0, 1.0)
    assert any("QACC" in text for text in mujoco_warnings)


def test_mujoco_instability_is_not_silently_reset(absurd_thrust_model, mujoco_warnings):
    """Within a long advance the run stops at the step after MuJoCo's flag, not at its end."""
    sim = VesselSim(VesselConfig(model=absurd_thrust_model), seed=0)
    with pytest.raises(SimulationDiverged, match=rf"diverged at t = {sim.dt:.3f} s.*MuJoCo flagged bad qacc"):
        sim.advance(1.0, 1.0, 10.0)
    assert sim.time == pytest.approx(sim.dt)
    assert abs(sim.data.qvel[0]) > 1e3       # left as it broke: no reset to rest at the origin
    assert any("QACC" in text for text in mujoco_warnings)


def test_capsize_stops_with_time_and_angle():
    # a low capsize threshold and a strong beam wind: the heel crosses it
    cfg = VesselConfig(capsize_tilt_deg=2.0, wind=WindConfig(mean_speed=25.0, toward_deg=90.0))
    sim = VesselSim(cfg, seed=0)
    with pytest.raises(SimulationDiverged, match=r"capsized at t = .* roll"):
        sim.advance(0.0, 0.0, 30.0)


def test_unknown_site(sim):
    with pytest.raises(ValueError, match="unknown site 'mast'"):
        sim.site_pose("mast")
