"""Sparse online GP against the exact GP, the paper's deletion/projection maths, and bad input."""

import numpy as np
import pytest

from learning import GAMMA_FLOOR, MAX_MEAN_VAR_RATIO, ExactGP, SparseOnlineGP, SquaredExponentialARD

KERNEL = SquaredExponentialARD(1.0, (0.15, 0.2))
NOISE = 0.01


def _field(X):
    """A smooth test field on the unit square."""
    return np.sin(4 * X[:, 0]) + np.cos(3 * X[:, 1]) + 0.5 * X[:, 0] * X[:, 1]


def _separated(rng, n, min_dist):
    """n points in the unit square at least min_dist apart (rejection sampling)."""
    pts = []
    while len(pts) < n:
        p = rng.uniform(0, 1, 2)
        if all(np.hypot(*(p - q)) >= min_dist for q in pts):
            pts.append(p)
    return np.array(pts)


def _order_in(model, X):
    """Index into X of each BV input of model (BV order is an implementation detail)."""
    B = model.bv_inputs
    idx = [int(np.argmin(np.abs(X - b).sum(axis=1))) for b in B]
    assert np.allclose(X[idx], B, rtol=0, atol=0)
    return np.array(idx)


def _state(model):
    """Everything a rejected call must leave alone, as arrays and ints."""
    return (model.alpha, model.C, model.Q, model.bv_inputs, model.bv_targets, model.n_updates,
            model.replacements, model.rejected_newcomers, model.removed_redundant, *model.replay_pings(),
            model.prior_mean, model.noise_var, model.kernel.log_params, model.kernel.mean_var)


@pytest.mark.parametrize("prior_mean, mean_var", [(0.0, 0.0), (3.7, 0.0), (3.7, 1.0), (-2.0, MAX_MEAN_VAR_RATIO)])
@pytest.mark.parametrize("perm_seed", [0, 1, 2, 3])
def test_equals_exact_gp_whatever_the_order(perm_seed, prior_mean, mean_var):
    rng = np.random.default_rng(42)
    X = rng.uniform(0, 1, (40, 2))
    y = _field(X) + rng.normal(0, 0.1, 40)
    Xs = np.vstack((rng.uniform(0, 1, (30, 2)), X[:5], [[30.0, -30.0]]))  # the last: far from all
    kern = SquaredExponentialARD(KERNEL.signal_var, KERNEL.lengthscales, mean_var=mean_var)
    # Precondition: every point keeps a residual given the others far above the novelty
    # floor, so with tolerance 0 all of them join (no projection, no removal).
    assert np.min(1.0 / np.diag(np.linalg.inv(kern(X)))) > 1e3 * GAMMA_FLOOR
    order = np.random.default_rng(perm_seed).permutation(40)
    sogp = SparseOnlineGP(kern, NOISE, capacity=100, novelty_tol=0.0, prior_mean=prior_mean)
    sogp.update_batch(X[order], y[order])
    exact = ExactGP(kern, NOISE, prior_mean=prior_mean).fit(X, y)
    assert sogp.prior_mean == exact.prior_mean == prior_mean
    assert sogp.n_bv == 40
    mean, var = sogp.predict(Xs)
    mean_ex, var_ex = exact.predict(Xs)
    np.testing.assert_allclose(mean, mean_ex, rtol=1e-6, atol=1e-6 * np.abs(mean_ex).max())
    np.testing.assert_allclose(var, var_ex, rtol=1e-6)
    np.testing.assert_allclose(sogp.predict_cov(Xs), exact.predict_cov(Xs), rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("mean_var", [1.0, MAX_MEAN_VAR_RATIO])
def test_far_from_the_data_the_mean_is_the_data_weighted_mean_not_the_prior_mean(mean_var):
    rng = np.random.default_rng(8)
    X = _separated(rng, 30, 0.12)
    y = 6.0 + _field(X) + rng.normal(0, 0.1, 30)
    b = 0.0
    kern = SquaredExponentialARD(KERNEL.signal_var, KERNEL.lengthscales, mean_var=mean_var)
    sogp = SparseOnlineGP(kern, NOISE, capacity=30, novelty_tol=0.0, prior_mean=b)
    sogp.update_batch(X, y)
    # The posterior of the constant, beta ~ N(b, sb2), from the SE-only kernel (R&W eq. 2.41):
    # precision 1/sb2 + 1^T Ky^-1 1, mean (1^T Ky^-1 y + b/sb2) / precision.
    Kinv = np.linalg.inv(KERNEL(X) + NOISE * np.eye(30))
    precision = 1.0 / mean_var + Kinv.sum()
    beta = (Kinv.sum(axis=0) @ y + b / mean_var) / precision
    mean, var = sogp.predict(np.array([[50.0, 50.0]]))  # 250+ lengthscales away
    assert mean[0] == pytest.approx(beta, rel=1e-8) and abs(mean[0] - b) > 5.0
    assert var[0] == pytest.approx(KERNEL.signal_var + 1.0 / precision, rel=1e-8)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_overflow_deletes_lowest_score_with_the_papers_re_update(seed):
    rng = np.random.default_rng(seed)
    cap = 15
    X = _separated(rng, cap + 1, 0.12)
    y = _field(X) + rng.normal(0, 0.1, cap + 1)
    model = SparseOnlineGP(KERNEL, NOISE, capacity=cap, novelty_tol=0.0)
    model.update_batch(X, y)
    assert model.n_bv == cap

    # Before deletion the state is the exact GP's on all cap + 1 points.
    K = KERNEL(X)
    Ky_inv = np.linalg.inv(K + NOISE * np.eye(cap + 1))
    alpha, C, Q = Ky_inv @ y, -Ky_inv, np.linalg.inv(K)
    scores = np.abs(alpha) / np.diag(Q)
    j = int(np.argmin(scores))
    # Deleting the newcomer (the last ping) is a rejection; deleting another entry, a replacement.
    assert (model.replacements, model.rejected_newcomers) == ((0, 1) if j == cap else (1, 0))
    keep = np.delete(np.arange(cap + 1), j)
    assert set(_order_in(model, X)) == set(keep)

    # Deleting j = projecting k(., x_j) onto the others: e = K_rr^-1 k_rj.
    e = np.linalg.solve(K[np.ix_(keep, keep)], K[keep, j])
    alpha_hat = alpha[keep] + alpha[j] * e
    Cj = C[keep, j]
    C_hat = C[np.ix_(keep, keep)] + np.outer(e, Cj) + np.outer(Cj, e) + C[j, j] * np.outer(e, e)
    pos = np.searchsorted(keep, _order_in(model, X))  # model's order within keep
    np.testing.assert_allclose(model.alpha, alpha_hat[pos], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(model.C, C_hat[np.ix_(pos, pos)], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(model.Q, np.linalg.inv(K[np.ix_(keep, keep)])[np.ix_(pos, pos)],
                               rtol=1e-7, atol=1e-9)


def _join_then_delete_lowest(alpha, C, Q, X, x, y):
    """The paper's recursion written out densely: join (x, y), then delete the lowest score.

    Returns the new (alpha, C, Q, X) and whether the deleted entry was the newcomer.
    """
    k = KERNEL(X, x[None])[:, 0]
    v = KERNEL.prior_var + k @ C @ k
    q, r = (y - alpha @ k) / (v + NOISE), -1.0 / (v + NOISE)
    e = Q @ k
    gamma = KERNEL.prior_var - k @ e
    s = np.r_[C @ k, 1.0]
    alpha = np.r_[alpha, 0.0] + q * s
    C = np.pad(C, (0, 1)) + r * np.outer(s, s)
    Q = np.pad(Q, (0, 1)) + np.outer(np.r_[e, -1.0], np.r_[e, -1.0]) / gamma
    X = np.vstack((X, x))
    j = int(np.argmin(np.abs(alpha) / np.diag(Q)))
    keep = np.delete(np.arange(len(alpha)), j)
    Qj, Cj, qj, cj = Q[keep, j], C[keep, j], Q[j, j], C[j, j]
    alpha = alpha[keep] - alpha[j] * Qj / qj
    C = C[np.ix_(keep, keep)] + cj * np.outer(Qj, Qj) / qj**2 - (np.outer(Qj, Cj) + np.outer(Cj, Qj)) / qj
    Q = Q[np.ix_(keep, keep)] - np.outer(Qj, Qj) / qj
    return alpha, C, Q, X[keep], j == len(keep)


def test_at_capacity_every_ping_follows_the_papers_join_and_delete():
    # A newcomer with the lowest score is not joined and deleted but projected (the same
    # maths, docs/learning.md): over a stream with both outcomes the state must stay the
    # dense recursion's, entry by entry.
    rng = np.random.default_rng(11)
    cap, n = 10, 60
    X = _separated(rng, cap + n, 0.1)
    y = _field(X) + rng.normal(0, 0.3, cap + n)
    model = SparseOnlineGP(KERNEL, NOISE, capacity=cap, novelty_tol=0.0)
    model.update_batch(X[:cap], y[:cap])
    Ky_inv = np.linalg.inv(KERNEL(X[:cap]) + NOISE * np.eye(cap))
    alpha, C, Q, B = Ky_inv @ y[:cap], -Ky_inv, np.linalg.inv(KERNEL(X[:cap])), X[:cap]
    rejected = 0
    for xi, yi in zip(X[cap:], y[cap:], strict=True):
        model.update(xi, yi)
        alpha, C, Q, B, newcomer = _join_then_delete_lowest(alpha, C, Q, B, xi, yi)
        rejected += newcomer
        order = [int(np.argmin(np.abs(B - b).sum(axis=1))) for b in model.bv_inputs]
        np.testing.assert_array_equal(B[order], model.bv_inputs)
        np.testing.assert_allclose(model.alpha, alpha[order], rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(model.C, C[np.ix_(order, order)], rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(model.Q, Q[np.ix_(order, order)], rtol=1e-7, atol=1e-7)
    assert model.removed_redundant == 0
    assert (model.rejected_newcomers, model.replacements) == (rejected, n - rejected)
    assert 0 < rejected < n  # both outcomes were exercised


def test_projected_update_is_the_bayes_update_of_the_bv_values():
    rng = np.random.default_rng(7)
    B = _separated(rng, 6, 0.35)
    yB = _field(B)
    model = SparseOnlineGP(KERNEL, NOISE, novelty_tol=0.5)
    model.update_batch(B, yB)
    assert model.n_bv == 6
    x = B[2] + np.array([0.03, -0.02])  # close to a BV: novelty far below half the prior
    y = 1.7
    mean_x, var_x = ExactGP(KERNEL, NOISE).fit(B, yB).predict(x[None])
    K = KERNEL(B)
    mu, Sigma = K @ model.alpha, K + K @ model.C @ K
    model.update(x, y)
    assert model.n_bv == 6 and np.array_equal(model.bv_inputs, B)
    # Moment matching with f(x) ~ a^T f_B, a = K^-1 k(B, x), and the exact moments of f(x).
    Sa = Sigma @ np.linalg.solve(K, KERNEL(B, x[None])[:, 0])
    denom = var_x[0] + NOISE
    np.testing.assert_allclose(K @ model.alpha, mu + Sa * (y - mean_x[0]) / denom, rtol=1e-9)
    np.testing.assert_allclose(K + K @ model.C @ K, Sigma - np.outer(Sa, Sa) / denom, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("b", [0.0, 9.5])
def test_empty_model_predicts_the_prior_and_one_ping_matches_the_scalar_posterior(b):
    model = SparseOnlineGP(SquaredExponentialARD(2.0, (1.0, 1.0)), 0.1, prior_mean=b)
    mean, var = model.predict(np.zeros((3, 2)))
    assert np.array_equal(mean, np.full(3, b)) and np.array_equal(var, np.full(3, 2.0))
    model.update([0.0, 0.0], 1.0)
    mean, var = model.predict(np.array([[0.0, 0.0], [40.0, -30.0]]))
    # One observation of f(0) ~ N(b, 2) with noise 0.1: mean b + (2/2.1)(1 - b), variance 2 * 0.1 / 2.1.
    assert mean[0] == pytest.approx(b + 2.0 / 2.1 * (1.0 - b), rel=1e-12)
    assert var[0] == pytest.approx(0.2 / 2.1, rel=1e-12)
    # 50 lengthscales away the data says nothing: the prior mean and variance.
    assert mean[1] == pytest.approx(b, abs=1e-12) and var[1] == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(ValueError, match="BV"):
        SparseOnlineGP(KERNEL, NOISE).refit_hyperparameters()


def _deletions(model):
    return model.replacements + model.rejected_newcomers + model.removed_redundant


def test_capacity_is_never_exceeded_and_replacements_are_counted():
    rng = np.random.default_rng(3)
    X = rng.uniform(0, 1, (600, 2))
    y = _field(X) + rng.normal(0, 0.1, 600)
    model = SparseOnlineGP(KERNEL, NOISE, capacity=20)
    sizes = []
    for xi, yi in zip(X, y, strict=True):
        before = (model.n_bv, _deletions(model))
        model.update(xi, yi)
        sizes.append(model.n_bv)
        # A ping adds at most one entry; every deletion is counted, in one of the three counters.
        grown = model.n_bv - before[0]
        deleted = _deletions(model) - before[1]
        assert grown + deleted in (0, 1)
    assert max(sizes) == 20
    assert model.replacements > 0 and model.rejected_newcomers > 0
    assert model.rho == pytest.approx(model.replacements / 20)
    Kb = KERNEL(model.bv_inputs)
    np.testing.assert_allclose(model.Q @ Kb, np.eye(20), atol=1e-7)
    cumulative = (model.rejected_newcomers, model.removed_redundant)
    model.reset_replacements()
    assert model.replacements == 0 and model.rho == 0.0
    assert (model.rejected_newcomers, model.removed_redundant) == cumulative


def test_dense_track_keeps_every_bv_residual_above_the_threshold():
    # Pings 1.5 m apart on a line, lengthscale 30 m: each join makes its neighbours
    # nearly redundant, so entries are removed long before the capacity is reached.
    kern = SquaredExponentialARD(50.0, (30.0, 30.0))
    t = np.arange(800) * 1.5
    X = np.column_stack((t % 150.0, 10.0 * (t // 150.0)))
    model = SparseOnlineGP(kern, 0.1, capacity=100, novelty_tol=1e-6)
    model.update_batch(X, np.sin(X[:, 0] / 20.0) + 0.1 * X[:, 1])
    # Below capacity only the conditioning rule removes entries, and they are not replacements.
    assert model.n_bv < 100 and model.removed_redundant > 0 and model.replacements == 0
    Kb = kern(model.bv_inputs)
    residual = 1.0 / np.diag(np.linalg.inv(Kb))  # each entry given all the others, independently
    assert residual.min() >= 1e-6 * kern.signal_var * (1 - 1e-6)
    # cond K(BV, BV) ~ 1e8 here, so Q is judged by its backward error: it must be the
    # inverse of a kernel matrix within 1e-6 relative of the true one.
    assert np.abs(np.linalg.inv(model.Q) - Kb).max() < 1e-6 * kern.signal_var


# Stated bounds: RMS of (SOGP mean - exact mean) over the map, relative to the spread of the
# exact mean, for 1500 noisy pings of a smooth field on a 120 m square (lengthscale 25 m).
@pytest.mark.parametrize("capacity, bound", [(50, 0.10), (100, 0.01)])
def test_error_against_exact_gp_under_capacity(capacity, bound):
    rng = np.random.default_rng(11)
    X = rng.uniform(0, 120, (1500, 2))
    f = 10 + 4 * np.sin(X[:, 0] / 25) * np.cos(X[:, 1] / 30) + 2 * np.cos((X[:, 0] + X[:, 1]) / 40)
    y = f + rng.normal(0, 0.3, 1500)
    kern = SquaredExponentialARD(16.0, (25.0, 25.0))
    grid = np.stack(np.meshgrid(np.linspace(0, 120, 40), np.linspace(0, 120, 40)), -1).reshape(-1, 2)
    mean_ex, _ = ExactGP(kern, 0.09).fit(X, y).predict(grid)
    model = SparseOnlineGP(kern, 0.09, capacity=capacity)
    model.update_batch(X, y)
    mean, var = model.predict(grid)
    assert model.n_bv <= capacity and model.replacements > 0
    assert np.sqrt(np.mean((mean - mean_ex) ** 2)) < bound * np.std(mean_ex)
    assert np.all(var <= kern.signal_var + 1e-9)


def test_same_stream_gives_identical_state():
    rng = np.random.default_rng(5)
    X = rng.uniform(0, 1, (300, 2))
    y = _field(X)
    runs = []
    for _ in range(2):
        model = SparseOnlineGP(KERNEL, NOISE, capacity=25, recondition_every=50)
        model.update_batch(X, y)
        runs.append(_state(model))
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a, b)


def test_bad_input_raises_naming_the_argument_and_changes_nothing():
    rng = np.random.default_rng(1)
    model = SparseOnlineGP(KERNEL, NOISE, capacity=10)
    model.update_batch(rng.uniform(0, 1, (30, 2)), rng.normal(size=30))
    before = _state(model)
    bad_rows = np.vstack((rng.uniform(0, 1, (3, 2)), [[np.nan, 0.5]]))
    calls = [
        ("x", lambda: model.update([np.nan, 0.1], 1.0)),
        ("x", lambda: model.update(np.array([0.1, np.inf]), 1.0)),  # a float64 array: the fast path
        ("x", lambda: model.update(np.array([0.1, 0.2, 0.3]), 1.0)),
        ("x", lambda: model.update([0.1, 0.2, 0.3], 1.0)),
        ("x", lambda: model.update([[0.1, 0.2]], 1.0)),
        ("y", lambda: model.update([0.1, 0.2], np.inf)),
        ("y", lambda: model.update([0.1, 0.2], np.nan)),
        ("y", lambda: model.update([0.1, 0.2], [1.0, 2.0])),
        ("X", lambda: model.update_batch(bad_rows, np.zeros(4))),
        ("y", lambda: model.update_batch(bad_rows[:3], np.zeros(4))),
        ("y", lambda: model.update_batch(bad_rows[:3], [0.0, np.inf, 1.0])),
        ("X", lambda: model.predict(np.zeros((3, 3)))),
        ("X", lambda: model.predict_cov(np.array([[0.0, np.inf]]))),
        ("noise_var", lambda: model.with_hyperparameters(KERNEL, 0.0)),
        ("prior_mean", lambda: model.with_hyperparameters(KERNEL, NOISE, prior_mean=np.nan)),
        ("kernel", lambda: model.with_hyperparameters(SquaredExponentialARD(1.0, (1.0,)), NOISE)),
    ]
    for name, call in calls:
        with pytest.raises(ValueError, match=name):
            call()
        for a, b in zip(before, _state(model), strict=True):
            assert np.array_equal(a, b), f"rejected call naming {name!r} changed the model"


@pytest.mark.parametrize("kwargs, name", [
    ({"noise_var": -1.0}, "noise_var"),
    ({"capacity": 0}, "capacity"),
    ({"capacity": 2.5}, "capacity"),
    ({"novelty_tol": -0.1}, "novelty_tol"),
    ({"novelty_tol": np.nan}, "novelty_tol"),
    ({"recondition_every": 0}, "recondition_every"),
    ({"history": -1}, "history"),
    ({"history": 10.0}, "history"),
    ({"kernel": "se"}, "kernel"),
    ({"prior_mean": np.nan}, "prior_mean"),
    ({"prior_mean": np.inf}, "prior_mean"),
    ({"kernel": SquaredExponentialARD(1.0, (0.15, 0.2), mean_var=MAX_MEAN_VAR_RATIO * (1 + 1e-12))}, "mean_var"),
])
def test_bad_construction_names_the_argument(kwargs, name):
    args = {"kernel": KERNEL, "noise_var": NOISE} | kwargs
    with pytest.raises(ValueError, match=name):
        SparseOnlineGP(**args)


@pytest.mark.slow
@pytest.mark.parametrize("novelty_tol, n, ratio", [(1e-6, 100_000, 0.0), (0.0, 30_000, 0.0),
                                                   (1e-6, 30_000, MAX_MEAN_VAR_RATIO)])
def test_many_updates_with_duplicates_stay_finite_and_conditioned(novelty_tol, n, ratio):
    """C and Q stay finite and well conditioned, also with the largest mean_var allowed (sb2 =
    ratio x sf2). Their symmetry is not tested: it holds by construction (only the upper
    triangle is stored and updated, and the ``C``/``Q`` properties return symmetrised copies)."""
    rng = np.random.default_rng(2024)
    kern = SquaredExponentialARD(np.e**4, (31.0, 37.0), mean_var=ratio * np.e**4)
    model = SparseOnlineGP(kern, np.exp(-2), capacity=100, novelty_tol=novelty_tol)
    fresh = rng.uniform(0, 170, (n, 2))
    kind = rng.integers(0, 3, n)  # 0 fresh point, 1 exact duplicate of a BV, 2 near duplicate
    offsets = rng.normal(0, 1, (n, 2)) * 10.0 ** rng.uniform(-7, 0, (n, 1))  # 0.1 um .. 1 m
    picks = rng.random(n)
    noise = rng.normal(0, 0.3, n)
    for i in range(n):
        x = fresh[i]
        if kind[i] and model.n_bv:
            b = model.bv_inputs[int(picks[i] * model.n_bv)]
            x = b if kind[i] == 1 else b + offsets[i]
        model.update(x, 10 + 4 * np.sin(x[0] / 25) * np.cos(x[1] / 30) + noise[i])
    alpha, C, Q, B = model.alpha, model.C, model.Q, model.bv_inputs
    assert model.n_bv <= 100
    assert np.all(np.isfinite(alpha)) and np.all(np.isfinite(C)) and np.all(np.isfinite(Q))
    Kb = kern(B)
    assert np.abs(np.linalg.inv(Q) - Kb).max() < 1e-6 * kern.prior_var  # Q: inverse of a nearby K
    # The implied posterior covariance of the BV values is positive semi-definite, and the
    # variance over the map, computed without the clamp, is non-negative and below the prior.
    assert np.linalg.eigvalsh(Kb + Kb @ C @ Kb).min() > -1e-8 * kern.prior_var
    grid = np.stack(np.meshgrid(np.linspace(0, 170, 50), np.linspace(0, 165, 50)), -1).reshape(-1, 2)
    Ks = kern(grid, B)
    raw_var = kern.prior_var + np.einsum("ij,ij->i", Ks @ C, Ks)
    assert raw_var.min() >= 0.0 and raw_var.max() <= kern.prior_var
    mean, _ = model.predict(grid)
    truth = 10 + 4 * np.sin(grid[:, 0] / 25) * np.cos(grid[:, 1] / 30)
    assert np.sqrt(np.mean((mean - truth) ** 2)) < 0.1


def test_a_deep_copy_continues_exactly_like_the_original():
    """The update works in preallocated buffers and scratch; a copy must own all of them (no
    attribute may be a view into another), so the two evolve independently and identically."""
    import copy

    rng = np.random.default_rng(12)
    X, y = rng.uniform(0, 1, (400, 2)), rng.normal(0, 1, 400)
    model = SparseOnlineGP(KERNEL, NOISE, capacity=20)
    model.update_batch(X[:200], y[:200])
    twin = copy.deepcopy(model)
    model.update_batch(X[200:], y[200:])
    assert not np.array_equal(model.alpha, twin.alpha) or model.n_bv != twin.n_bv  # the copy stood still
    twin.update_batch(X[200:], y[200:])
    assert model.replacements > 0 and model.n_bv == twin.n_bv == 20
    for a, b in zip(_state(model), _state(twin), strict=True):
        assert np.array_equal(a, b)
    np.testing.assert_array_equal(model.scores(), twin.scores())
