"""The heading autopilot's use of its 3-DOF model (issue 16), against independent computations:
the steady turn balance (the model's own equations of motion), the boat's attainable turn rate
(a root of the balance found by brentq) and exact cancellation on a plant that *is* the model."""

import math

import pytest
from scipy.optimize import brentq

from asvsim.control.autopilot import HeadingAutopilot
from asvsim.control.config import HeadingGains
from asvsim.control.model import ManeuveringModel, dynamics

#: The asv's identified values (rounded; ``asvsim identify --model asv``): coupled, small n_uv.
COUPLED = ManeuveringModel(m11=65.8, m22=108.2, m66=30.2, d11=20.9, d22=93.6, d66=28.1, d11q=6.17, d22q=521.0,
                           d66q=78.2, lever=0.28, max_forward=45.0, max_reverse=30.0, m26=1.26, d26=-16.0,
                           d62=-5.35, n_uv=1.93)
#: The asv's physical model: diagonal, with the ideal-fluid Munk moment (m11 - m22) u v.
PHYSICAL = ManeuveringModel(m11=66.0, m22=120.0, m66=30.0, d11=21.0, d22=120.0, d66=30.0, d11q=6.0, d22q=273.0,
                            d66q=68.25, lever=0.28, max_forward=45.0, max_reverse=30.0)
LINEAR_SWAY = ManeuveringModel(**{**PHYSICAL.__dict__, "d22q": 0.0})


@pytest.mark.parametrize("model", [COUPLED, PHYSICAL, LINEAR_SWAY], ids=["coupled", "munk", "linear-sway"])
@pytest.mark.parametrize("u,r", [(1.5, 0.3), (0.8, -0.2), (1.2, 0.0), (-0.4, 0.1)])
def test_turn_moment_holds_the_turn_on_the_models_own_equations(model, u, r):
    v = model.steady_sway(u, r)
    n = model.turn_moment(u, r)
    half = 0.5 * n / model.lever      # N = l (T_R - T_L)
    deriv = dynamics(model, [0.0, 0.0, 0.0, u, v, r], -half, half)
    assert deriv[4] == pytest.approx(0.0, abs=1e-12)     # v' = 0
    assert deriv[5] == pytest.approx(0.0, abs=1e-12)     # r' = 0
    if r != 0.0:
        assert v * r < 0.0 if u > 0 else v * r > 0.0       # the boat slides out of the turn


def _run_reference(model, u, psi_cmd, steps, dt=0.05):
    """The autopilot's reference from rest towards psi_cmd at constant surge speed u, at step dt [s];
    returns (r_ref [rad/s], the feed-forward moment moment() adds [N m]) per step."""
    pilot = HeadingAutopilot(HeadingGains(), model)
    pilot.reset(0.0)
    out = []
    for _ in range(steps):
        _, rate, feedforward = pilot.reference_step(psi_cmd, u, dt)
        out.append((rate, feedforward))
    return out


@pytest.mark.parametrize("model", [COUPLED, PHYSICAL], ids=["coupled", "munk"])
def test_reference_asks_only_for_what_the_model_can_do_and_reaches_its_turn_rate(model):
    u = 0.6
    attainable = brentq(lambda r: model.turn_moment(u, r) - model.max_yaw_moment, 0.0, 3.0)
    assert attainable < HeadingGains().rate_limit_rad_s     # so the model's limit is the one that binds
    trace = _run_reference(model, u, math.radians(170.0), 200)
    # The feed-forward moment() adds asks for the moment there is: bounds at the step's start rate,
    # feed-forward at its end rate, so it overshoots the limit while the turn builds up, by a first-
    # order amount (m66 |r'| dt d turn_moment / dr) that shrinks linearly with the step ...
    def overshoot(dt):
        steps = round(10.0 / dt)
        return max(abs(ff) for _, ff in _run_reference(model, u, math.radians(170.0), steps, dt)) \
            / model.max_yaw_moment - 1.0
    at_10hz, at_40hz = overshoot(0.1), overshoot(0.025)
    assert 0.0 <= at_10hz < 0.2          # measured at 0.6 m/s: 13.5 % (coupled), 11.8 % (Munk)
    assert at_40hz == pytest.approx(at_10hz / 4.0, rel=0.25, abs=1e-3)
    # ... and the reference rate climbs to the model's attainable turn rate, never past it.
    rates = [rate for rate, _ in trace]
    assert max(rates) <= attainable * (1 + 1e-9)
    assert max(rates) == pytest.approx(attainable, rel=1e-3)


def _yaw_plant_run(controller_model, plant_model, dt=0.01, seconds=12.0):
    """The yaw row of ``plant_model`` (diagonal, no Munk moment: m66 r' = N - yaw_drag(r)) under the
    autopilot built on ``controller_model``, integrated as the reference is (rate, then heading),
    for a 90 deg turn from rest at step dt [s]; returns (largest |psi - psi_ref| [rad], largest |N| [N m])."""
    pilot = HeadingAutopilot(HeadingGains(), controller_model)
    psi = r = 0.0
    pilot.reset(psi, r)
    worst_err = worst_n = 0.0
    for _ in range(round(seconds / dt)):
        n = pilot.moment(math.radians(90.0), psi, r, 1.0, dt)
        worst_err = max(worst_err, abs(psi - pilot.reference.psi))
        worst_n = max(worst_n, abs(n))
        r += (n - plant_model.yaw_drag(r)) / plant_model.m66 * dt
        psi += r * dt
    return worst_err, worst_n


def test_feedforward_cancels_the_models_yaw_dynamics_as_the_step_shrinks_and_a_wrong_model_does_not():
    # The feed-forward of a step uses the reference's last acceleration, so on the model itself the
    # tracking error is one step's change of acceleration: it must vanish linearly with dt.
    model = ManeuveringModel(**{**PHYSICAL.__dict__, "n_uv": 0.0, "d22": 0.0, "d22q": 0.0})  # yaw row alone
    (coarse, _), (fine, peak) = _yaw_plant_run(model, model, dt=0.02), _yaw_plant_run(model, model, dt=0.005)
    assert fine < coarse / 3.0 and fine < 5e-4          # rad: exact in the limit
    assert peak == pytest.approx(model.max_yaw_moment, rel=0.05)   # the turn used the moment there is
    heavier = ManeuveringModel(**{**model.__dict__, "d66q": 2.0 * model.d66q})
    wrong_coarse, _ = _yaw_plant_run(model, heavier, dt=0.02)
    wrong_fine, _ = _yaw_plant_run(model, heavier, dt=0.005)
    assert wrong_fine > 0.7 * wrong_coarse and wrong_fine > 20 * fine   # a model error stays
