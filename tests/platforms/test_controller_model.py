"""The controllers' default model (asvsim.platforms.controller_model): the identified models shipped
for asv and otter are what ``asvsim identify`` regenerates, the default resolves per boat, and a
trial's config records the model it used."""

from __future__ import annotations

import pytest

from asvsim.control.config import ControllerConfig, ModelConfig
from asvsim.control.model import ManeuveringModel
from asvsim.core.config import dumps_toml, from_mapping, to_mapping
from asvsim.platforms.config import MujocoConfig, PhysicalLoopConfig
from asvsim.platforms.controller_model import controller_model, resolve, shipped_model
from asvsim.platforms.identification import MODEL_KEYS
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim
from tests.platforms.test_identification import identify


@pytest.mark.slow
@pytest.mark.parametrize("boat", ["asv", "otter"])
def test_shipped_model_is_what_identify_regenerates(boat):
    """Identification is deterministic, so regenerating must give the shipped values to within a
    hundredth of each value's own 95 % interval (the fit's uncertainty, from the fit just run)."""
    _, _, result, _ = identify(boat)
    ci = {n: c for row in (result.surge, result.sway, result.yaw) for n, c in zip(row.names, row.ci95, strict=True)}
    shipped = shipped_model(boat)
    assert shipped.source == "identified"
    for key in MODEL_KEYS:
        assert getattr(shipped, key) == pytest.approx(getattr(result.model, key), abs=0.01 * ci[key]), key


def test_the_default_resolves_to_the_shipped_model_for_our_boats_and_physics_for_a_users_file():
    assert ModelConfig().source == "boat"
    for boat in ("asv", "otter"):
        assert resolve(ModelConfig(), boat) == shipped_model(boat)
    assert resolve(ModelConfig(), "/home/me/my_boat.xml") == ModelConfig(source="physics")
    explicit = ModelConfig(source="identified", m11=80.0, m22=100.0, m66=40.0)
    assert resolve(explicit, "asv") is explicit
    assert resolve(ModelConfig(source="physics"), "asv").source == "physics"


def test_controller_model_uses_the_shipped_values_with_the_boats_thrusters():
    params = VesselSim(VesselConfig(model="otter")).params
    physical = ManeuveringModel.from_vessel_params(params)
    got = controller_model(ControllerConfig().model, "otter", params)
    assert got.m66 == shipped_model("otter").m66 and got.n_uv == shipped_model("otter").n_uv
    assert (got.lever, got.max_forward, got.max_reverse) == (physical.lever, physical.max_forward,
                                                             physical.max_reverse)
    with pytest.raises(ValueError, match="resolve"):
        ManeuveringModel.from_config(ModelConfig(), params)


def test_a_trial_config_records_the_resolved_model_and_loads_back_equal():
    import tomllib

    from asvsim.mission.config import TrialConfig

    cfg = TrialConfig()
    recorded = to_mapping(cfg)["mujoco"]["controller"]["model"]
    assert recorded["source"] == "identified" and recorded["m66"] == shipped_model("asv").m66
    assert from_mapping(TrialConfig, tomllib.loads(dumps_toml(to_mapping(cfg)))) == cfg
    user = MujocoConfig(loop=PhysicalLoopConfig(vessel=VesselConfig(model="otter")))
    assert user.controller.model == shipped_model("otter")


def test_a_config_moved_to_another_boat_gets_that_boats_model_not_the_old_ones():
    from dataclasses import replace
    asv = MujocoConfig()
    assert asv.controller.model == shipped_model("asv") and asv.controller.model.boat == "asv"
    otter = replace(asv, loop=PhysicalLoopConfig(vessel=VesselConfig(model="otter")))
    assert otter.controller.model == shipped_model("otter")
    assert otter.controller.model.m66 != asv.controller.model.m66
    # a user's own boat falls back to physics; a user's own identified model stays as given
    own = replace(asv, loop=PhysicalLoopConfig(vessel=VesselConfig(model="/home/me/my_boat.xml")))
    assert own.controller.model == ModelConfig(source="physics")
    mine = ModelConfig(source="identified", m11=80.0, m22=100.0, m66=40.0)
    assert resolve(mine, "otter") is mine


@pytest.mark.parametrize("source", ["boat", "physics"])
def test_model_values_without_source_identified_are_refused_by_key(source):
    from asvsim.errors import ConfigError
    with pytest.raises(ConfigError, match=r"source.*ignores the model's values \(m66, d66q given\)"):
        ModelConfig(source=source, m66=30.0, d66q=400.0)
    with pytest.raises(ConfigError, match=r"source.*\(boat given\)"):
        ModelConfig(source=source, boat="asv")
