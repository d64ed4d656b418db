"""Boat dynamics: thrust-drag balance, turning, decay, timestep convergence, determinism, IMU truth."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from asvsim.physics.config import WindConfig
from asvsim.physics.thrusters import command_for_thrust, thrust
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import AIR_DENSITY, VesselSim
from asvsim.physics.vessel_params import system_mass_matrix


def _balance_speed(hull, total_thrust):
    """u with T = X_u u + X_uu u^2 + air drag (head wind of the boat's own speed, Blendermann at gamma=0)."""
    w = hull.wind
    air = 0.5 * AIR_DENSITY * w["wind_frontal_area"] * w["wind_cd_longitudinal"]
    a, b = hull.surge_quadratic + air, hull.linear_damping[0]
    return (-b + math.sqrt(b * b + 4 * a * total_thrust)) / (2 * a) if a > 0 else total_thrust / b


@pytest.mark.parametrize("model,command", [("asv", 1.0), ("asv", math.sqrt(0.5)), ("otter", 0.8)])
def test_steady_surge_matches_thrust_drag_balance(model, command):
    sim = VesselSim(VesselConfig(model=model), seed=0)
    sim.advance(command, command, 40.0)
    s = sim.state
    total = 2 * float(thrust(command, sim.hull.max_forward, sim.hull.max_reverse))
    assert s.thrust == pytest.approx([total / 2, total / 2], rel=1e-9)
    assert s.nu[0] == pytest.approx(_balance_speed(sim.hull, total), rel=3e-3)
    assert abs(s.nu[1]) < 1e-6 and abs(s.nu[5]) < 1e-6


def test_default_boat_design_speeds():
    """Half of full thrust holds about 1.5 m/s, full thrust about 2.5 m/s (the design targets)."""
    sim = VesselSim(VesselConfig(), seed=0)
    half = float(command_for_thrust(0.5 * sim.params.max_forward_thrust, sim.params.max_forward_thrust,
                                    sim.params.max_reverse_thrust))
    sim.advance(half, half, 40.0)
    assert sim.state.nu[0] == pytest.approx(1.5, rel=0.02)
    sim.advance(1.0, 1.0, 40.0)
    assert sim.state.nu[0] == pytest.approx(2.5, rel=0.02)


def test_differential_thrust_turns_toward_the_weaker_side():
    right_turn = VesselSim(VesselConfig(), seed=0)
    right_turn.advance(1.0, 0.4, 20.0)
    left_turn = VesselSim(VesselConfig(), seed=0)
    left_turn.advance(0.4, 1.0, 20.0)
    assert right_turn.state.nu[5] < -0.05          # yaw rate clockwise (to starboard)
    assert left_turn.state.nu[5] > 0.05
    assert left_turn.state.nu[5] == pytest.approx(-right_turn.state.nu[5], rel=1e-6)
    # one ahead, one astern: spins to the side of the reversing thruster; astern thrust
    # is weaker, so the boat also creeps ahead, no faster than the net thrust allows
    spin = VesselSim(VesselConfig(), seed=0)
    spin.advance(-1.0, 1.0, 20.0)
    net = spin.hull.max_forward - spin.hull.max_reverse
    assert spin.state.nu[5] > 0.1
    assert 0.0 < spin.state.nu[0] < _balance_speed(spin.hull, net)


def test_thruster_lag_and_asymmetry():
    sim = VesselSim(VesselConfig(), seed=0)
    tau = sim.hull.thruster_tau
    sim.advance(1.0, -1.0, tau)
    n = 1.0 - math.exp(-1.0)          # normalised shaft speed after one time constant
    assert sim.state.thrust[0] == pytest.approx(sim.hull.max_forward * n * n, rel=1e-9)
    assert sim.state.thrust[1] == pytest.approx(-sim.hull.max_reverse * n * n, rel=1e-9)


def _kinetic_energy(sim):
    nu = sim.state.nu
    return 0.5 * nu @ system_mass_matrix(sim.hull) @ nu


def test_velocities_decay_without_inputs():
    sim = VesselSim(VesselConfig(), seed=0)
    sim.advance(1.0, 0.3, 15.0)
    e0 = _kinetic_energy(sim)
    energies = []
    for _ in range(60):
        sim.advance(0.0, 0.0, 1.0)
        energies.append(_kinetic_energy(sim))
    assert energies[0] < e0
    assert all(b <= a * 1.001 for a, b in zip(energies[2:], energies[3:], strict=False))   # after the thrusters spin down
    assert energies[-1] < 1e-3 * e0
    assert np.abs(sim.state.nu).max() < 0.05


def test_halving_the_timestep_keeps_the_steady_speed():
    speeds = []
    for dt in (0.01, 0.005):
        sim = VesselSim(VesselConfig(timestep=dt), seed=0)
        sim.advance(0.8, 0.6, 40.0)
        speeds.append(np.hypot(*sim.state.velocity_world[:2]))
    assert abs(speeds[1] - speeds[0]) < 0.01 * speeds[1]


def test_same_seed_same_trajectory_and_step_equals_advance():
    cfg = VesselConfig(wind=WindConfig(mean_speed=6.0, toward_deg=40.0, gust_std=1.5, direction_std_deg=10))

    def run(seed, stepwise):
        sim = VesselSim(cfg, seed=seed)
        out = []
        for _ in range(20):
            if stepwise:
                for _ in range(50):
                    sim.step(0.7, 0.5)
            else:
                sim.advance(0.7, 0.5, 0.5)
            out.append(np.concatenate([sim.state.position, sim.state.quat_wxyz]))
        return np.array(out)

    a = run(3, False)
    assert np.array_equal(a, run(3, False))
    assert np.array_equal(a, run(3, True))
    assert not np.allclose(a, run(4, False))


def test_qfrc_convention_world_force_body_torque():
    """The free joint takes a world-frame force at the body origin and a body-frame torque."""
    sim = VesselSim(VesselConfig(), seed=0)
    m, d = sim.model, mujoco.MjData(sim.model)
    q = np.array([0.9, 0.2, -0.3, 0.25])
    d.qpos[3:7] = q / np.linalg.norm(q)
    mujoco.mj_forward(m, d)
    R = d.xmat[1].reshape(3, 3)
    force, torque_body = np.array([3.0, -2.0, 1.0]), np.array([0.5, 0.7, -0.4])
    d.qfrc_applied[:] = np.concatenate([force, torque_body])
    mujoco.mj_forward(m, d)
    a1 = d.qacc.copy()
    d.qfrc_applied[:] = 0.0
    arm = d.xpos[1] - d.xipos[1]            # from the CoM to the body origin, world
    d.xfrc_applied[1] = np.concatenate([force, R @ torque_body + np.cross(arm, force)])
    mujoco.mj_forward(m, d)
    assert np.allclose(a1, d.qacc, atol=1e-10)


def test_imu_truth_at_rest_and_in_a_turn():
    sim = VesselSim(VesselConfig(), seed=0)
    sim.advance(0.0, 0.0, 1.0)
    w, f = sim.imu_truth()
    assert np.allclose(w, 0.0, atol=1e-6)
    assert f == pytest.approx([0.0, 0.0, 9.81], abs=1e-3)
    sim.advance(1.0, 0.3, 30.0)                 # steady turn
    v0 = sim.site_velocity("imu")
    sim.step(1.0, 0.3)
    w, f = sim.imu_truth()
    _, R = sim.site_pose("imu")
    a_fd = (sim.site_velocity("imu") - v0) / sim.dt          # finite difference of the site velocity
    expected = R.T @ (a_fd + np.array([0.0, 0.0, 9.81]))
    assert np.allclose(f, expected, atol=2e-2)
    assert np.allclose(w, sim.state.nu[3:], atol=1e-12)
    # The loop's allocation-free form: the same numbers, as plain floats.
    wf, ff = sim.imu_truth_floats()
    assert all(type(v) is float for v in wf + ff)
    assert np.array_equal(wf, w) and np.array_equal(ff, f)
    # centripetal u r (the turn is to starboard, r < 0: toward -y) plus gravity seen through the heel
    s = sim.state
    lateral = s.nu[0] * s.nu[5] - s.nu[3] * s.nu[2] + 9.81 * math.sin(s.rpy[0]) * math.cos(s.rpy[1])
    assert f[1] == pytest.approx(lateral, rel=0.03)


def test_site_pose_and_velocity_follow_rigid_body_kinematics():
    sim = VesselSim(VesselConfig(initial_xy=(5.0, -3.0), initial_yaw=1.0), seed=0)
    sim.advance(1.0, 0.5, 5.0)
    s = sim.state
    p0, R = sim.site_pose("gnss")
    r_body = sim.model.site_pos[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, "gnss")]
    assert np.allclose(p0, s.position + R @ r_body)
    assert np.allclose(R[:, 0], [math.cos(s.rpy[2]) * math.cos(s.rpy[1]),
                                 math.sin(s.rpy[2]) * math.cos(s.rpy[1]), -math.sin(s.rpy[1])])
    v = sim.site_velocity("gnss")
    assert np.allclose(v, s.velocity_world + R @ np.cross(s.nu[3:], r_body))


@pytest.mark.parametrize("model", ["asv", "otter"])
def test_manoeuvre_converges_from_the_largest_timestep(model):
    """A hard manoeuvre (spin, sprint, turn) at dt = 0.05 s stays stable and close to dt = 0.005 s."""
    states = []
    for dt in (0.005, 0.05):
        sim = VesselSim(VesselConfig(model=model, timestep=dt, wind=WindConfig(mean_speed=8.0, toward_deg=30.0)),
                        seed=0)
        for left, right, duration in ((1.0, -1.0, 10.0), (1.0, 1.0, 15.0), (1.0, 0.2, 15.0)):
            sim.advance(left, right, duration)
        states.append(sim.state)
    fine, coarse = states
    assert np.linalg.norm(coarse.velocity_world - fine.velocity_world) < 0.03 * np.linalg.norm(fine.velocity_world)
    assert abs(coarse.rpy[2] - fine.rpy[2]) < 0.03


def _turned_imu_model(tmp_path) -> str:
    """The default boat with its IMU site turned 90 deg about z."""
    from importlib import resources
    source = (resources.files("asvsim.models") / "asv.xml").read_text()
    aligned_site = '<site name="imu" pos="0 0 0.15" size="0.02"/>'
    assert source.count(aligned_site) == 1
    c = math.cos(math.pi / 4.0)
    rotated = tmp_path / "asv_imu_turned.xml"
    rotated.write_text(source.replace(aligned_site, aligned_site.replace("/>", f' quat="{c} 0 0 {c}"/>')))
    return str(rotated)


def test_a_rotated_imu_site_reads_the_body_readings_in_its_own_axes(tmp_path):
    """The IMU mounted turned 90 deg about z (site quat) on the same boat: through the same motion its
    angular velocity and specific force are the aligned IMU's body readings expressed in the site's
    axes, R_site^T x (the rotated branch of imu_truth_floats)."""
    sims = [VesselSim(VesselConfig()), VesselSim(VesselConfig(model=_turned_imu_model(tmp_path)))]
    for sim in sims:
        sim.advance(1.0, 0.3, 20.0)              # a steady turn: yaw rate and centripetal force
        sim.step(0.9, 0.5)                       # and an unsteady step
    (w0, f0), (w1, f1) = (sim.imu_truth() for sim in sims)
    _, R = sims[1].site_pose("imu")
    _, R_body = sims[0].site_pose("imu")
    R_site = R_body.T @ R                        # the site's axes in body axes: 90 deg about z
    assert np.allclose(R_site, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    assert np.allclose(w1, R_site.T @ w0, rtol=0, atol=1e-12)
    assert np.allclose(f1, R_site.T @ f0, rtol=0, atol=1e-9)
    assert abs(w0[2]) > 0.05 and abs(f0[1]) > 0.05      # the readings being rotated are not ~0


@pytest.mark.parametrize("site", ["aligned", "turned"])
def test_advance_sampling_imu_equals_a_step_and_an_imu_reading_at_a_time(site, tmp_path):
    """The loop's batched call against step() and imu_truth_floats() one at a time, in gusty
    wind from rest (the first step included): the same readings and the same state, bit for bit."""
    model = "asv" if site == "aligned" else _turned_imu_model(tmp_path)
    cfg = VesselConfig(model=model, wind=WindConfig(mean_speed=6.0, toward_deg=40.0, gust_std=1.5))
    batched, single = VesselSim(cfg, seed=2), VesselSim(cfg, seed=2)
    got, expected = [], []
    for n, imu_at, command in ((37, range(2, 37, 3), (0.9, 0.3)), (1, range(0), (0.2, -0.4)),
                               (25, range(1, 25), (-0.5, 0.7))):
        batched.advance_sampling_imu(n, *command, imu_at, got)
        for j in range(1, n + 1):
            single.step(*command)
            if j in imu_at:
                expected.append(single.imu_truth_floats())
    assert got == expected and len(got) == 12 + 24
    assert np.array_equal(batched.data.qpos, single.data.qpos)
    assert np.array_equal(batched.data.qvel, single.data.qvel)
    assert batched.step_count == single.step_count == 63
    assert batched.imu_truth_floats() == single.imu_truth_floats()


def test_advance_sampling_imu_refuses_bad_arguments():
    sim = VesselSim(VesselConfig())
    out = []
    for args, match in (((5, 1.5, 0.0, range(0), out), "thruster command left"),
                        ((5, 0.0, math.nan, range(0), out), "thruster command right"),
                        ((-1, 0.0, 0.0, range(0), out), "n_steps"),
                        ((2.5, 0.0, 0.0, range(0), out), "n_steps"),
                        ((5, 0.0, 0.0, range(0, 5), out), "imu_at"),
                        ((5, 0.0, 0.0, range(1, 6), out), "imu_at")):
        with pytest.raises(ValueError, match=match):
            sim.advance_sampling_imu(*args)
    assert sim.step_count == 0 and out == []
