"""The Fossen Otter reference (tests/physics/fossen_otter.py) tested on its own, before it is a yardstick."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

from asvsim.physics import otter_reference as ref
from tests.physics.fossen_otter import Features, FossenOtter, FossenPlant


def dissipation(o: FossenOtter, x: np.ndarray) -> float:
    """Power [W] the damping and cross-flow drag take out at state x (thrust off, calm water)."""
    nu = x[6:12]
    y_cf, n_cf = o.crossflow(nu[1], nu[5])
    return float(nu @ o.D @ nu) + 10.0 * o.D[5, 5] * abs(nu[5]) * nu[5] ** 2 - y_cf * nu[1] - n_cf * nu[5]


def test_coriolis_does_no_work_with_the_munk_moment_and_does_without_it():
    """nu^T C(nu) nu = 0 for the full skew C; dropping the yaw Munk terms leaves exactly their work."""
    nu = np.random.default_rng(3).normal(size=6)
    full = FossenOtter(Features(munk_yaw=True)).coriolis(nu)
    assert nu @ full @ nu == pytest.approx(0.0, abs=1e-9)
    a = ref.published()["added_mass"]
    dropped = FossenOtter(Features(munk_yaw=False)).coriolis(nu)
    # the yaw Munk moment -(A22 - A11) u v (FRD, m2c) is what is missing from the power
    assert nu @ dropped @ nu == pytest.approx(-(a[1] - a[0]) * nu[0] * nu[1] * nu[5], rel=1e-9)


def test_energy_decays_by_the_dissipated_power_with_thrust_off():
    """Released with speed in all six DOF: E falls monotonically and by exactly the dissipated work."""
    o = FossenOtter(Features(munk_yaw=True, payload_weight=False), dt=0.01)
    o.x[6:12] = [1.0, 0.3, 0.1, 0.2, 0.1, 0.3]
    energies, work, p_prev = [o.energy()], 0.0, dissipation(o, o.x)
    for _ in range(600):
        o.run(0.0, 0.0, o.dt)
        p = dissipation(o, o.x)
        work += 0.5 * o.dt * (p + p_prev)
        p_prev = p
        energies.append(o.energy())
    e = np.array(energies)
    assert np.all(np.diff(e) < 1e-9)
    assert e[-1] < 0.02 * e[0]
    # the Euler-angle restoring 0.5 eta^T G eta is only quadratic-exact: small angles here
    assert e[0] - e[-1] == pytest.approx(work, rel=3e-3)


@pytest.mark.parametrize("n", [60.0, 100.0])
def test_steady_speed_is_the_surge_balance(n):
    """Without the payload term: 2 k n^2 = D11 u. With it: the bow-down trim theta of the linear
    running trim adds the weight's component -m_p g sin(theta) to the thrust."""
    o = FossenOtter(Features(payload_weight=False), dt=0.05)
    o.run(n, n, 15.0)
    thrust = 2 * ref.K_POS * n * n
    assert o.x[6] == pytest.approx(thrust / o.D[0, 0], rel=1e-5)
    o = FossenOtter(Features(payload_weight=True), dt=0.05)
    o.run(n, n, 15.0)
    w = ref.PAYLOAD_MASS * ref.G
    theta = o.x[4]
    assert o.D[0, 0] * o.x[6] == pytest.approx(thrust - w * np.sin(theta), rel=1e-5)
    # heave and pitch at level running: body w = u tan(theta); heave damping, the pitch Munk
    # moment (A33 - A11) u w and the payload's force and moment balance the linear restoring
    a, u = ref.published()["added_mass"], o.x[6]

    def residual(zt):
        z, th = zt
        wb = u * np.tan(th)
        f = w * np.array([-np.sin(th), 0.0, np.cos(th)])
        restoring = o.G[np.ix_([2, 4], [2, 4])] @ [z, th]
        return [-o.D[2, 2] * wb + f[2] - restoring[0],
                (a[2] - a[0]) * u * wb + np.cross(ref.PAYLOAD_POS, f)[1] - restoring[1]]

    z, th = fsolve(residual, [0.0, 0.0], xtol=1e-12)
    assert (o.x[2], theta) == pytest.approx((z, th), rel=1e-4)
    assert theta < 0        # bow down: the weight pushes the boat downhill


def test_crossflow_strip_sum_against_the_exact_integral():
    """Pure sway: exact Y = -0.5 rho T C_d L v|v|; his 21-point sum counts 21/20 of it at rho 1026."""
    exact = FossenOtter(Features(crossflow_exact=True))
    k = 0.5 * ref.RHO * exact.draft * exact.cd
    y, n = exact.crossflow(0.4, 0.0)
    assert y == pytest.approx(-k * ref.L * 0.16, rel=1e-9) and n == pytest.approx(0.0, abs=1e-9)
    # pure yaw: N = -k r|r| int x^3 sign(x) ... = -k r|r| L^4 / 32
    assert exact.crossflow(0.0, 0.5)[1] == pytest.approx(-k * 0.25 * ref.L ** 4 / 32, rel=1e-6)
    strips = FossenOtter(Features())
    assert strips.crossflow(0.4, 0.0)[0] == pytest.approx(y * 21 / 20 * 1026 / 1025, rel=1e-9)
    assert strips.cd == pytest.approx(1.0042, abs=1e-4)      # Hoerner at B/2T = 0.641


def test_plant_adapter_turns_to_flu():
    """Left propeller faster turns the boat clockwise seen from above: r < 0 in FLU, heading falls."""
    p = FossenPlant(dt=0.05)
    p.advance(0.9, 0.6, 5.0)
    s = p.state
    assert s.nu[5] < 0 and s.rpy[2] < 0 and s.nu[0] > 0
    assert s.nu[5] == pytest.approx(-p.otter.x[11]) and s.position[1] == pytest.approx(-p.otter.x[1])
