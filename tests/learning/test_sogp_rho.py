"""rho as the paper's Algorithm 2: which BV-set changes count as replacements, on hand-made cases.

Each case states the expected event from an independent computation (the exact GP's
alpha and K^-1 on the joined set, or residuals from an explicit inverse), then checks
the three counters.
"""

import numpy as np
import pytest

from learning import SparseOnlineGP, SquaredExponentialARD

KERNEL = SquaredExponentialARD(1.0, (1.0, 1.0))
NOISE = 0.01
B = 5.0  # prior mean
THREE = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])  # three lengthscales apart: all join


def _counters(model):
    return model.replacements, model.rejected_newcomers, model.removed_redundant


def _full(y3):
    model = SparseOnlineGP(KERNEL, NOISE, capacity=3, novelty_tol=1e-6, prior_mean=B)
    model.update_batch(THREE, y3)
    assert model.n_bv == 3 and _counters(model) == (0, 0, 0)  # filling up counts nothing
    return model


def _lowest_score_after_join(X, y):
    """Index of the lowest |alpha_i| / [K^-1]_ii when every row of X is a BV (exact GP state)."""
    K = KERNEL(X)
    alpha = np.linalg.solve(K + NOISE * np.eye(len(X)), y - B)
    return int(np.argmin(np.abs(alpha) / np.diag(np.linalg.inv(K))))


def test_a_ping_at_the_prior_mean_far_from_the_set_is_rejected_not_a_replacement():
    model = _full(B + np.array([1.0, -2.0, 1.5]))
    before = model.bv_inputs
    far = np.array([40.0, 40.0])  # 40 lengthscales away: the model predicts the prior mean there
    model.update(far, B)
    # It joins (novel) with alpha = 0, so its own score is 0: it is deleted at once.
    assert _lowest_score_after_join(np.vstack((THREE, far)), np.r_[B + np.array([1.0, -2.0, 1.5]), B]) == 3
    assert np.array_equal(model.bv_inputs, before)
    assert _counters(model) == (0, 1, 0) and model.rho == 0.0


def test_a_far_surprising_ping_replaces_an_old_bv():
    y3 = B + np.array([0.2, -0.1, 0.05])  # old entries barely informative
    model = _full(y3)
    far, y_far = np.array([40.0, 40.0]), B + 10.0
    model.update(far, y_far)
    j = _lowest_score_after_join(np.vstack((THREE, far)), np.r_[y3, y_far])
    assert j != 3
    kept = np.delete(np.vstack((THREE, far)), j, axis=0)
    assert sorted(map(tuple, model.bv_inputs)) == sorted(map(tuple, kept))
    assert _counters(model) == (1, 0, 0) and model.rho == pytest.approx(1 / 3)
    model.reset_replacements()
    assert _counters(model) == (0, 0, 0)


def test_a_near_duplicate_triggers_a_conditioning_removal_counted_only_as_redundant():
    tol = 1e-3
    X = np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]])  # the middle is interpolated by its neighbours
    residual = 1.0 / np.diag(np.linalg.inv(KERNEL(X)))  # each point given the other two
    threshold = tol * KERNEL.signal_var
    assert residual[2] > threshold > residual[1]  # the newcomer is novel; it makes the middle redundant
    model = SparseOnlineGP(KERNEL, NOISE, capacity=10, novelty_tol=tol, prior_mean=B)
    model.update_batch(X[:2], [B + 1.0, B + 1.1])
    assert model.n_bv == 2 and _counters(model) == (0, 0, 0)
    model.update(X[2], B + 1.2)
    assert sorted(map(tuple, model.bv_inputs)) == [(-0.2, 0.0), (0.2, 0.0)]  # the middle went
    assert _counters(model) == (0, 0, 1) and model.rho == 0.0
    model.reset_replacements()
    assert model.removed_redundant == 1  # cumulative


def test_below_capacity_nothing_counts():
    rng = np.random.default_rng(0)
    X = np.column_stack((np.arange(12) * 3.0, rng.uniform(0, 1, 12)))  # 3 lengthscales apart
    model = SparseOnlineGP(KERNEL, NOISE, capacity=20, prior_mean=B)
    model.update_batch(X, B + rng.normal(0, 1, 12))
    assert model.n_bv == 12 and _counters(model) == (0, 0, 0) and model.rho == 0.0
