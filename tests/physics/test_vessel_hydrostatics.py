"""Hydrostatics: the table against closed-form geometry and a finer brute-force integration,
and the simulator's floating, restoring and roll behaviour against the laws they follow."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from asvsim.physics.hydrostatics import build_table, immersed_moments
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim
from asvsim.physics.vessel_params import GRAVITY, design_draft, load_model, restoring_matrix, system_mass_matrix


@pytest.fixture(scope="module", params=["asv", "otter"])
def hull(request):
    return load_model(request.param)[1]


def test_table_matches_closed_form_upright_volume(hull):
    g = hull.geometry
    table = build_table(g)
    for h in np.linspace(g.chine_height + 0.01, g.height * 0.9, 5):
        z0 = -(g.keel_z + h)                       # origin height with the waterline h above the keel
        vol, sx, sy, sz = table.lookup(z0, 0.0, 0.0)
        exact = g.upright_properties(h)
        assert vol == pytest.approx(exact["volume"], rel=4e-3)
        assert sx / vol == pytest.approx(exact["x_b"], abs=5e-3)
        assert sy / vol == pytest.approx(0.0, abs=1e-9)
        assert sz / vol == pytest.approx(exact["z_b"], abs=3e-3)


def test_table_matches_finer_integration_at_large_tilts(hull):
    """Heel up to 80 degrees and pitch up to 40: the interpolated table agrees with a 3x finer element set."""
    g = hull.geometry
    table = build_table(g)
    fine = g.elements(n_x=60, n_y=12, n_z=36)
    full = fine[1].sum()
    rng = np.random.default_rng(1)
    for _ in range(25):
        roll, pitch = rng.uniform(-1.4, 1.4), rng.uniform(-0.7, 0.7)
        z0 = rng.uniform(-0.3, 0.3)
        ref = immersed_moments(*fine, np.array([z0]), roll, pitch)[0]
        got = np.array(table.lookup(z0, roll, pitch))
        scale = full * np.array([1.0, g.length / 2, 0.5, 0.3])
        assert np.all(np.abs(got - ref) < 0.02 * scale), (roll, pitch, z0, got, ref)


def test_floats_upright_at_design_draft():
    sim = VesselSim(VesselConfig(initial_yaw=0.7), seed=0)
    hull = sim.hull
    sim.advance(0.0, 0.0, 20.0)
    s = sim.state
    expected_z = -(hull.geometry.keel_z + design_draft(hull))   # origin at the water line
    assert s.position[2] == pytest.approx(expected_z, abs=1e-3)
    assert abs(s.rpy[0]) < 1e-6 and abs(s.rpy[1]) < 2e-3
    assert s.rpy[2] == pytest.approx(0.7, abs=1e-9)
    # buoyancy carries the weight: displaced volume times rho equals the mass
    vol = build_table(hull.geometry).lookup(s.position[2], s.rpy[0], s.rpy[1])[0]
    assert vol * hull.rho == pytest.approx(hull.mass, rel=1e-3)


def _hydrostatic_wrench(sim, z0, roll, pitch):
    """World-z force and body torque of buoyancy minus weight at the CO, by the sim's own table."""
    hull = sim.hull
    vol, sx, sy, sz = build_table(hull.geometry).lookup(z0, roll, pitch)
    up = np.array([-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll)])
    rg = hull.rho * GRAVITY
    torque = rg * np.cross([sx, sy, sz], up) - hull.mass * GRAVITY * np.cross(hull.com, up)
    return rg * vol - hull.mass * GRAVITY, torque


@pytest.mark.parametrize("model", ["asv", "otter"])
def test_restoring_stiffness_matches_closed_form(model):
    """Finite differences of the simulated hydrostatic wrench give the closed-form G33, G44, G55."""
    sim = VesselSim(VesselConfig(model=model), seed=0)
    G = restoring_matrix(sim.hull)
    z0 = float(sim.data.qpos[2])
    h = 1e-2
    g33 = -(_hydrostatic_wrench(sim, z0 + h, 0, 0)[0] - _hydrostatic_wrench(sim, z0 - h, 0, 0)[0]) / (2 * h)
    a = math.radians(2.0)
    g44 = -(_hydrostatic_wrench(sim, z0, a, 0)[1][0] - _hydrostatic_wrench(sim, z0, -a, 0)[1][0]) / (2 * a)
    g55 = -(_hydrostatic_wrench(sim, z0, 0, a)[1][1] - _hydrostatic_wrench(sim, z0, 0, -a)[1][1]) / (2 * a)
    assert g33 == pytest.approx(G[2, 2], rel=0.01)
    assert g44 == pytest.approx(G[3, 3], rel=0.03)
    # pitch about the origin also heaves the hull when x_f != 0; compare at constant z0 like G55
    assert g55 == pytest.approx(G[4, 4], rel=0.03)


def _roll_period_prediction(hull):
    """Damped roll period of the linear 6-DOF model M x'' + D x' + G x = 0 (restoring + inertia)."""
    M = system_mass_matrix(hull)
    G = restoring_matrix(hull)
    D = np.diag(hull.linear_damping)
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-np.linalg.solve(M, G), -np.linalg.solve(M, D)]])
    vals, vecs = scipy.linalg.eig(A)
    # the mode whose roll component dominates its positions
    roll_share = np.abs(vecs[3, :]) / (np.linalg.norm(vecs[:6, :], axis=0) + 1e-30)
    osc = np.abs(vals.imag) > 1e-6
    k = np.argmax(np.where(osc, roll_share, -1))
    return 2 * math.pi / abs(vals[k].imag)


@pytest.mark.parametrize("model", ["asv", "otter"])
def test_heeled_boat_rolls_back_with_predicted_period(model):
    sim = VesselSim(VesselConfig(model=model), seed=0)
    heel = math.radians(5.0)
    sim.data.qpos[3:7] = (math.cos(heel / 2), math.sin(heel / 2), 0.0, 0.0)
    t, roll = [], []
    for _ in range(400):
        sim.step(0.0, 0.0)
        t.append(sim.time)
        roll.append(sim.state.rpy[0])
    roll = np.array(roll)
    t = np.array(t)
    # upward zero crossings, linearly interpolated
    idx = np.nonzero((roll[:-1] < 0) & (roll[1:] >= 0))[0]
    crossings = t[idx] - roll[idx] * (t[idx + 1] - t[idx]) / (roll[idx + 1] - roll[idx])
    assert len(crossings) >= 2
    measured = float(np.mean(np.diff(crossings[:3])))
    assert measured == pytest.approx(_roll_period_prediction(sim.hull), rel=0.10)
    assert abs(roll[-50:]).max() < 0.2 * heel           # and it rolls back (damped)


def test_large_heel_rights_itself():
    sim = VesselSim(VesselConfig(), seed=0)
    heel = math.radians(60.0)
    sim.data.qpos[3:7] = (math.cos(heel / 2), math.sin(heel / 2), 0.0, 0.0)
    sim.advance(0.0, 0.0, 15.0)
    assert abs(sim.state.rpy[0]) < math.radians(1.0)
    assert abs(sim.state.rpy[1]) < math.radians(1.0)


def _clip_polygon_below_water(poly, level):
    """Sutherland-Hodgman: the part of a convex polygon (list of (y, z)) with z <= level."""
    out = []
    for i, (p, q) in enumerate(zip(poly, poly[1:] + poly[:1])):
        pin, qin = p[1] <= level, q[1] <= level
        if pin:
            out.append(p)
        if pin != qin:
            t = (level - p[1]) / (q[1] - p[1])
            out.append((p[0] + t * (q[0] - p[0]), level))
    return out


def _polygon_area_centroid(poly):
    a = cy = cz = 0.0
    for (y0, z0), (y1, z1) in zip(poly, poly[1:] + poly[:1]):
        c = y0 * z1 - y1 * z0
        a += c
        cy += (y0 + y1) * c
        cz += (z0 + z1) * c
    a *= 0.5
    return (a, cy / (6 * a), cz / (6 * a)) if abs(a) > 1e-15 else (0.0, 0.0, 0.0)


def test_box_catamaran_at_large_heel_matches_exact_section_clipping():
    """For box pontoons heeled about x, the immersed volume and its centroid follow from clipping
    each rectangular section by the water line exactly: an independent check of the table."""
    from asvsim.physics.hydrostatics import PontoonGeometry
    geom = PontoonGeometry(length=2.0, x_center=0.0, beam=0.3, y_centers=(0.35, -0.35), keel_z=-0.12,
                           height=0.4, chine_height=1e-6, section_exponent=0.0, planform=(1.0,))
    table = build_table(geom)

    def exact(z0, roll):
        c, s = math.cos(roll), math.sin(roll)
        vol = sy = sz = 0.0
        for y0 in geom.y_centers:
            corners = [(y0 - 0.15, -0.12), (y0 + 0.15, -0.12), (y0 + 0.15, 0.28), (y0 - 0.15, 0.28)]
            # world (y, z) of a body point heeled by roll: (y c - z s, z0 + y s + z c)
            world = [(y * c - z * s, z0 + y * s + z * c) for y, z in corners]
            a, cy_w, cz_w = _polygon_area_centroid(_clip_polygon_below_water(world, 0.0))
            yb, zb = cy_w * c + (cz_w - z0) * s, -cy_w * s + (cz_w - z0) * c     # back to body axes
            vol += a * geom.length
            sy += a * geom.length * yb
            sz += a * geom.length * zb
        return vol, sy, sz

    full = 2 * 0.3 * 0.4 * 2.0
    for roll_deg in (5, 15, 30, 45, 60, -75, 85):
        roll = math.radians(roll_deg)
        # float it at a fixed displacement (a third of the hull) by bisection on the exact volume
        lo, hi = -1.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if exact(mid, roll)[0] < full / 3 else (mid, hi)
        z0 = 0.5 * (lo + hi)
        vol, sy, sz = exact(z0, roll)
        got = table.lookup(z0, roll, 0.0)
        assert got[0] == pytest.approx(vol, abs=0.005 * full), roll_deg
        assert got[2] == pytest.approx(sy, abs=0.005 * full * 0.5), roll_deg
        assert got[3] == pytest.approx(sz, abs=0.005 * full * 0.3), roll_deg
        # the righting lever (body y of the buoyancy centre) grows with heel toward the low side
        assert got[2] / got[0] * math.copysign(1, roll_deg) < 0
