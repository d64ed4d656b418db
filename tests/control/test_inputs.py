"""ControllerConfig from TOML, and bad input to the controller: clear errors or documented safe behaviour."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from asvsim.world.bathymetry import Bathymetry
from asvsim.errors import ConfigError
from asvsim.core.config import dumps_toml, load_toml, to_mapping
from asvsim.control.waypoint import WaypointController
from asvsim.control.config import ControllerConfig, HeadingGains, LosGains
from asvsim.control.model import ManeuveringModel
import asvsim.mission.config  # noqa: F401  (registers TrialConfig: the keys asserted are its paths)

MODEL = ManeuveringModel(m11=60.0, m22=110.0, m66=30.0, d11=19.0, d22=60.0, d66=12.0,
                         d11q=5.0, d22q=40.0, d66q=8.0, lever=0.3, max_forward=40.0, max_reverse=25.0)


def _estimate(x=0.0, y=0.0, yaw=0.0, u=0.0, r=0.0):
    c, s = math.cos(yaw), math.sin(yaw)
    return SimpleNamespace(time=0.0, position=np.array([x, y]), yaw=yaw,
                           velocity_world=np.array([c * u, s * u]), nu=np.array([u, 0.0, r]))


def test_config_round_trips_through_toml(tmp_path):
    cfg = ControllerConfig(guidance="pursuit", speed=1.2, heading=HeadingGains(omega_n=0.8),
                           los=LosGains(lookahead=12.0, crab_compensation=False))
    path = tmp_path / "gains.toml"
    path.write_text(dumps_toml(to_mapping(cfg)))
    assert load_toml(ControllerConfig, path) == cfg


@pytest.mark.parametrize("text,key", [
    ("[heading]\nomega_n = -1.0\n", "heading.omega_n"),
    ("[heading]\nomega_n = nan\n", "heading.omega_n"),
    ("[los]\nlookahead = 0\n", "los.lookahead"),
    ("guidance = \"zigzag\"\n", "guidance"),
    ("[park]\nspeed_gian = 1.0\n", "park.speed_gian"),
    ("hit_radius = -3\n", "hit_radius"),
    ("[park]\naim_radius = 2.0\nreaim_radius = 1.5\n", "park.reaim_radius"),
])
def test_bad_gains_in_toml_name_the_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_toml(ControllerConfig, path)


def test_bad_gains_in_python_name_the_key():
    with pytest.raises(ConfigError, match=r"heading\.zeta"):
        HeadingGains(zeta=float("nan"))
    with pytest.raises(ConfigError, match="speed"):
        ControllerConfig(speed=-1.5)


def test_bad_waypoints_are_refused_clearly():
    ctl = WaypointController(ControllerConfig(), MODEL, geofence=np.array([[0, 0], [100, 0], [100, 100], [0, 100]]))
    with pytest.raises(ValueError, match="empty"):
        ctl.set_waypoints(np.zeros((0, 2)))
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        ctl.set_waypoints(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="waypoint 1 is not finite"):
        ctl.set_waypoints([[1.0, 1.0], [np.nan, 2.0]])
    with pytest.raises(ValueError, match=r"waypoint 2 at \(150.00, 10.00\) m is outside the geofence"):
        ctl.set_waypoints([[10.0, 10.0], [20.0, 10.0], [150.0, 10.0]])
    with pytest.raises(ValueError, match="hit_radius"):
        ctl.set_waypoints([[10.0, 10.0]], hit_radius=-1.0)
    with pytest.raises(ValueError, match="park"):
        ctl.park([1.0])
    # Nothing above changed the controller: it still has no waypoints.
    assert len(ctl.waypoints) == 0 and not ctl.finished


def test_bathymetry_is_a_geofence():
    x = np.linspace(0, 100, 11)
    depth = np.ones((11, 11)) * 5.0
    depth[:, 7:] = np.nan  # land east of x = 70 m
    bathy = Bathymetry(x, x, depth)
    ctl = WaypointController(ControllerConfig(), MODEL, geofence=bathy.in_water)
    ctl.set_waypoints([[10.0, 10.0], [50.0, 50.0]])
    with pytest.raises(ValueError, match="waypoint 0 at \\(80.00"):
        ctl.set_waypoints([[80.0, 10.0]])


def test_without_waypoints_the_controller_holds_position():
    """Documented safe behaviour: no waypoints -> park where the boat is."""
    ctl = WaypointController(ControllerConfig(), MODEL)
    left, right = ctl.command(_estimate(5.0, 5.0), 0.0)
    assert ctl.parking and ctl.park_target == (5.0, 5.0)
    assert abs(left) < 1e-9 and abs(right) < 1e-9  # at the point, at rest: nothing to do
    # Pushed 4 m west of the point (bow east, towards it): drive ahead.
    left, right = ctl.command(_estimate(1.0, 5.0), 0.1)
    assert left > 0 and right > 0


def test_non_finite_estimate_gives_zero_thrust():
    ctl = WaypointController(ControllerConfig(), MODEL)
    ctl.set_waypoints([[50.0, 0.0]])
    assert ctl.command(_estimate(x=np.nan), 0.0) == (0.0, 0.0)
    bad_yaw = _estimate()
    bad_yaw.yaw = np.inf
    assert ctl.command(bad_yaw, 0.1) == (0.0, 0.0)


def test_hits_advance_the_index_and_the_end_parks_at_the_last_waypoint():
    ctl = WaypointController(ControllerConfig(hit_radius=2.0), MODEL)
    ctl.set_waypoints([[10.0, 0.0], [11.0, 0.0], [30.0, 0.0]])
    ctl.command(_estimate(0.0, 0.0), 0.0)
    assert ctl.reached == 0 and ctl.leg() == ((0.0, 0.0), (10.0, 0.0))
    ctl.command(_estimate(9.5, 0.5), 0.1)  # inside both the first and the second hit circles
    assert ctl.reached == 2 and ctl.leg() == ((11.0, 0.0), (30.0, 0.0))
    ctl.command(_estimate(29.0, 0.0), 0.2)
    assert ctl.finished and ctl.parking and ctl.park_target == (30.0, 0.0)


@pytest.mark.parametrize("guidance", ["pursuit", "los"])
def test_guidance_turns_the_right_way(guidance):
    """A waypoint to the left (north of an east-facing boat) -> more right-thruster thrust."""
    ctl = WaypointController(ControllerConfig(guidance=guidance), MODEL)
    ctl.set_waypoints([[20.0, 20.0]])
    for k in range(5):
        left, right = ctl.command(_estimate(0.0, 0.0, 0.0, u=1.5), 0.1 * k)
    assert right > left
    assert -1.0 <= left <= 1.0 and -1.0 <= right <= 1.0


def test_los_turns_back_for_a_waypoint_it_overshot():
    """Past the end of the leg without a hit, the controller steers for the waypoint itself.
    Boat at (25, 3) heading north, waypoint (20, 0) behind it: LOS along the leg's line would
    turn right (course -27 deg); pointing at the waypoint (bearing -149 deg) is a left turn."""
    ctl = WaypointController(ControllerConfig(guidance="los"), MODEL)
    ctl.set_waypoints([[20.0, 0.0]], hit_radius=2.0)
    ctl.command(_estimate(0.0, 0.0, math.pi / 2, u=1.5), 0.0)  # the leg starts here
    for k in range(1, 6):
        left, right = ctl.command(_estimate(25.0, 3.0, math.pi / 2, u=1.5), 0.1 * k)
    assert right > left and not ctl.finished


def test_the_boat_platform_refuses_a_waypoint_on_land_and_accepts_the_missions_routes():
    """MujocoPlatform's controller carries the world's water mask: a land waypoint is a clear
    error; a route the mission builds around land (asvsim.world.geofence, here a detour round a
    breakwater) passes."""
    from dataclasses import replace

    from asvsim.world.fields import StaticField
    from asvsim.world.geofence import Geofence
    from asvsim.platforms.config import MujocoConfig
    from asvsim.platforms.carriers import MujocoPlatform
    from asvsim.world.catalogue import load_world

    lake = load_world("lake")
    x = np.linspace(-100.0, 100.0, 41)
    depth = np.full((41, 41), 5.0)
    depth[:30, 19:22] = np.nan  # a breakwater along x = 0 from the south shore to y = 45 m
    world = replace(lake, field=StaticField(Bathymetry(x, x, depth)))
    start = np.array([-50.0, -50.0])
    platform = MujocoPlatform(MujocoConfig(), world, start, seed=0, speed_mps=1.5, ping_hz=1.0)
    with pytest.raises(ValueError, match=r"waypoint 1 at \(0\.00, -50\.00\) m is outside the geofence"):
        platform.controller.set_waypoints([[-40.0, -50.0], [0.0, -50.0]])
    with pytest.raises(ValueError, match="outside the geofence"):
        list(platform.travel([[0.0, 0.0]]))
    route = Geofence(world.bathymetry, start).route(start, [[50.0, -50.0]])
    assert len(route) > 1  # it goes round the breakwater's end
    platform.controller.set_waypoints(route)
    np.testing.assert_array_equal(platform.controller.waypoints, route)
