"""System identification of the 3-DOF model from the 6-DOF boat (asvsim.platforms.identification)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from asvsim.cli import main
from asvsim.control.config import ControllerConfig, ModelConfig
from asvsim.control.model import ManeuveringModel
from asvsim.core.config import load_toml
from asvsim.errors import ConfigError
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim
from asvsim.physics.vessel_params import system_mass_matrix
from asvsim.platforms import identification as ident
from asvsim.platforms import manoeuvres as mv


@functools.cache
def identify(boat: str):
    """(sim, physical model, identification, held-out zig-zag track) of one boat, once per session."""
    def make():
        return VesselSim(VesselConfig(model=boat))
    sim = make()
    base = ManeuveringModel.from_vessel_params(sim.params)
    result = ident.fit(ident.training_runs(make, mv.profile_for(boat)), base, sim.hull)
    _, held_out = mv.zigzag(make(), *mv.profile_for(boat).zigzag, switches=4, approach_s=10.0,
                            sample_dt=ident.SAMPLE_DT)
    return sim, base, result, held_out


@pytest.mark.slow
@pytest.mark.parametrize("boat", ["asv", "otter"])
def test_identified_model_predicts_a_held_out_zigzag(boat):
    """Open loop from rest on the held-out zig-zag's commands: yaw-rate peaks within 15 %; the
    model derived from the physical parameters (ideal-fluid Munk moment) misses them by > 50 %."""
    sim, base, result, held_out = identify(boat)
    truth, predicted = ident.validate(result.model, held_out, sim.hull)
    assert len(truth) >= 3
    assert predicted == pytest.approx(truth, rel=0.15)
    truth, physical = ident.validate(base, held_out, sim.hull)
    assert np.all(physical > 1.5 * truth)
    # the fits explain their rows: residual RMS under 5 % of each row's RMS
    for row in (result.surge, result.sway, result.yaw):
        assert row.rms < 0.05 * row.target_rms


@pytest.mark.slow
def test_identified_otter_recovers_the_parameters_it_was_built_from():
    """The Otter's mass, damping and the mass coupling m x_g are known: the fit finds them within
    their 95 % intervals or a few per cent; the yaw Munk coefficient, absent from our 6-DOF boat,
    comes out near zero instead of m11 - m22 = -77 kg."""
    sim, _, result, _ = identify("otter")
    M = system_mass_matrix(sim.hull)
    m = result.model
    assert m.m11 == pytest.approx(M[0, 0], rel=0.02)
    assert m.m66 == pytest.approx(M[5, 5], rel=0.05)
    assert m.m26 == pytest.approx(M[1, 5], rel=0.1)          # m x_g, FLU
    assert m.d11 == pytest.approx(sim.hull.linear_damping[0], rel=0.01)
    assert m.d66 == pytest.approx(sim.hull.linear_damping[5], rel=0.1)
    assert abs(m.n_uv) < 0.15 * abs(M[0, 0] - M[1, 1])
    assert all(c > 0 for c in result.surge.ci95 + result.sway.ci95 + result.yaw.ci95)


@pytest.mark.slow
def test_identify_command_writes_a_controller_toml_that_loads(tmp_path, capsys):
    out = tmp_path / "otter.toml"
    assert main(["identify", "--model", "otter", "--out", str(out)]) == 0
    assert capsys.readouterr().out == out.read_text()
    cfg = load_toml(ControllerConfig, out)
    sim, _, result, _ = identify("otter")
    model = ManeuveringModel.from_config(cfg.model, sim.params)
    for key in ident.MODEL_KEYS:
        assert getattr(model, key) == pytest.approx(getattr(result.model, key), rel=1e-12)
    assert model.lever == result.model.lever and model.max_forward == result.model.max_forward



def test_identify_command_names_a_missing_model(capsys):
    assert main(["identify", "--model", "nosuch.xml"]) == 2
    err = capsys.readouterr().err
    assert "nosuch.xml" in err and len(err.strip().splitlines()) == 1


def test_identify_checks_its_out_before_the_manoeuvres(tmp_path, capsys):
    """A directory or a path under a file as --out: exit 2 naming it, before the model is even
    read (nosuch.xml would otherwise be the error), and nothing written."""
    a_file = tmp_path / "afile"
    a_file.write_text("x\n")
    for out, message in ((tmp_path, f"{tmp_path}: is a directory, not a file (choose another --out)"),
                         (a_file / "m.toml", f"{a_file / 'm.toml'}: cannot create the output file "
                                             f"({a_file} is a file)")):
        assert main(["identify", "--model", "nosuch.xml", "--out", str(out)]) == 2
        assert capsys.readouterr().err.strip() == f"asvsim identify: error: {message}"
    assert [p.name for p in tmp_path.iterdir()] == ["afile"] and a_file.read_text() == "x\n"


def test_identified_model_config_needs_positive_masses():
    with pytest.raises(ConfigError, match=r"m22"):
        ModelConfig(source="identified", m11=80.0, m66=40.0)
    with pytest.raises(ConfigError, match=r"m26"):
        ModelConfig(source="identified", m11=80.0, m22=100.0, m66=40.0, m26=70.0)
    assert ModelConfig(m11=0.0).source == "boat"         # the boat's default ignores the values
    assert ModelConfig(source="physics", m11=0.0).m11 == 0.0
