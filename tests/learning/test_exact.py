"""Exact GP against the textbook formulas with an explicit inverse."""

import numpy as np
import pytest

from learning import ExactGP, SquaredExponentialARD


def _data(seed, n=25):
    rng = np.random.default_rng(seed)
    X = rng.uniform(0, 100, (n, 2))
    y = 8.0 + 3.0 * np.sin(X[:, 0] / 20) + rng.normal(0, 0.3, n)
    return X, y, rng.uniform(0, 100, (15, 2))


def test_predictions_equal_explicit_inverse_formulas():
    X, y, Xs = _data(0)
    kern = SquaredExponentialARD(np.e**2, (25.0, 35.0))
    sn2 = np.exp(-2)
    gp = ExactGP(kern, sn2).fit(X, y)
    Kinv = np.linalg.inv(kern(X) + sn2 * np.eye(len(X)))
    Ks = kern(Xs, X)
    mean, var = gp.predict(Xs)
    cov = gp.predict_cov(Xs)
    np.testing.assert_allclose(mean, Ks @ Kinv @ y, rtol=1e-9)
    np.testing.assert_allclose(cov, kern(Xs) - Ks @ Kinv @ Ks.T, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(var, np.diag(cov), rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(gp.predict_mean(Xs), mean)  # the same mean, without the variance


def test_prior_mean_is_added_back_and_predicted_far_from_the_data():
    X, y, Xs = _data(1)
    kern = SquaredExponentialARD(4.0, (25.0, 35.0))
    b = 8.0
    gp = ExactGP(kern, 0.1, prior_mean=b).fit(X, y)
    assert gp.prior_mean == b
    Kinv = np.linalg.inv(kern(X) + 0.1 * np.eye(len(X)))
    np.testing.assert_allclose(gp.predict(Xs)[0], b + kern(Xs, X) @ Kinv @ (y - b), rtol=1e-9)
    # Covariance does not depend on the prior mean.
    np.testing.assert_allclose(gp.predict_cov(Xs), ExactGP(kern, 0.1).fit(X, y).predict_cov(Xs), rtol=1e-12)
    # 1 km (30+ lengthscales) from the data: the prior.
    mean, var = gp.predict(np.array([[1000.0, -1000.0]]))
    assert mean[0] == pytest.approx(b, abs=1e-12) and var[0] == pytest.approx(4.0, rel=1e-12)


def test_variance_shrinks_to_noise_level_at_repeated_points():
    # n copies of one point with noise sn2: the latent variance is sf2*sn2/(sn2 + n sf2).
    kern = SquaredExponentialARD(4.0, (10.0, 10.0))
    X = np.zeros((50, 2))
    gp = ExactGP(kern, 0.5).fit(X, np.ones(50))
    _, var = gp.predict(np.zeros((1, 2)))
    assert var[0] == pytest.approx(4.0 * 0.5 / (0.5 + 50 * 4.0), rel=1e-9)


def test_bad_input_names_the_argument():
    kern = SquaredExponentialARD(1.0, (1.0, 1.0))
    with pytest.raises(ValueError, match="noise_var"):
        ExactGP(kern, 0.0)
    with pytest.raises(ValueError, match="kernel"):
        ExactGP("rbf", 0.1)
    with pytest.raises(ValueError, match="prior_mean"):
        ExactGP(kern, 0.1, prior_mean=np.nan)
    gp = ExactGP(kern, 0.1)
    with pytest.raises(RuntimeError):
        gp.predict(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="y"):
        gp.fit(np.zeros((3, 2)), np.array([1.0, np.inf, 0.0]))
    with pytest.raises(ValueError, match="y"):
        gp.fit(np.zeros((3, 2)), np.zeros(4))
    with pytest.raises(ValueError, match="X"):
        gp.fit(np.zeros((3, 1)), np.zeros(3))


def _explicit_basis(X, y, Xs, se, sn2, b, sb2):
    """Rasmussen & Williams (2006) eq. 2.41: f = h(x) beta + g, h = 1, g ~ GP(0, se), beta ~ N(b, sb2);
    ``sb2=None`` is the vague limit B^-1 -> 0 (eq. 2.42, beta = the GLS estimate).
    Returns (mean, cov, beta_bar) with explicit inverses, independently of ExactGP."""
    Kinv = np.linalg.inv(se(X) + sn2 * np.eye(len(X)))
    Ks = se(X, Xs)
    H, Hs = np.ones((1, len(X))), np.ones((1, len(Xs)))
    B_inv = 0.0 if sb2 is None else 1.0 / sb2
    A = B_inv + H @ Kinv @ H.T
    beta = np.linalg.solve(A, H @ Kinv @ y + B_inv * b)
    mean = Hs.T @ beta + Ks.T @ Kinv @ (y - H.T @ beta)
    R = Hs - H @ Kinv @ Ks
    cov = se(Xs) - Ks.T @ Kinv @ Ks + R.T @ np.linalg.solve(A, R)
    return mean, cov, float(beta[0])


FAR = np.array([[1000.0, -1000.0]])  # 30+ lengthscales from every input


@pytest.mark.parametrize("sb2", [0.5, 4.0, 50.0])
def test_mean_var_is_the_explicit_constant_basis_with_a_gaussian_prior(sb2):
    X, y, Xs = _data(2)
    Xs = np.vstack((Xs, FAR))
    se, b = SquaredExponentialARD(4.0, (25.0, 35.0)), 3.0
    gp = ExactGP(SquaredExponentialARD(4.0, (25.0, 35.0), mean_var=sb2), 0.1, prior_mean=b).fit(X, y)
    mean_rw, cov_rw, beta = _explicit_basis(X, y, Xs, se, 0.1, b, sb2)
    mean, var = gp.predict(Xs)
    np.testing.assert_allclose(mean, mean_rw, rtol=1e-10)
    np.testing.assert_allclose(gp.predict_cov(Xs), cov_rw, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(var, np.diag(cov_rw), rtol=1e-9, atol=1e-11)
    # Far from the data: the posterior mean of the constant (between b and the data), not b.
    assert mean[-1] == pytest.approx(beta, rel=1e-10)
    assert abs(beta - b) > 1.0 and min(b, np.mean(y)) < beta < max(b, np.mean(y)) + 1.0


def test_large_mean_var_tends_to_the_generalised_least_squares_mean():
    X, y, Xs = _data(3)
    Xs = np.vstack((Xs, FAR))
    se = SquaredExponentialARD(4.0, (25.0, 35.0))
    mean_gls, cov_gls, beta_gls = _explicit_basis(X, y, Xs, se, 0.1, 0.0, None)
    # sb2 = 1e8 sf2: 1/sb2 moves the answer by ~1e-8; round-off in K (entries ~1e8) by ~1e-7.
    gp = ExactGP(SquaredExponentialARD(4.0, (25.0, 35.0), mean_var=4e8), 0.1, prior_mean=-20.0).fit(X, y)
    mean, var = gp.predict(Xs)
    np.testing.assert_allclose(mean, mean_gls, atol=1e-5)
    np.testing.assert_allclose(var, np.diag(cov_gls), atol=1e-5)
    assert mean[-1] == pytest.approx(beta_gls, abs=1e-5)  # the prior mean -20 is forgotten
