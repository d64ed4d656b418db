"""The geofence: reachable water only, and routes that go around land."""

import numpy as np
import pytest

from asvsim.world.bathymetry import Bathymetry
from asvsim.world.geofence import Geofence


def _c_lake():
    """A U-shaped lake: two arms (x < -10 and x > 10) joined in the south, a peninsula between,
    and a separate pond in the north-east corner."""
    x = np.arange(-60.0, 60.01, 1.0)
    y = np.arange(-60.0, 60.01, 1.0)
    gx, gy = np.meshgrid(x, y)
    depth = np.full(gx.shape, 5.0)
    depth[(np.abs(gx) < 10) & (gy > -30)] = np.nan          # the peninsula
    depth[(np.abs(gx) > 50) | (np.abs(gy) > 50)] = np.nan   # shore all round
    depth[(gx > 40) & (gy > 40)] = np.nan
    depth[(gx > 44) & (gx < 49) & (gy > 44) & (gy < 49)] = 3.0   # the pond
    return Bathymetry(x, y, depth, name="c-lake")


def _length(start, poly):
    pts = np.vstack([start, poly])
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


def test_blocked_leg_is_routed_around_the_peninsula():
    b = _c_lake()
    fence = Geofence(b, (-30.0, 20.0))
    start, goal = np.array([-30.0, 20.0]), np.array([30.0, 20.0])
    assert not fence.clear(start, goal)
    route = fence.route(start, [goal])
    np.testing.assert_array_equal(route[-1], goal)
    pts = np.vstack([start, route])
    for a, c in zip(pts[:-1], pts[1:]):
        assert fence.clear(a, c)
    # It must go south of the peninsula's tip (y = -30), and not absurdly far.
    assert pts[:, 1].min() < -30
    direct_around = np.hypot(20, 50) * 2 + 0      # start -> tip corner -> goal, roughly
    assert _length(start, route) < 1.3 * direct_around + 10


def test_clear_legs_are_kept_as_they_are():
    fence = Geofence(_c_lake(), (-30.0, 20.0))
    wps = np.array([[-30.0, -40.0], [30.0, -40.0]])
    np.testing.assert_array_equal(fence.route((-30.0, 20.0), wps), wps)


def test_disconnected_pond_is_not_reachable():
    b = _c_lake()
    fence = Geofence(b, (-30.0, 20.0))
    assert bool(b.in_water(46.5, 46.5))
    assert not bool(fence.contains(46.5, 46.5))
    assert bool(fence.contains(-30.0, 20.0))
    assert not bool(fence.contains(0.0, 20.0))                 # land
    # Seen from the pond, the lake is the unreachable part.
    pond = Geofence(b, (46.5, 46.5))
    assert bool(pond.contains(46.5, 46.5)) and not bool(pond.contains(-30.0, 20.0))


def test_unreachable_goal_raises():
    fence = Geofence(_c_lake(), (-30.0, 20.0))
    with pytest.raises(ValueError, match="not water reachable"):
        fence.route((-30.0, 20.0), [[30.0, 20.0], [46.5, 46.5]])
