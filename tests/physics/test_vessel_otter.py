"""The Otter model: published matrices, and the one-time NED/FRD -> FLU conversion into otter.xml."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asvsim.physics import otter_reference as ref
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim
from asvsim.physics.vessel_params import load_model, restoring_matrix, system_mass_matrix


@pytest.fixture(scope="module")
def otter():
    return load_model("otter")[1]


def test_reference_formulas_reproduce_the_published_diagonals():
    r = ref.published()
    assert np.diag(r["M"]) == pytest.approx(ref.PUBLISHED_M_DIAG, rel=3e-3)
    assert np.diag(r["G"]) == pytest.approx(ref.PUBLISHED_G_DIAG, rel=1e-3)
    assert np.diag(r["D"]) == pytest.approx(ref.PUBLISHED_D_DIAG, rel=3e-3)


def test_frame_conversion_is_a_rotation_by_pi_about_x():
    # a point 1 m to starboard and 1 m below (FRD) is 1 m right (-y) and 1 m down (-z) in FLU
    assert ref.ned_to_flu_vector([0.5, 1.0, 1.0]) == pytest.approx([0.5, -1.0, -1.0])
    rot = np.array([[1, 0, 0], [0, math.cos(math.pi), -math.sin(math.pi)], [0, math.sin(math.pi), math.cos(math.pi)]])
    A = np.random.default_rng(0).normal(size=(3, 3))
    assert ref.ned_to_flu_matrix(A) == pytest.approx(rot @ A @ rot.T, abs=1e-12)
    # a 6-DOF wrench and velocity convert alike, so the work tau . nu is frame independent
    tau, nu = np.arange(6.0), np.linspace(-1, 1, 6)
    assert ref.ned_to_flu_vector(tau) @ ref.ned_to_flu_vector(nu) == pytest.approx(tau @ nu)
    M = ref.published()["M"]
    assert ref.ned_to_flu_vector(nu) @ ref.ned_to_flu_matrix(M) @ ref.ned_to_flu_vector(nu) == pytest.approx(nu @ M @ nu)


def test_otter_xml_holds_the_converted_values(otter):
    v = ref.flu_model_values()
    assert otter.mass == pytest.approx(v["mass"])
    assert otter.com == pytest.approx(v["com"], abs=1e-6)
    assert otter.inertia_com == pytest.approx(v["inertia_com"], abs=1e-6)
    assert otter.added_mass == pytest.approx(v["added_mass"], rel=1e-6)
    assert otter.linear_damping == pytest.approx(v["linear_damping"], rel=1e-6)
    assert otter.geometry.planform == pytest.approx(tuple(v["planform"]), rel=1e-6)
    assert otter.geometry.keel_z == pytest.approx(v["keel_z"], rel=1e-6)
    assert otter.geometry.chine_height == pytest.approx(v["chine_height"], rel=1e-6)
    assert otter.geometry.section_exponent == pytest.approx(v["section_exponent"], rel=1e-6)
    assert otter.yaw_quadratic == pytest.approx(v["yaw_quadratic"], rel=1e-6)
    assert otter.max_forward == pytest.approx(v["max_forward"], rel=1e-6)
    assert otter.max_reverse == pytest.approx(v["max_reverse"], rel=1e-6)
    assert otter.max_forward == pytest.approx(120.0, rel=0.01) and otter.max_reverse == pytest.approx(67.0, rel=0.01)


def test_otter_mass_matrix_matches_published_after_conversion(otter):
    """Our 6x6 M (FLU) equals Fossen's full M (NED) converted, off-diagonal couplings included."""
    ours = system_mass_matrix(otter)
    assert ours == pytest.approx(ref.ned_to_flu_matrix(ref.published()["M"]), abs=1e-5)
    assert np.diag(ours) == pytest.approx(ref.PUBLISHED_M_DIAG, rel=3e-3)


def test_otter_simulated_body_carries_the_published_mass_matrix():
    """The MuJoCo body (with the folded added mass) plus the residual equals M: check via MuJoCo's own M."""
    import mujoco
    sim = VesselSim(VesselConfig(model="otter"), seed=0)
    d = mujoco.MjData(sim.model)
    mujoco.mj_forward(sim.model, d)
    full = np.zeros((6, 6))
    mujoco.mj_fullM(sim.model, d, full)     # at identity attitude, world axes = body axes
    full[1, 1] += sim.hull.added_mass[1] - sim.hull.added_mass[0]   # residual sway, applied by filter
    full[2, 2] += sim.hull.added_mass[2] - sim.hull.added_mass[0]   # residual heave
    assert full == pytest.approx(system_mass_matrix(sim.hull), abs=1e-6)


def test_otter_restoring_matches_published(otter):
    ours = restoring_matrix(otter)
    pub = ref.published()
    assert ours[2, 2] == pytest.approx(ref.PUBLISHED_G_DIAG[2], rel=1e-3)
    assert ours[3, 3] == pytest.approx(ref.PUBLISHED_G_DIAG[3], rel=0.01)
    # pitch about the centre of flotation (ours sits under the CG, Fossen's 0.2 m aft)
    x_f = otter.geometry.upright_properties(-otter.geometry.keel_z)["x_f"]
    assert ours[4, 4] - ours[2, 2] * x_f ** 2 == pytest.approx(pub["G_CF"][4, 4], rel=0.01)
    assert ours[4, 4] - ours[2, 2] * x_f ** 2 == pytest.approx(
        ref.PUBLISHED_G_DIAG[4] - ref.PUBLISHED_G_DIAG[2] * ref.LCF ** 2, rel=0.01)


def test_otter_damping_matches_published(otter):
    assert otter.linear_damping == pytest.approx(ref.PUBLISHED_D_DIAG, rel=3e-3)


def test_otter_top_speed_is_its_linear_surge_balance():
    """Fossen chose X_u so that full thrust gives U_max = 6 knots (no quadratic surge term)."""
    sim = VesselSim(VesselConfig(model="otter"), seed=0)
    sim.advance(1.0, 1.0, 30.0)
    air = 0.5 * 1.224 * sim.hull.wind["wind_frontal_area"] * sim.hull.wind["wind_cd_longitudinal"]
    u = sim.state.nu[0]
    assert 2 * sim.hull.max_forward == pytest.approx(sim.hull.linear_damping[0] * u + air * u * u, rel=3e-3)
    assert u == pytest.approx(ref.U_MAX, rel=0.02)
