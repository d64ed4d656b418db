"""Current: field laws (uniform, divergence-free gyre, gridded, modulated) and drift of the boat."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asvsim.errors import ConfigError
from asvsim.physics.config import CurrentConfig
from asvsim.physics.environment import Current
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim


def test_uniform_current_direction_and_speed():
    c = Current(CurrentConfig(speed=0.4, toward_deg=30.0))
    for x, y, t in ((0, 0, 0), (100, -50, 300)):
        assert c.velocity(x, y, t) == pytest.approx((0.4 * math.cos(math.radians(30)), 0.2))


def test_gyre_is_divergence_free_and_peaks_at_its_radius():
    cfg = CurrentConfig(gyre_speed=0.3, gyre_center=(10.0, -5.0), gyre_radius=20.0)
    c = Current(cfg)
    h = 1e-3
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-60, 60, size=(10, 2)):
        div = ((c.velocity(x + h, y, 0)[0] - c.velocity(x - h, y, 0)[0])
               + (c.velocity(x, y + h, 0)[1] - c.velocity(x, y - h, 0)[1])) / (2 * h)
        assert abs(div) < 1e-8
    radii = np.linspace(1, 60, 600)
    speeds = [math.hypot(*c.velocity(10.0 + r, -5.0, 0)) for r in radii]
    assert radii[int(np.argmax(speeds))] == pytest.approx(20.0, abs=0.2)
    assert max(speeds) == pytest.approx(0.3, rel=1e-4)
    assert c.velocity(30.0, -5.0, 0)[1] > 0        # positive gyre speed turns counter-clockwise


def test_grid_current_is_bilinear_and_clamped(tmp_path):
    x, y = np.linspace(0, 40, 5), np.linspace(-10, 20, 4)
    X, Y = np.meshgrid(x, y)
    u, v = 0.01 * X - 0.02 * Y + 0.1, 0.005 * X * 0 + 0.03 * Y
    path = tmp_path / "cur.npz"
    np.savez(path, x=x, y=y, u=u, v=v)
    c = Current(CurrentConfig(grid_file=str(path)))
    assert c.velocity(13.0, 7.5, 0) == pytest.approx((0.13 - 0.15 + 0.1, 0.225))   # linear field: exact
    assert c.velocity(100.0, 7.5, 0) == pytest.approx(c.velocity(40.0, 7.5, 0))      # edge value outside


def test_grid_current_errors_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match="current.grid_file.*not found"):
        Current(CurrentConfig(grid_file=str(tmp_path / "missing.npz")))
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.arange(3.0), y=np.arange(2.0), u=np.zeros((3, 3)), v=np.zeros((2, 3)))
    with pytest.raises(ConfigError, match="u must have shape"):
        Current(CurrentConfig(grid_file=str(bad)))
    lacking = tmp_path / "lacking.npz"
    np.savez(lacking, x=np.arange(3.0), y=np.arange(2.0), v=np.zeros((2, 3)))
    with pytest.raises(ConfigError, match=r"^vessel\.current\.grid_file: .*lacking\.npz: missing array 'u' "
                                          r"\(need x, y, u, v; have v, x, y\)$"):
        Current(CurrentConfig(grid_file=str(lacking)))
    junk = tmp_path / "junk.npz"
    junk.write_text("not an archive")
    with pytest.raises(ConfigError, match=r"grid_file: .*junk\.npz: not a readable \.npz"):
        Current(CurrentConfig(grid_file=str(junk)))


def test_slow_time_variation():
    c = Current(CurrentConfig(speed=0.5, variation_amplitude=0.4, variation_period_s=400.0))
    assert c.velocity(0, 0, 100.0)[0] == pytest.approx(0.5 * 1.4)
    assert c.velocity(0, 0, 300.0)[0] == pytest.approx(0.5 * 0.6)


@pytest.mark.parametrize("model", ["asv", "otter"])
def test_drifting_boat_moves_with_the_current(model):
    cfg = VesselConfig(model=model, current=CurrentConfig(speed=0.5, toward_deg=-60.0), initial_yaw=0.4)
    sim = VesselSim(cfg, seed=0)
    sim.advance(0.0, 0.0, 90.0)
    current = sim.current_velocity_world()
    ground = sim.state.velocity_world[:2]
    assert np.linalg.norm(ground - current) < 0.02 * np.linalg.norm(current)


def test_drifting_boat_follows_a_slowly_varying_current():
    cfg = VesselConfig(current=CurrentConfig(speed=0.4, toward_deg=90.0, variation_amplitude=0.5,
                                             variation_period_s=300.0))
    sim = VesselSim(cfg, seed=0)
    sim.advance(0.0, 0.0, 60.0)
    for _ in range(4):
        sim.advance(0.0, 0.0, 30.0)
        current = sim.current_velocity_world()
        assert np.linalg.norm(sim.state.velocity_world[:2] - current) < 0.02 * np.linalg.norm(current)


def test_current_moves_a_thrusting_boat_relative_to_ground():
    """Surge through the water is the calm-water speed; over ground the current adds to it."""
    calm = VesselSim(VesselConfig(), seed=0)
    calm.advance(0.8, 0.8, 40.0)
    push = VesselSim(VesselConfig(current=CurrentConfig(speed=0.3, toward_deg=0.0)), seed=0)
    push.advance(0.8, 0.8, 40.0)
    assert push.state.velocity_world[0] == pytest.approx(calm.state.velocity_world[0] + 0.3, rel=2e-3)


def test_drifting_boat_follows_a_spatially_varying_gyre():
    """Around a gyre the boat's ground velocity tracks the local current where it is."""
    cfg = VesselConfig(initial_xy=(30.0, 0.0),
                       current=CurrentConfig(gyre_speed=0.3, gyre_center=(0.0, 0.0), gyre_radius=30.0))
    sim = VesselSim(cfg, seed=0)
    sim.advance(0.0, 0.0, 60.0)
    x, y = sim.state.position[:2]
    assert math.hypot(x, y) == pytest.approx(30.0, rel=0.05)        # carried round, about on its circle
    for _ in range(3):
        sim.advance(0.0, 0.0, 20.0)
        local = np.array(Current(cfg.current).velocity(*sim.state.position[:2], sim.time))
        assert np.linalg.norm(sim.state.velocity_world[:2] - local) < 0.03 * np.linalg.norm(local)
