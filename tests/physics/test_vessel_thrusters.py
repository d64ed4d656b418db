"""Thruster law: propeller curve, its inverse, the exact lag, and the 3-DOF parameters handed out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asvsim.physics.thrusters import command_for_thrust, lag_factor, thrust
from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim
from asvsim.physics.vessel_params import system_mass_matrix


def test_thrust_is_k_n_abs_n_with_asymmetric_constants():
    n = np.linspace(-1, 1, 41)
    t = thrust(n, 45.0, 30.0)
    assert t == pytest.approx(np.where(n >= 0, 45.0, 30.0) * n * np.abs(n))
    assert thrust(1.0, 45.0, 30.0) == 45.0 and thrust(-1.0, 45.0, 30.0) == -30.0


def test_command_for_thrust_inverts_and_saturates():
    forces = np.linspace(-30.0, 45.0, 31)
    assert thrust(command_for_thrust(forces, 45.0, 30.0), 45.0, 30.0) == pytest.approx(forces)
    assert command_for_thrust([100.0, -100.0], 45.0, 30.0) == pytest.approx([1.0, -1.0])


def test_lag_is_the_exact_first_order_response():
    # n(t) = c (1 - exp(-t / tau)) after k steps of the discrete update, for any dt
    for dt in (0.01, 0.05):
        a, n = lag_factor(dt, 0.2), 0.0
        for _ in range(round(0.3 / dt)):
            n = 1.0 + (n - 1.0) * a
        assert n == pytest.approx(1.0 - math.exp(-0.3 / 0.2), rel=1e-12)
    with pytest.raises(ValueError, match="time constant"):
        lag_factor(0.01, 0.0)


@pytest.mark.parametrize("model", ["asv", "otter"])
def test_vessel_params_are_the_surge_sway_yaw_block(model):
    sim = VesselSim(VesselConfig(model=model), seed=0)
    p = sim.params
    idx = [0, 1, 5]
    assert p.M == pytest.approx(system_mass_matrix(sim.hull)[np.ix_(idx, idx)])
    assert np.diag(p.D) == pytest.approx(sim.hull.linear_damping[idx])
    assert p.thruster_y[0] > 0 > p.thruster_y[1]
    assert p.max_forward_thrust == sim.hull.max_forward and p.max_reverse_thrust == sim.hull.max_reverse
    # the calm-water speed it predicts (no windage) bounds the simulated one from above, closely
    sim.advance(1.0, 1.0, 40.0)
    predicted = p.steady_surge_speed(2 * p.max_forward_thrust)
    assert predicted * 0.99 < sim.state.nu[0] < predicted
