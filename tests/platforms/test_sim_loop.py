"""The physical loop: its clock and rates, lever arms, pings, determinism, bad input, and the
issue's EKF figures on a 10-minute run with current, gusty wind and a waypoint course."""

import dataclasses
import math

import numpy as np
import pytest

from asvsim.world.bathymetry import Bathymetry
from asvsim.errors import ConfigError
from asvsim.core.config import from_mapping
from asvsim.core.frames import rotation_zyx
from asvsim.platforms.nav_scenario import NavScenario, navigation_figures, run_navigation
from asvsim.sensors.config import ImuConfig, SensorsConfig
from asvsim.platforms.config import PhysicalLoopConfig
from asvsim.platforms.loop import PhysicalLoop
from asvsim.physics.config import VesselConfig


class Constant:
    """Fixed thruster commands; records the estimates it is given."""

    def __init__(self, left=0.6, right=0.5):
        self.cmd = (left, right)
        self.calls = []

    def command(self, estimate, t):
        self.calls.append((t, estimate))
        return self.cmd


def lake() -> Bathymetry:
    x = np.linspace(-100.0, 200.0, 301)
    X, Y = np.meshgrid(x, x)
    return Bathymetry(x, x, 8.0 + 0.02 * X + 2.0 * np.sin(Y / 30.0))


def test_rates_must_be_whole_numbers_of_physics_steps():
    bad = PhysicalLoopConfig(sensors=dataclasses.replace(SensorsConfig(), imu=ImuConfig(rate_hz=30.0)))
    with pytest.raises(ConfigError, match="sensors.imu.rate_hz"):
        PhysicalLoop(bad)
    with pytest.raises(ConfigError, match="control_rate_hz"):
        PhysicalLoop(PhysicalLoopConfig(control_rate_hz=7.0))


def test_config_loads_from_nested_tables_and_names_bad_keys():
    cfg = from_mapping(PhysicalLoopConfig, {"sensors": {"gnss": {"scheduled_outages": [[10, 5]]},
                                                        "sounder": {"draft_offset_m": 0.3}},
                                            "ekf": {"gate_probability": 0.999}})
    assert cfg.sensors.gnss.scheduled_outages == ((10.0, 5.0),)
    assert cfg.sensors.sounder.draft_offset_m == 0.3 and cfg.ekf.gate_probability == 0.999
    with pytest.raises(ConfigError, match="unknown key sensors.gnss.latency"):
        from_mapping(PhysicalLoopConfig, {"sensors": {"gnss": {"latency": 1}}})
    with pytest.raises(ConfigError, match="ekf.gate_probability"):
        from_mapping(PhysicalLoopConfig, {"ekf": {"gate_probability": 2}})


def test_controller_is_called_at_its_rate_with_current_estimates():
    loop = PhysicalLoop(PhysicalLoopConfig(), seed=1)
    ctl = Constant()
    loop.run_for(3.0, ctl)
    times = [t for t, _ in ctl.calls]
    assert np.allclose(times, np.arange(0.0, 3.0, 0.1))
    assert all(abs(est.time - t) < 1e-9 for t, est in ctl.calls)
    assert loop.time == pytest.approx(3.0)


def test_lever_arms_are_constant_body_vectors_of_the_sites():
    loop = PhysicalLoop(PhysicalLoopConfig(), seed=2)
    loop.run_for(8.0, Constant(0.8, 0.2))  # turning, heeling: the attitude is not the initial one
    truth = loop.truth
    R = rotation_zyx(*truth.rpy)
    for site, lever in loop.levers.items():
        position, _ = loop.sim.site_pose(site)
        assert np.allclose(truth.position + R @ lever, position, atol=1e-9), site
    assert np.linalg.norm(loop.levers["gnss"] - loop.levers["imu"]) > 0.1  # a real lever arm


def test_pings_carry_estimated_and_true_positions_and_depths():
    bathy = lake()
    loop = PhysicalLoop(PhysicalLoopConfig(), seed=3, bathymetry=bathy)
    ctl = Constant()
    loop.run_for(30.0, ctl)
    pings = loop.pop_pings()
    assert [p.time for p in pings] == pytest.approx(list(range(30)))
    assert loop.pop_pings() == []
    # What the sounder model predicts. The slant range s to the first return, for a transducer d
    # above the bottom with |grad D| <= G: along a ray at angle a from the vertical the bottom
    # lies within G s sin(a) of the depth straight below, so
    #   d / (cos(a_max) + G sin(a_max)) <= s <= d / (cos(tau) - G sin(tau)),
    # a_max = half-beam + tilt (the cone's widest ray), tau = tilt (the axis ray, inside the cone).
    # Reported depth - true depth = s c_assumed / c_water - d + noise + quantisation.
    sounder = loop.cfg.sensors.sounder
    scale = sounder.sound_speed_assumed_m_s / sounder.sound_speed_water_m_s
    G = math.hypot(0.02, 2.0 / 30.0)  # largest gradient of lake()
    tilt = max(math.hypot(est.roll, est.pitch) for _, est in ctl.calls) + math.radians(0.5)  # + estimate error
    half_beam = math.radians(sounder.beam_deg) / 2.0
    assert tilt < half_beam  # the vertical is inside the cone
    a_max = half_beam + tilt
    low = scale / (math.cos(a_max) + G * math.sin(a_max)) - 1.0
    high = scale / (math.cos(tilt) - G * math.sin(tilt)) - 1.0
    # Margin: 4 sigma of noise, half the resolution, and 0.02 m for using the true depth below the
    # surface for d (the transducer's draft, < 1 m, times 1.4 %) and the march's interpolation.
    margin = 4.0 * sounder.noise_m + sounder.resolution_m / 2.0 + 0.02
    for p in pings:
        assert p.depth_true == pytest.approx(float(bathy.depth_at(p.x_true, p.y_true)))
        assert math.hypot(p.x_est - p.x_true, p.y_est - p.y_true) < 0.1
        if p.status == "ok":
            error = p.depth_measured - p.depth_true
            assert low * p.depth_true - margin <= error <= high * p.depth_true + margin, (p, low, high)
        else:
            assert math.isnan(p.depth_measured)
    assert sum(p.status == "ok" for p in pings) >= 25


def test_same_seed_same_run_other_seed_other_noise():
    def run(seed):
        loop = PhysicalLoop(PhysicalLoopConfig(), seed=seed, bathymetry=lake())
        loop.run_for(10.0, Constant())
        est = loop.estimate
        return np.r_[est.position, est.yaw, est.velocity_world, est.position_cov.ravel()], loop.pop_pings()

    a, pa = run(4)
    b, pb = run(4)
    c, _ = run(5)
    assert np.array_equal(a, b)
    assert pa == pb
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("imu_hz", [100.0, 50.0])
def test_a_long_run_equals_one_step_at_a_time(imu_hz):
    """run_for over 12 s (the physics runs from event to event, the IMU read on the way) against
    1200 calls of one step each (every step its own IMU reading): the same estimates, truth and
    pings, bit for bit; with the IMU at every step and at every other one."""
    cfg = PhysicalLoopConfig(sensors=dataclasses.replace(SensorsConfig(), imu=ImuConfig(rate_hz=imu_hz)))

    def run(chunks, seconds):
        loop = PhysicalLoop(cfg, seed=3, bathymetry=lake())
        controller = Constant(0.7, 0.4)
        for _ in range(chunks):
            loop.run_for(seconds, controller)
        est, truth = loop.estimate, loop.truth
        return (np.r_[est.position, est.yaw, est.velocity_world, est.position_cov.ravel(), truth.position,
                      truth.quat_wxyz], loop.pop_pings(), [(t, e.position.tolist()) for t, e in controller.calls],
                loop.ekf.accepted, loop.time)

    batched, single = run(1, 12.0), run(1200, 0.01)
    assert np.array_equal(batched[0], single[0])
    assert batched[1:] == single[1:]
    assert len(batched[1]) == 12 and batched[3]["gnss"] > 100


def test_bad_arguments_are_refused_clearly():
    loop = PhysicalLoop(PhysicalLoopConfig(), seed=0)
    with pytest.raises(ValueError, match="duration_s"):
        loop.run_for(-1.0, Constant())
    with pytest.raises(ValueError, match="duration_s"):
        loop.run_for(math.nan, Constant())
    with pytest.raises(TypeError, match="controller"):
        loop.run_for(1.0, object())
    with pytest.raises(TypeError, match="PhysicalLoopConfig"):
        PhysicalLoop(VesselConfig())
    with pytest.raises(TypeError, match="bathymetry"):
        PhysicalLoop(PhysicalLoopConfig(), bathymetry=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="thruster command"):
        loop.run_for(1.0, Constant(math.nan, 0.0))


# --------------------------------------------------------------------------- the issue's figures
# One 600 s run (about 3 s of wall time on an idle core) serves all three tests.
@pytest.fixture(scope="module")
def ten_minutes():
    scenario = NavScenario()
    loop, recorder, controller = run_navigation(scenario, seed=0)
    return loop, controller, navigation_figures(recorder.arrays(), scenario)


def test_rtk_fixed_accuracy_heading_and_consistency(ten_minutes):
    loop, controller, fig = ten_minutes
    assert controller.reached >= 8  # the boat really drove the course
    assert fig["rms_fixed_m"] <= 0.10
    assert fig["heading_rms_deg"] <= 2.0
    lo, hi = fig["anees_band"]
    assert lo <= fig["anees"] <= hi


def test_outage_covariance_grows_honestly_and_recovers_within_5_s(ten_minutes):
    _, _, fig = ten_minutes
    assert fig["outage_trace_monotonic"]
    assert fig["outage_sigma_growth"] > 10.0
    assert fig["outage_max_nees"] < 13.8  # chi2(2) 99.9 %: the error stays inside the covariance
    # The issue's figure: back within 0.10 m no later than 5 s after the first fix of any kind
    # (single, then float, then fixed by the receiver's model); after fixed itself it is immediate.
    assert fig["recovery_after_first_fix_s"] <= 5.0
    assert fig["recovery_after_fixed_s"] <= 1.0


def test_single_5_m_glitch_moves_the_estimate_less_than_20_cm(ten_minutes):
    loop, _, fig = ten_minutes
    assert fig["glitch_shift_m"] < 0.2
    assert loop.ekf.rejections["gnss: gated"] >= 1
