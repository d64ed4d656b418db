"""LOO-CV: partitioned inverse vs brute-force refits, analytic vs numeric gradient, fitting."""

import numpy as np
import pytest

from learning import ExactGP, SquaredExponentialARD, fit_hyperparameters, loo_log_likelihood

THETA = np.array([np.log(2.0), np.log(20.0), np.log(35.0), np.log(0.05)])  # [sf2, l1, l2, sn2]


def _split(theta, mean_var=0.0):
    return SquaredExponentialARD.from_log_params(theta[:-1], mean_var), float(np.exp(theta[-1]))


def _gp_draw(seed, n, side, theta=THETA):
    """n inputs uniform on [0, side]^2 and targets drawn from the GP with hyperparameters theta."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0, side, (n, 2))
    kern, sn2 = _split(theta)
    y = np.linalg.cholesky(kern(X) + sn2 * np.eye(n)) @ rng.standard_normal(n)
    return X, y


def _brute_force_loo(X, y, kern, sn2):
    total = 0.0
    for i in range(len(X)):
        keep = np.arange(len(X)) != i
        mean, var = ExactGP(kern, sn2).fit(X[keep], y[keep]).predict(X[i : i + 1])
        var_y = var[0] + sn2  # predictive variance of the held-out target
        total += -0.5 * np.log(2 * np.pi * var_y) - 0.5 * (y[i] - mean[0]) ** 2 / var_y
    return total


@pytest.mark.parametrize("mean_var", [0.0, 3.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_partitioned_inverse_equals_brute_force_refits(seed, mean_var):
    X, y = _gp_draw(seed, 30, 100.0)
    y = y + 1.5  # off zero, so the constant term has something to explain
    theta = THETA + np.random.default_rng(seed + 10).normal(0, 0.5, THETA.size)  # not the truth
    kern, sn2 = _split(theta, mean_var)
    value, _ = loo_log_likelihood(X, y, kern, sn2)
    assert value == pytest.approx(_brute_force_loo(X, y, kern, sn2), rel=1e-8)


@pytest.mark.parametrize("mean_var", [0.0, 3.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_equals_central_differences(seed, mean_var):
    X, y = _gp_draw(seed, 40, 100.0)
    y = y + 1.5
    theta = THETA + np.random.default_rng(seed + 20).normal(0, 0.5, THETA.size)
    _, grad = loo_log_likelihood(X, y, *_split(theta, mean_var))
    h = 1e-5
    fd = np.array([(loo_log_likelihood(X, y, *_split(theta + h * e, mean_var))[0]
                    - loo_log_likelihood(X, y, *_split(theta - h * e, mean_var))[0]) / (2 * h)
                   for e in np.eye(theta.size)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7 * np.linalg.norm(fd))


@pytest.mark.parametrize("seed", [0, 1])
def test_tied_mean_var_gradient_equals_central_differences_of_the_tied_objective(seed):
    # Tied: sb2 = r sf2 with r held, so moving log sf2 moves sb2 too; the finite differences
    # rebuild the kernel with sb2 = r exp(theta_0) at every probe, independently of the code path.
    X, y = _gp_draw(seed, 40, 100.0)
    y = y + 1.5
    ratio = 0.25
    theta = THETA + np.random.default_rng(seed + 30).normal(0, 0.5, THETA.size)

    def value(t):
        return loo_log_likelihood(X, y, *_split(t, ratio * np.exp(t[0])))[0]

    _, grad = loo_log_likelihood(X, y, *_split(theta, ratio * np.exp(theta[0])), tie_mean_var=True)
    h = 1e-5
    fd = np.array([(value(theta + h * e) - value(theta - h * e)) / (2 * h) for e in np.eye(theta.size)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7 * np.linalg.norm(fd))
    # Chain rule: tied d/dlog sf2 = untied d/dlog sf2 + sb2 dL/dsb2 (dL/dlog sb2 by differences).
    sb2 = ratio * np.exp(theta[0])
    _, untied = loo_log_likelihood(X, y, *_split(theta, sb2))
    d_log_sb2 = (loo_log_likelihood(X, y, *_split(theta, sb2 * np.exp(h)))[0]
                 - loo_log_likelihood(X, y, *_split(theta, sb2 * np.exp(-h)))[0]) / (2 * h)
    assert grad[0] - untied[0] == pytest.approx(d_log_sb2, rel=1e-4, abs=1e-8)
    np.testing.assert_allclose(untied[1:], grad[1:], rtol=1e-12)


def test_a_tied_fit_keeps_the_ratio_and_maximises_the_tied_objective():
    X, y = _gp_draw(8, 60, 150.0)
    y = y + 4.0
    start = SquaredExponentialARD(1.0, (30.0, 30.0), mean_var=0.25)
    kern, sn2, info = fit_hyperparameters(X, y, start, 0.1, tie_mean_var=True)
    assert kern.mean_var == pytest.approx(0.25 * kern.signal_var, rel=1e-12)
    assert info["converged"] and info["loo"] > info["loo_initial"]
    # At the optimum the tied gradient vanishes (interior point), the untied one need not.
    _, grad = loo_log_likelihood(X, y, kern, sn2, tie_mean_var=True)
    assert np.max(np.abs(grad)) < 1e-3 * X.shape[0]
    with pytest.raises(ValueError, match="tie_mean_var"):
        fit_hyperparameters(X, y, start, 0.1, tie_mean_var=1)


def test_mean_var_is_held_fixed_by_the_fit_and_changes_the_objective():
    X, y = _gp_draw(8, 60, 150.0)
    y = y + 4.0
    start = SquaredExponentialARD(1.0, (30.0, 30.0), mean_var=9.0)
    kern, _, info = fit_hyperparameters(X, y, start, 0.1)
    assert kern.mean_var == 9.0 and info["loo"] > info["loo_initial"]
    # A mean 4 away from 0 is far likelier under a prior that allows it.
    plain = SquaredExponentialARD(1.0, (30.0, 30.0))
    assert loo_log_likelihood(X, y, start, 0.1)[0] > loo_log_likelihood(X, y, plain, 0.1)[0]


# Stated tolerance on |log estimate - log truth| for n = 300 GP draws on a 400 m square
# (about 15 x 10 lengthscales): sf2 is the least identified (few independent patches).
RECOVERY_TOL = np.array([0.8, 0.25, 0.25, 0.5])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_fit_recovers_known_hyperparameters(seed):
    X, y = _gp_draw(seed, 300, 400.0)
    kern, sn2, info = fit_hyperparameters(X, y, SquaredExponentialARD(1.0, (50.0, 50.0)), 0.2)
    err = np.abs(np.concatenate((kern.log_params, [np.log(sn2)])) - THETA)
    assert np.all(err < RECOVERY_TOL), f"log errors {err} exceed {RECOVERY_TOL}"
    assert info["loo"] > info["loo_initial"]


def test_gradient_ascent_approaches_lbfgs_optimum():
    X, y = _gp_draw(5, 80, 150.0)
    start = (SquaredExponentialARD(1.0, (30.0, 30.0)), 0.1)
    k_lb, sn_lb, info_lb = fit_hyperparameters(X, y, *start)
    k_ga, sn_ga, info_ga = fit_hyperparameters(X, y, *start, method="gradient_ascent",
                                               learning_rate=0.2, max_iter=3000)
    assert info_lb["converged"]
    assert info_ga["loo"] > info_ga["loo_initial"]
    # The paper's fixed-step ascent gets within 0.1% of the optimum's LOO value.
    assert info_ga["loo"] == pytest.approx(info_lb["loo"], rel=1e-3)
    assert info_lb["loo"] >= info_ga["loo"] - 1e-6


def test_bounds_are_respected():
    X, y = _gp_draw(6, 60, 150.0)
    box = np.array([[0.0, 0.5], [3.0, 3.2], [3.0, 3.2], [-3.0, -2.5]])
    kern, sn2, _ = fit_hyperparameters(X, y, SquaredExponentialARD(1.0, (30.0, 30.0)), 0.1, bounds=box)
    theta = np.concatenate((kern.log_params, [np.log(sn2)]))
    assert np.all(theta >= box[:, 0] - 1e-12) and np.all(theta <= box[:, 1] + 1e-12)


def test_bad_input_names_the_argument():
    X, y = _gp_draw(7, 10, 50.0)
    kern, sn2 = _split(THETA)
    with pytest.raises(ValueError, match="noise_var"):
        loo_log_likelihood(X, y, kern, -1.0)
    with pytest.raises(ValueError, match="y"):
        loo_log_likelihood(X, np.where(np.arange(10) == 3, np.nan, y), kern, sn2)
    with pytest.raises(ValueError, match="X"):
        loo_log_likelihood(X[:1], y[:1], kern, sn2)
    with pytest.raises(ValueError, match="X"):
        loo_log_likelihood(X[:, :1], y, kern, sn2)
    with pytest.raises(ValueError, match="method"):
        fit_hyperparameters(X, y, kern, sn2, method="newton")
    with pytest.raises(ValueError, match="bounds"):
        fit_hyperparameters(X, y, kern, sn2, bounds=[(0, 1)])
    with pytest.raises(ValueError, match="learning_rate"):
        fit_hyperparameters(X, y, kern, sn2, method="gradient_ascent", learning_rate=0.0)
    with pytest.raises(ValueError, match="max_iter"):
        fit_hyperparameters(X, y, kern, sn2, max_iter=0)
