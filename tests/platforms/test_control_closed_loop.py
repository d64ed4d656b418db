"""The controllers in the full physical loop (MuJoCo boat, sensors, EKF): the issue's figures
on a lawnmower course under 0.3 m/s current and 5 m/s gusty wind, station keeping, and the
controllers' model against the simulator's own physics."""

import math

import numpy as np
import pytest

from asvsim.control.waypoint import WaypointController
from asvsim.control.config import ControllerConfig
from asvsim.platforms.control_eval import fly, hold_station, lawnmower_course, track_figures
from asvsim.control.model import ManeuveringModel, dynamics
from asvsim.physics.thrusters import command_for_thrust, thrust
from asvsim.platforms.tuning import Scenario, physical_loop_factory
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim

SPEED = 1.5
HIT_RADIUS = 3.0
#: 0.3 m/s current across the east-west legs, 5 m/s wind at 45 degrees to them with 1 m/s gusts.
ISSUE_SCENARIO = Scenario(seed=3, current_speed=0.3, current_toward_deg=90.0, wind_speed=5.0,
                          wind_toward_deg=45.0, gust_std=1.0)
COURSE = lawnmower_course(80.0, 20.0, 3)


@pytest.fixture(scope="module")
def runs():
    """Figures of the three guidance laws on the same seeded course (about 190 s each)."""
    make_loop = physical_loop_factory()
    out = {}
    for guidance in ("pursuit", "los", "nmpc"):
        loop, model = make_loop(ISSUE_SCENARIO)
        ctl = WaypointController(ControllerConfig(guidance=guidance, speed=SPEED, hit_radius=HIT_RADIUS), model)
        trace = fly(loop, ctl, COURSE, max_time=400.0)
        out[guidance] = track_figures(trace, SPEED, HIT_RADIUS)
    return out


@pytest.mark.parametrize("guidance", ["pursuit", "los", "nmpc"])
def test_every_waypoint_is_reached_at_the_commanded_speed(runs, guidance):
    f = runs[guidance]
    assert f["missed"] == 0 and f["reached"] == len(COURSE)
    # Ground speed on the straight parts of the legs within 0.1 m/s of 1.5 m/s.
    assert abs(f["speed_mean"] - SPEED) <= 0.1
    assert f["speed_within"] >= 0.95


def test_los_cross_track_error_is_small_and_beats_pursuit(runs):
    assert runs["los"]["xte_mean"] <= 0.5
    # Pursuit points the bow, not the track, at the waypoint: the current bows its track.
    assert runs["pursuit"]["xte_mean"] > 2.0 * runs["los"]["xte_mean"]


def test_nmpc_tracks_as_well_as_los(runs):
    assert runs["nmpc"]["xte_mean"] <= 0.5


@pytest.mark.parametrize("wind_toward_deg,current_speed", [(0.0, 0.0), (90.0, 0.0), (270.0, 0.3)])
def test_station_keeping_holds_within_3_m_in_5_m_s_wind(wind_toward_deg, current_speed):
    """Wind from astern (0 deg: the boat starts facing east), on the beam (90 deg), and on
    the other beam with a 0.3 m/s current at 60 degrees to it; 1 m/s gusts throughout."""
    scenario = Scenario(seed=5, current_speed=current_speed, current_toward_deg=wind_toward_deg + 60.0,
                        wind_speed=5.0, wind_toward_deg=wind_toward_deg, gust_std=1.0)
    loop, model = physical_loop_factory()(scenario)
    ctl = WaypointController(ControllerConfig(), model)
    held = hold_station(loop, ctl, (0.0, 0.0), duration=150.0, settle=10.0)
    assert held["max_distance"] <= 3.0


def test_command_law_matches_the_thrusters():
    model = ManeuveringModel.from_vessel_params(VesselSim(VesselConfig()).params)
    for force in np.linspace(-model.max_reverse, model.max_forward, 23):
        assert model.command(force) == pytest.approx(float(command_for_thrust(force, model.max_forward,
                                                                              model.max_reverse)))
        assert model.thrust(model.command(force)) == pytest.approx(force)
    assert model.thrust(0.6) == pytest.approx(float(thrust(0.6, model.max_forward, model.max_reverse)))


def _model_steady_state(model, nu, left, right):
    """The model's (u, v, r) after 60 s from nu under the commands (explicit Euler, 10 ms)."""
    z = np.array([0.0, 0.0, 0.0, nu[0], nu[1], nu[2]])
    for _ in range(6000):
        z = z + 0.01 * np.array(dynamics(model, z, model.thrust(left), model.thrust(right)))
    return z[3:]


def test_controller_model_predicts_the_simulators_steady_motion():
    """Calm water. Straight ahead at 0.7 / 0.7: the model's thrust-drag balance gives the
    simulator's surge speed. Slow turns (0 / 0.5 and -0.5 / 0.5): the boat turns left
    (counter-clockwise) at the model's yaw rate to within 20%. (At cruise speed the model
    over-predicts the turn rate about twofold: its ideal-fluid yaw Munk moment, which the
    simulator leaves out; the identified model does not; see docs/control.md.)"""
    sim = VesselSim(VesselConfig())
    model = ManeuveringModel.from_vessel_params(sim.params)
    sim.advance(0.7, 0.7, 60.0)
    total = 2.0 * model.thrust(0.7)
    u_model = (-model.d11 + math.sqrt(model.d11 ** 2 + 4.0 * model.d11q * total)) / (2.0 * model.d11q)
    assert sim.state.nu[0] == pytest.approx(u_model, rel=0.02)
    for left, right in ((0.0, 0.5), (-0.5, 0.5)):
        sim.advance(left, right, 60.0)
        nu = sim.state.nu[[0, 1, 5]]
        predicted = _model_steady_state(model, nu, left, right)
        assert nu[2] > 0.0
        assert nu[0] == pytest.approx(predicted[0], rel=0.05)
        assert nu[2] == pytest.approx(predicted[2], rel=0.2)


@pytest.mark.parametrize("guidance", ["los", "nmpc"])
def test_same_seed_same_track_and_park_resume(guidance):
    """Two runs with one seed and config are identical; parking in between and resuming works."""
    def run():
        loop, model = physical_loop_factory()(ISSUE_SCENARIO)
        ctl = WaypointController(ControllerConfig(guidance=guidance), model)
        ctl.set_waypoints([[30.0, 0.0], [30.0, 20.0]])
        loop.run_for(15.0, ctl)
        ctl.park(None)
        loop.run_for(10.0, ctl)
        ctl.set_waypoints([[30.0, 20.0]])
        for _ in range(600):
            if ctl.finished:
                break
            loop.run_for(0.5, ctl)
        return ctl.finished, np.array(loop.truth.position), loop.time
    first, second = run(), run()
    assert first[0]
    np.testing.assert_array_equal(first[1], second[1])
    assert first[2] == second[2]
