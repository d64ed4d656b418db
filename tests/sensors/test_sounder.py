"""Depth sounder: the shallowest return inside the tilted cone, range limit, errors, dropouts.

References are closed-form: over a plane bottom the shortest slant range inside a cone of
half-angle b whose axis makes the angle a with the plane's normal is h / cos(max(0, a - b)),
h being the transducer's perpendicular distance to the plane.
"""

import math

import numpy as np
import pytest

from asvsim.world.bathymetry import Bathymetry
from asvsim.core.frames import rotation_zyx
from asvsim.core.rng import stream
from asvsim.sensors.config import SounderConfig
from asvsim.sensors.sounder import DepthSounder

EXACT = dict(noise_m=0.0, resolution_m=0.0, dropout_probability=0.0, aeration_dropout_per_m_s=0.0,
             sound_speed_water_m_s=1500.0, sound_speed_assumed_m_s=1500.0)
GRID = np.linspace(-60.0, 60.0, 241)  # 0.5 m cells


def plane(depth0: float, gx: float, gy: float) -> Bathymetry:
    X, Y = np.meshgrid(GRID, GRID)
    return Bathymetry(GRID, GRID, depth0 + gx * X + gy * Y)


def plane_range(transducer, R, depth0, gx, gy, half_angle):
    """Closed-form shortest in-cone slant range to the bottom z = -(depth0 + gx x + gy y)."""
    p = np.asarray(transducer, float)
    normal = np.array([gx, gy, 1.0]) / math.sqrt(gx * gx + gy * gy + 1.0)  # points up, into the water
    h = (p[2] + depth0 + gx * p[0] + gy * p[1]) / math.sqrt(gx * gx + gy * gy + 1.0)
    axis = R @ np.array([0.0, 0.0, -1.0])
    a = math.acos(np.clip(-axis @ normal, -1.0, 1.0))
    return h / math.cos(max(0.0, a - half_angle))


@pytest.mark.parametrize("gx,gy,roll,pitch", [
    (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, math.radians(10), 0.0), (0.3, 0.0, 0.0, 0.0),
    (0.3, -0.2, math.radians(5), math.radians(-3)), (0.05, 0.0, 0.0, math.radians(-1)),
    (-0.6, 0.1, math.radians(-8), math.radians(4)),
])
def test_plane_bottom_shortest_range_matches_closed_form(gx, gy, roll, pitch):
    sounder = DepthSounder(SounderConfig(**EXACT), stream(0, "sensors.sounder"))
    bathy = plane(12.0, gx, gy)
    R = rotation_zyx(roll, pitch, 0.7)
    p = (1.0, -2.0, -0.25)
    expected = plane_range(p, R, 12.0, gx, gy, math.radians(3.5))
    assert sounder.shallowest_range(p, R, bathy) == pytest.approx(expected, abs=5e-3)


def step(x_edge: float, shallow: float, deep: float) -> Bathymetry:
    """Shallow for x > x_edge, deep elsewhere (a 0.05 m ramp on a fine grid)."""
    x = np.linspace(-5.0, 5.0, 2001)
    D = np.where(x[None, :] > x_edge, shallow, deep) * np.ones((x.size, 1))
    return Bathymetry(x, x, D)


def test_step_inside_the_cone_returns_its_shallow_side():
    sounder = DepthSounder(SounderConfig(**EXACT, march_step_m=0.1), stream(0, "sensors.sounder"))
    # 10 m deep under the boat, 6 m beyond x = 0.3: the footprint at 6 m is 0.37 m in radius,
    # so the shallow shelf is inside the cone at its range.
    r = sounder.shallowest_range((0.0, 0.0, 0.0), np.eye(3), step(0.3, 6.0, 10.0))
    half = math.radians(3.5)
    # The first return from the shelf is where the cone meets it: between 6 m and 6 / cos(half).
    assert 6.0 - 1e-6 <= r <= 6.0 / math.cos(half) + 0.01
    # A shelf beyond the footprint (0.61 m at 10 m) is not seen: the deep bottom returns.
    r_out = sounder.shallowest_range((0.0, 0.0, 0.0), np.eye(3), step(0.8, 6.0, 10.0))
    assert r_out == pytest.approx(10.0, abs=0.02)
    # A cliff face inside the footprint returns where the cone's edge meets it.
    r_wall = sounder.shallowest_range((0.0, 0.0, 0.0), np.eye(3), step(0.5, 6.0, 10.0))
    assert r_wall == pytest.approx(0.5 / math.sin(half), abs=0.1)
    # Tilting the beam towards the shelf brings it into the cone.
    R = rotation_zyx(0.0, math.radians(-8.0), 0.0)  # nose up: the beam looks forward (+x)
    r_tilt = sounder.shallowest_range((0.0, 0.0, 0.0), R, step(0.8, 6.0, 10.0))
    assert r_tilt < 6.5


def test_nothing_beyond_range_and_no_bottom_over_land():
    cfg = SounderConfig(**EXACT)
    sounder = DepthSounder(cfg, stream(0, "sensors.sounder"))
    deep = sounder.ping(0.0, (0.0, 0.0, -0.2), np.eye(3), 0.0, plane(150.0, 0.0, 0.0))
    assert math.isnan(deep.depth_measured) and deep.status == "out_of_range"
    near_limit = sounder.ping(0.0, (0.0, 0.0, -0.2), np.eye(3), 0.0, plane(99.0, 0.0, 0.0))
    assert near_limit.depth_measured == pytest.approx(99.0, abs=1e-3)
    X, Y = np.meshgrid(GRID, GRID)
    land = Bathymetry(GRID, GRID, np.where(X < 10.0, np.nan, 5.0))
    dry = sounder.ping(0.0, (0.0, 0.0, -0.2), np.eye(3), 0.0, land)
    assert math.isnan(dry.depth_measured) and dry.status == "no_bottom"


def test_depth_is_below_the_surface_scaled_quantised_and_noisy():
    cfg = SounderConfig(noise_m=0.05, resolution_m=0.1, dropout_probability=0.0,
                        aeration_dropout_per_m_s=0.0, sound_speed_water_m_s=1450.0,
                        sound_speed_assumed_m_s=1500.0)
    sounder = DepthSounder(cfg, stream(1, "sensors.sounder"))
    bathy = plane(15.0, 0.0, 0.0)
    draft = 0.3
    pings = np.array([sounder.ping(t, (0.0, 0.0, -draft), np.eye(3), 1.0, bathy).depth_measured for t in range(2000)])
    assert np.allclose(pings / 0.1, np.round(pings / 0.1), atol=1e-9)
    expected = (15.0 - draft) * 1500.0 / 1450.0 + draft
    assert pings.mean() == pytest.approx(expected, abs=0.01)
    # Noise of 0.05 m plus uniform quantisation (0.1^2 / 12).
    assert pings.std() == pytest.approx(math.sqrt(0.05 ** 2 + 0.1 ** 2 / 12), rel=0.1)
    fixed = DepthSounder(SounderConfig(**{**EXACT, "draft_offset_m": 0.5}), stream(1, "sensors.sounder"))
    assert fixed.ping(0.0, (0.0, 0.0, -draft), np.eye(3), 0.0, bathy).depth_measured == pytest.approx(15.0 - draft + 0.5)


def test_dropouts_at_their_rate_and_more_with_aeration():
    cfg = SounderConfig(dropout_probability=0.05, aeration_speed_m_s=2.0, aeration_dropout_per_m_s=0.3)
    sounder = DepthSounder(cfg, stream(2, "sensors.sounder"))
    bathy = plane(8.0, 0.0, 0.0)

    def share(speed):
        pings = [sounder.ping(t, (0.0, 0.0, -0.2), np.eye(3), speed, bathy) for t in range(3000)]
        drops = [p for p in pings if p.status == "dropout"]
        assert all(math.isnan(p.depth_measured) for p in drops)
        return len(drops) / len(pings)

    assert share(1.5) == pytest.approx(0.05, abs=0.015)
    assert share(3.0) == pytest.approx(0.35, abs=0.035)


def test_a_ping_carries_the_true_and_estimated_transducer_and_the_depth_under_it():
    # A sloping plane: the depth under (3, -2) is 10 + 0.1 * 3 = 10.3 m; the estimate is where
    # the navigation puts the transducer, recorded as given, never looked up in the bathymetry.
    sounder = DepthSounder(SounderConfig(**EXACT), stream(0, "sensors.sounder"))
    bathy = plane(10.0, 0.1, 0.0)
    p = sounder.ping(7.0, (3.0, -2.0, -0.2), np.eye(3), 0.0, bathy, estimated_xy=(3.4, -1.5))
    assert (p.time, p.x_true, p.y_true, p.x_est, p.y_est) == (7.0, 3.0, -2.0, 3.4, -1.5)
    assert p.depth_true == pytest.approx(10.3, abs=1e-12)
    assert p.status == "ok"
    # Flat-bottom closed form of the slant range (tilted plane: the cone's edge ray returns first).
    expected = plane_range((3.0, -2.0, -0.2), np.eye(3), 10.0, 0.1, 0.0, math.radians(3.5)) + 0.2
    assert p.depth_measured == pytest.approx(expected, abs=5e-3)
    ideal = sounder.ping(8.0, (3.0, -2.0, -0.2), np.eye(3), 0.0, bathy)
    assert (ideal.x_est, ideal.y_est) == (3.0, -2.0)            # no estimate given: ideal navigation
    with pytest.raises(AttributeError):
        p.depth_measured = 0.0                                  # frozen: passed on unchanged
    X, _ = np.meshgrid(GRID, GRID)
    land = Bathymetry(GRID, GRID, np.where(X < 10.0, np.nan, 5.0))
    dry = sounder.ping(9.0, (0.0, 0.0, -0.2), np.eye(3), 0.0, land, estimated_xy=(1.0, 1.0))
    assert math.isnan(dry.depth_measured) and math.isnan(dry.depth_true) and dry.status == "no_bottom"
