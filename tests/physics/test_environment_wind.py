"""Wind: OU gust statistics, Blendermann loads, and what the wind does to the boat."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asvsim.physics.config import WindConfig
from asvsim.physics.environment import Wind
from asvsim.physics.hydrodynamics import wind_constants, wind_loads
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import AIR_DENSITY, VesselSim


def test_gust_is_ornstein_uhlenbeck_with_configured_std_and_correlation():
    cfg = WindConfig(mean_speed=20.0, gust_std=2.0, gust_time_constant_s=3.0, update_period_s=0.5)
    wind = Wind(cfg, seed=11)
    h = cfg.update_period_s
    speeds = np.array([math.hypot(*wind.advance_to(k * h)) for k in range(1, 40001)])
    gust = speeds - cfg.mean_speed
    assert gust.mean() == pytest.approx(0.0, abs=0.1)
    assert gust.std() == pytest.approx(2.0, rel=0.05)
    lag = 6                                  # 3 s = one time constant
    rho = np.corrcoef(gust[:-lag], gust[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-lag * h / cfg.gust_time_constant_s), abs=0.03)


def test_gust_statistics_do_not_depend_on_the_update_period():
    stds = []
    for h in (0.1, 1.0):
        wind = Wind(WindConfig(mean_speed=20.0, gust_std=1.0, gust_time_constant_s=2.0), seed=5)
        stds.append(np.std([math.hypot(*wind.advance_to(k * h)) for k in range(1, 20001)]))
    assert stds[0] == pytest.approx(1.0, rel=0.06) and stds[1] == pytest.approx(1.0, rel=0.06)


def test_wind_direction_is_the_direction_it_blows_toward():
    wx, wy = Wind(WindConfig(mean_speed=4.0, toward_deg=90.0), seed=0).velocity()
    assert wx == pytest.approx(0.0, abs=1e-12) and wy == pytest.approx(4.0)


YAWS = [0.0, 1.0, -2.0]     # initial headings [rad]: a body/world mix-up shows at any but 0 and pi


def _blendermann(gamma, speed, hull):
    """Independent evaluation of Blendermann's formulas from the angle of attack gamma (from the bow).

    Returns body (FLU) surge force X [N], sway force Y [N] and the centre of effort's body x [m]
    (the yaw moment is x_e Y).
    """
    w = hull.wind
    q = 0.5 * AIR_DENSITY * speed ** 2
    cdl = w["wind_cd_longitudinal"] * w["wind_frontal_area"] / w["wind_lateral_area"]
    den = 1 - 0.5 * w["wind_cross_force"] * (1 - cdl / w["wind_cd_transverse"]) * math.sin(2 * gamma) ** 2
    cx = -w["wind_cd_longitudinal"] * math.cos(gamma) / den
    cy = -w["wind_cd_transverse"] * math.sin(gamma) / den      # FLU: wind from port pushes to -y
    x_e = w["wind_lateral_centroid_x"] - 0.18 * (abs(gamma) - math.pi / 2) * hull.geometry.length
    return q * w["wind_frontal_area"] * cx, q * w["wind_lateral_area"] * cy, x_e


def _from_bow(toward_deg, yaw):
    """Angle [rad] from the bow (CCW) of the direction the wind comes from, by angle arithmetic."""
    d = math.radians(toward_deg) + math.pi - yaw
    return math.atan2(math.sin(d), math.cos(d))


@pytest.mark.parametrize("gamma_deg", [0, 30, 90, 135, 180, -45, -120])
def test_wind_loads_match_blendermann(gamma_deg):
    sim = VesselSim(VesselConfig(), seed=0)
    k = wind_constants(sim.hull.wind, sim.hull.geometry.length, AIR_DENSITY)
    gamma, speed = math.radians(gamma_deg), 7.0
    # relative air *moving toward* -direction of where it comes from
    au, av = -speed * math.cos(gamma), -speed * math.sin(gamma)
    got = wind_loads(au, av, *k)
    x, y, x_e = _blendermann(gamma, speed, sim.hull)
    assert got == pytest.approx((x, y, x_e * y), abs=1e-9)


@pytest.mark.parametrize("yaw", YAWS)
def test_wind_pushes_the_boat_downwind(yaw):
    toward = math.radians(60.0)
    sim = VesselSim(VesselConfig(initial_yaw=yaw, wind=WindConfig(mean_speed=8.0, toward_deg=60.0)), seed=0)
    sim.advance(0.0, 0.0, 60.0)
    p = sim.state.position[:2]
    assert p @ np.array([math.cos(toward), math.sin(toward)]) > 5.0        # moved downwind
    v = sim.state.velocity_world[:2]
    downwind = v @ np.array([math.cos(toward), math.sin(toward)])
    crosswind = v @ np.array([-math.sin(toward), math.cos(toward)])
    assert downwind > 0.05 and abs(crosswind) < downwind


@pytest.mark.parametrize("yaw", YAWS)
@pytest.mark.parametrize("toward_deg", [135.0, -60.0])
def test_wind_load_is_placed_in_the_world_by_the_heading(toward_deg, yaw):
    """First step at rest, wind minus calm (same state): qfrc_applied's world force at the origin [N]
    and body torque [N m] equal Blendermann's load for the wind's angle from the bow, built in the
    world frame from the heading's unit vectors: F = X e_fwd + Y e_left, moment r_CE x F with
    r_CE = x_e e_fwd + z_w e_up (the boat starts upright, so the body axes are e_fwd, e_left, e_up)."""
    speed = 8.0
    calm = VesselSim(VesselConfig(initial_yaw=yaw), seed=0)
    wind = WindConfig(mean_speed=speed, toward_deg=toward_deg)
    windy = VesselSim(VesselConfig(initial_yaw=yaw, wind=wind), seed=0)
    calm.step(0.0, 0.0)
    windy.step(0.0, 0.0)
    load = windy.data.qfrc_applied - calm.data.qfrc_applied
    x, y, x_e = _blendermann(_from_bow(toward_deg, yaw), speed, windy.hull)
    fwd = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    left = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    force_world = x * fwd + y * left
    moment_world = np.cross(x_e * fwd + windy.hull.wind["wind_height"] * up, force_world)
    assert load[0:3] == pytest.approx(force_world, abs=1e-9)
    k, m, n = load[3:6]                      # body-frame torque
    assert k * fwd + m * left + n * up == pytest.approx(moment_world, abs=1e-9)


@pytest.mark.parametrize("yaw", YAWS)
@pytest.mark.parametrize("toward_deg", [135.0, -135.0, 45.0])
def test_wind_turns_the_boat_as_its_yaw_coefficient_says(toward_deg, yaw):
    """At rest, the first step's yaw acceleration is N_wind / M66 (yaw decouples: CG on the centreline
    midships), with N from Blendermann's centre of effort; the boat then turns that way."""
    speed = 8.0
    wind = WindConfig(mean_speed=speed, toward_deg=toward_deg)
    sim = VesselSim(VesselConfig(initial_yaw=yaw, wind=wind), seed=0)
    _, y, x_e = _blendermann(_from_bow(toward_deg, yaw), speed, sim.hull)
    n_expected = x_e * y
    m66 = sim.params.M[2, 2]
    sim.step(0.0, 0.0)
    assert sim.state.nu[5] == pytest.approx(n_expected / m66 * sim.dt, rel=1e-6)
    sim.advance(0.0, 0.0, 2.0)
    assert np.sign(sim.state.nu[5]) == np.sign(n_expected)
