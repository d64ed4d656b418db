"""Re-estimation: the replay rebuild against a fresh model fed the same pings, the acceptance
rules on constructed cases (pinned, not improving, healthy), and the report."""

import json

import numpy as np
import pytest

from learning import (MAX_MEAN_VAR_RATIO, PIN_TOL, ExactGP, RefitReport, SOGPBreakdown, SparseOnlineGP,
                      SquaredExponentialARD,
                      fit_hyperparameters, loo_log_likelihood)
from tests.learning.test_loo import _gp_draw
from tests.learning.test_sogp import _field, _state

START = SquaredExponentialARD(1.0, (50.0, 50.0))  # far from the truth of _gp_draw: (2, (20, 35), 0.05)
GRID_START = SquaredExponentialARD(1.0, (6.0, 6.0))  # short: on the 15 m grid every point joins


def _stream(seed, n):
    """A noisy smooth field on the unit square, 4 units above 0 (so re-centring matters)."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0, 1, (n, 2))
    return X, 4.0 + _field(X) + rng.normal(0, 0.1, n)


def _assert_same_state(a, b, rtol=1e-10):
    assert a.n_bv == b.n_bv and np.array_equal(a.bv_inputs, b.bv_inputs)
    for name in ("alpha", "C", "Q"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=rtol, atol=rtol * 1e-3,
                                   err_msg=name)


def _grid_draw(seed):
    """81 GP draws (sf2 2, l (10, 15) m, sn2 0.05) on a jittered 15 m grid: with lengthscales up
    to ~15 m every point keeps a residual given the others above 0.05 sf2, so every one joins
    the BV set (capacity 100) from GRID_START and at the fitted hyperparameters."""
    rng = np.random.default_rng(seed)
    g = np.arange(9) * 15.0
    X = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + rng.uniform(-2, 2, (81, 2))
    kern = SquaredExponentialARD(2.0, (10.0, 15.0))
    y = 6.0 + np.linalg.cholesky(kern(X) + 0.05 * np.eye(81)) @ rng.standard_normal(81)
    return X, y


# ------------------------------------------------------------------ the rebuild
def test_rebuild_with_a_buffer_of_every_ping_equals_a_fresh_model_fed_every_ping():
    X, y = _stream(9, 400)
    model = SparseOnlineGP(SquaredExponentialARD(3.0, (0.6, 0.6)), 0.2, capacity=30, prior_mean=1.0,
                           history=1000)
    model.update_batch(X, y)
    assert model.replacements > 0 and model.removed_redundant + model.rejected_newcomers > 0
    before = _state(model)
    kern, noise = SquaredExponentialARD(1.0, (0.15, 0.2)), 0.01
    rebuilt = model.with_hyperparameters(kern, noise, prior_mean=2.5)
    for a, b in zip(before, _state(model)):
        assert np.array_equal(a, b)  # self unchanged
    fresh = SparseOnlineGP(kern, noise, capacity=30, prior_mean=2.5)
    fresh.update_batch(X, y)
    _assert_same_state(rebuilt, fresh)
    # The live counters survive; the replay is not counted; rho starts again.
    assert (rebuilt.n_updates, rebuilt.rejected_newcomers, rebuilt.removed_redundant) == \
        (model.n_updates, model.rejected_newcomers, model.removed_redundant)
    assert rebuilt.replacements == 0
    for a, b in zip(model.replay_pings(), rebuilt.replay_pings()):
        assert np.array_equal(a, b)


def test_an_accepted_refit_equals_a_fresh_model_fed_every_ping_with_the_new_hyperparameters():
    X, y = _stream(4, 500)
    model = SparseOnlineGP(SquaredExponentialARD(3.0, (0.6, 0.6)), 0.2, capacity=40, prior_mean=0.0)
    model.update_batch(X, y)
    report = model.refit_hyperparameters()
    assert report.accepted and report.n_replayed == 500
    fit = report.hyperparameters_after
    assert model.kernel == fit.kernel and model.noise_var == fit.noise_var and model.prior_mean == fit.prior_mean
    fresh = SparseOnlineGP(fit.kernel, fit.noise_var, capacity=40, prior_mean=fit.prior_mean)
    fresh.update_batch(X, y)
    _assert_same_state(model, fresh)
    grid = np.random.default_rng(0).uniform(0, 1, (50, 2))
    np.testing.assert_allclose(model.predict(grid)[0], fresh.predict(grid)[0], rtol=1e-10)
    assert model.replacements == 0 and model.n_updates == 500


def test_a_short_buffer_replays_the_older_bv_pings_then_the_buffer():
    X, y = _stream(2, 300)
    model = SparseOnlineGP(SquaredExponentialARD(3.0, (0.3, 0.3)), 0.05, capacity=25, history=100)
    model.update_batch(X, y)
    # Independently: which rows of X are BV entries, and which of them are older than the last 100.
    rows = [int(np.flatnonzero((X == b).all(axis=1))[0]) for b in model.bv_inputs]
    older = sorted(r for r in rows if r < 200)
    assert older, "the case must have BV pings older than the buffer"
    expect = np.r_[older, np.arange(200, 300)]
    Xr, yr = model.replay_pings()
    assert np.array_equal(Xr, X[expect]) and np.array_equal(yr, y[expect])
    kern = SquaredExponentialARD(1.0, (0.15, 0.2))
    fresh = SparseOnlineGP(kern, 0.01, capacity=25)
    fresh.update_batch(X[expect], y[expect])
    _assert_same_state(model.with_hyperparameters(kern, 0.01), fresh)


def test_history_zero_rebuilds_from_the_bv_pings_only():
    X, y = _stream(9, 400)
    model = SparseOnlineGP(SquaredExponentialARD(3.0, (0.6, 0.6)), 0.2, capacity=30, prior_mean=1.0, history=0)
    model.update_batch(X, y)
    assert model.history == 0
    B, yB = model.bv_inputs, model.bv_targets
    # Shorter lengthscales keep every BV entry: the rebuild is the exact GP on the BV set.
    kern, noise = SquaredExponentialARD(1.0, (0.15, 0.2)), 0.01
    rebuilt = model.with_hyperparameters(kern, noise)
    assert rebuilt.n_bv == len(B) and rebuilt.prior_mean == 1.0
    grid = np.random.default_rng(1).uniform(0, 1, (50, 2))
    exact = ExactGP(kern, noise, prior_mean=1.0).fit(B, yB)
    np.testing.assert_allclose(rebuilt.predict(grid)[0], exact.predict(grid)[0], rtol=1e-6, atol=1e-6)


# ------------------------------------------------------------- acceptance rules
def test_a_fit_whose_optimum_lies_beyond_a_bound_is_rejected_as_pinned_and_changes_nothing():
    X, y = _gp_draw(3, 80, 150.0)  # true sn2 = 0.05
    model = SparseOnlineGP(START, 0.3, capacity=100, prior_mean=0.0)
    model.update_batch(X, y + 7.0)
    model.reset_replacements()
    before = _state(model)
    box = np.array([[-3.0, 3.0], [1.0, 6.0], [1.0, 6.0], [np.log(0.5), 1.0]])  # sn2 >= 0.5: 10x the truth
    report = model.refit_hyperparameters(bounds=box)
    assert not report.accepted and report.reason == "pinned" and report.pinned == ("noise_var",)
    assert report.n_replayed == 0
    for a, b in zip(before, _state(model)):
        assert np.array_equal(a, b)
    # Independently: the fit sits on the bound and the LOO still rises towards smaller noise there.
    fit = report.hyperparameters_after
    assert np.log(fit.noise_var) == pytest.approx(box[3, 0], abs=PIN_TOL)
    centred = model.bv_targets - fit.prior_mean
    _, grad = loo_log_likelihood(model.bv_inputs, centred, fit.kernel, fit.noise_var)
    assert grad[-1] < 0.0
    assert report.improvement > 1.0  # rejected although it improves: pinning is decisive


def test_a_noise_that_runs_to_the_floor_of_the_default_box_is_rejected():
    # The issue-12 failure in miniature: on this draw (true sn2 0.05) LOO prefers interpolating
    # the data and drives sn2 to the box's floor, 0.3 e^-7 = 2.7e-4.
    X, y = _grid_draw(2)
    model = SparseOnlineGP(GRID_START, 0.3, capacity=100)
    model.update_batch(X, y)
    before = _state(model)
    report = model.refit_hyperparameters()
    assert report.reason == "pinned" and report.pinned == ("noise_var",)
    assert report.hyperparameters_after.noise_var == pytest.approx(0.3 * np.exp(-7.0), rel=PIN_TOL)
    for a, b in zip(before, _state(model)):
        assert np.array_equal(a, b)


def test_with_a_stated_noise_floor_a_fit_on_it_is_accepted_and_applied():
    # Exact samples (no noise): LOO wants sn2 -> 0 and stops on the floor. Stated as a floor, that
    # says "noise at most the floor": accepted, reported in at_floor, and applied.
    rng = np.random.default_rng(4)
    g = np.arange(9) * 15.0
    X = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + rng.uniform(-2, 2, (81, 2))
    truth = SquaredExponentialARD(2.0, (10.0, 15.0))
    y = 6.0 + np.linalg.cholesky(truth(X) + 1e-9 * np.eye(81)) @ rng.standard_normal(81)
    floor = 1e-3
    box = np.array([[-3.0, 3.0], [1.0, 5.0], [1.0, 5.0], [np.log(floor), 0.0]])
    for noise_floor, reason in ((False, "pinned"), (True, "accepted")):
        model = SparseOnlineGP(GRID_START, 0.3, capacity=100)
        model.update_batch(X, y)
        report = model.refit_hyperparameters(bounds=box, noise_floor=noise_floor)
        assert report.reason == reason
        assert report.hyperparameters_after.noise_var == pytest.approx(floor, rel=PIN_TOL)
    assert report.at_floor == ("noise_var",) and report.pinned == ()
    assert report.improvement > 1.0
    # Independently: at the floor the LOO still rises towards smaller noise (the optimum lies below it).
    fit = report.hyperparameters_after
    _, grad = loo_log_likelihood(X, y - fit.prior_mean, fit.kernel, fit.noise_var)
    assert grad[-1] < 0.0
    assert model.noise_var == pytest.approx(floor, rel=PIN_TOL) and model.kernel.signal_var == fit.signal_var


def test_a_floor_does_not_excuse_a_signal_variance_pressed_on_its_bound():
    X, y = _gp_draw(3, 80, 150.0)  # true sf2 = 2
    model = SparseOnlineGP(START, 0.3, capacity=100)
    model.update_batch(X, y)
    box = np.array([[-3.0, np.log(0.2)], [1.0, 6.0], [1.0, 6.0], [np.log(1e-3), 1.0]])  # sf2 <= 0.2
    report = model.refit_hyperparameters(bounds=box, noise_floor=True)
    assert report.reason == "pinned" and "signal_var" in report.pinned


def test_a_tied_mean_variance_lets_sf2_fall_below_the_fixed_terms_floor():
    # Start sb2 = sf2 = 30 where LOO finds sf2 ~ 4.3 (truth 2): with sb2 held at 30, learning keeps
    # sf2 >= 30 / 3 and the fit presses on that floor (refused); tied, sb2 follows sf2 down.
    X, y = _gp_draw(3, 80, 150.0)
    start = SquaredExponentialARD(30.0, (50.0, 50.0), mean_var=30.0)
    fixed = SparseOnlineGP(start, 0.3, capacity=100)
    fixed.update_batch(X, y)
    refused = fixed.refit_hyperparameters()
    assert refused.reason == "pinned" and refused.pinned == ("signal_var",)
    assert refused.hyperparameters_after.signal_var == pytest.approx(30.0 / MAX_MEAN_VAR_RATIO, rel=1e-3)
    tied = SparseOnlineGP(start, 0.3, capacity=100)
    tied.update_batch(X, y)
    fit_set = tied.bv_inputs, tied.bv_targets
    report = tied.refit_hyperparameters(tie_mean_var=True)
    assert report.accepted and report.pinned == ()
    assert tied.kernel.signal_var < 30.0 / MAX_MEAN_VAR_RATIO
    assert tied.kernel.mean_var == pytest.approx(tied.kernel.signal_var, rel=1e-12)  # the ratio kept
    # The judged objective is the LOO of the fit set at the fitted kernel (sb2 inside it).
    fit = report.hyperparameters_after
    assert report.objective_after == pytest.approx(
        loo_log_likelihood(fit_set[0], fit_set[1] - fit.prior_mean, fit.kernel, fit.noise_var)[0], rel=1e-10)


def test_a_parameter_fixed_by_equal_bounds_is_not_pinned():
    X, y = _gp_draw(3, 80, 150.0)
    model = SparseOnlineGP(START, 0.3, capacity=100)
    model.update_batch(X, y)
    box = np.array([[-3.0, 3.0], [1.0, 6.0], [1.0, 6.0], [np.log(0.05), np.log(0.05)]])
    report = model.refit_hyperparameters(bounds=box)
    assert report.pinned == () and report.accepted
    assert model.noise_var == pytest.approx(0.05, rel=1e-12)


def test_starting_at_the_optimum_is_rejected_as_not_improving():
    X, y = _grid_draw(0)
    centre = float(np.mean(y))
    opt, opt_noise, info = fit_hyperparameters(X, y - centre, GRID_START, 0.3)
    assert info["converged"]
    model = SparseOnlineGP(opt, opt_noise, capacity=100, prior_mean=centre)
    model.update_batch(X, y)
    assert model.n_bv == 81  # the fit set is every point, as for the optimum above
    before = _state(model)
    report = model.refit_hyperparameters()
    assert not report.accepted and report.reason == "not_improving" and report.pinned == ()
    assert 0.0 <= report.improvement < 1.0
    assert report.objective_before == pytest.approx(loo_log_likelihood(X, y - centre, opt, opt_noise)[0],
                                                    rel=1e-12)
    for a, b in zip(before, _state(model)):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("method, options", [("lbfgs", {}),
                                             ("gradient_ascent", {"learning_rate": 0.2, "max_iter": 300})])
def test_a_healthy_fit_is_accepted_and_improves_the_objective(method, options):
    X, y = _grid_draw(1)
    model = SparseOnlineGP(GRID_START, 0.3, capacity=100, prior_mean=0.0)
    model.update_batch(X, y)
    assert model.n_bv == 81
    model.update(X[0], y[0] + 0.1)  # a repeat sounding: projected, not in the BV set, kept by the replay
    assert model.n_bv == 81
    report = model.refit_hyperparameters(method=method, **options)
    assert report.accepted and report.reason == "accepted" and report.method == method
    assert report.objective_after > report.objective_before + 1.0
    # The same fit by hand: centre on the BV targets, fit from the same start, same method.
    centre = float(np.mean(y))
    kern, noise, info = fit_hyperparameters(X, y - centre, GRID_START, 0.3, method=method, **options)
    assert model.kernel == kern and model.noise_var == noise and model.prior_mean == centre
    assert report.objective_after == pytest.approx(loo_log_likelihood(X, y - centre, kern, noise)[0], rel=1e-12)
    assert report.hyperparameters_before.kernel == GRID_START and report.hyperparameters_before.prior_mean == 0.0
    assert report.n_fit == 81 and report.n_replayed == 82


def test_recentre_false_keeps_the_prior_mean_and_fits_the_residuals_from_it():
    X, y = _grid_draw(0)
    model = SparseOnlineGP(GRID_START, 0.3, capacity=100, prior_mean=5.0)
    model.update_batch(X, y)
    report = model.refit_hyperparameters(recentre=False)
    kern, noise, _ = fit_hyperparameters(X, y - 5.0, GRID_START, 0.3)
    assert report.accepted and model.prior_mean == 5.0 and report.hyperparameters_after.prior_mean == 5.0
    assert model.kernel == kern and model.noise_var == noise


def test_the_report_is_deterministic_json_ready_and_holds_no_wall_time():
    reports = []
    for _ in range(2):
        X, y = _stream(4, 300)
        model = SparseOnlineGP(SquaredExponentialARD(3.0, (0.6, 0.6)), 0.2, capacity=40)
        model.update_batch(X, y)
        reports.append(model.refit_hyperparameters())
    assert isinstance(reports[0], RefitReport) and reports[0] == reports[1]
    d = reports[0].to_dict()
    assert json.loads(json.dumps(d)) == d
    assert not any("time" in key or "wall" in key for key in d)
    assert set(d) >= {"accepted", "reason", "objective_before", "objective_after", "hyperparameters_before",
                      "hyperparameters_after", "pinned", "at_floor"}


def test_bad_refit_arguments_name_the_argument_and_change_nothing():
    X, y = _stream(3, 100)
    model = SparseOnlineGP(SquaredExponentialARD(3.0, (0.6, 0.6)), 0.2, capacity=40)
    model.update_batch(X, y)
    before = _state(model)
    for kwargs, name in [({"pin_tol": -1e-3}, "pin_tol"), ({"min_improvement": np.nan}, "min_improvement"),
                         ({"recentre": "yes"}, "recentre"), ({"method": "newton"}, "method"),
                         ({"bounds": [(0, 1)]}, "bounds")]:
        with pytest.raises(ValueError, match=name):
            model.refit_hyperparameters(**kwargs)
        for a, b in zip(before, _state(model)):
            assert np.array_equal(a, b), f"rejected call naming {name!r} changed the model"


def test_with_a_mean_term_no_fit_may_take_sf2_below_the_sogp_range():
    # Targets that barely vary: LOO wants sf2 far below sb2 / MAX_MEAN_VAR_RATIO = 2/3, so the
    # refit's box stops log sf2 there and the fit, pressed against it, is pinned.
    X, y = _grid_draw(0)
    y = 6.0 + 0.02 * (y - 6.0)
    kern = SquaredExponentialARD(1.0, (10.0, 15.0), mean_var=2.0)
    model = SparseOnlineGP(kern, 0.01, capacity=100)
    model.update_batch(X, y)
    report = model.refit_hyperparameters()
    assert report.reason == "pinned" and "signal_var" in report.pinned
    fit = report.hyperparameters_after
    assert fit.mean_var == 2.0 and fit.signal_var >= 2.0 / MAX_MEAN_VAR_RATIO
    SparseOnlineGP(fit.kernel, fit.noise_var)  # a valid SOGP, had it been accepted
    # Without the mean term the same data fit sf2 well below 2/3 (the floor above was binding).
    plain, _, _ = fit_hyperparameters(X, y - np.mean(y), SquaredExponentialARD(1.0, (10.0, 15.0)), 0.01)
    assert plain.signal_var < 0.1
    with pytest.raises(ValueError, match="bounds"):
        model.refit_hyperparameters(bounds=[(-5.0, -1.0), (1.0, 4.0), (1.0, 4.0), (-9.0, 0.0)])


def test_a_fit_whose_rebuild_breaks_down_is_refused_as_unstable_and_changes_nothing(monkeypatch):
    X, y = _gp_draw(3, 80, 150.0)
    model = SparseOnlineGP(START, 0.3, capacity=100)
    model.update_batch(X, y)
    before = _state(model)

    def broken(*args, **kwargs):
        raise SOGPBreakdown("state is no longer finite after ping 7")

    monkeypatch.setattr(model, "with_hyperparameters", broken)
    report = model.refit_hyperparameters()
    assert not report.accepted and report.reason == "unstable" and "ping 7" in report.message
    assert report.improvement > 1.0  # a fit that would have been accepted
    for a, b in zip(before, _state(model)):
        assert np.array_equal(a, b)


def test_an_update_that_overflows_the_state_raises_a_breakdown():
    model = SparseOnlineGP(SquaredExponentialARD(1.0, (1.0,)), 1e-3, capacity=5)
    model.update([0.0], 1.0)
    with pytest.raises(SOGPBreakdown, match="no longer finite after ping 1"):
        model.update([0.01], 1e308)  # a finite target whose innovation overflows alpha
