"""SE-ARD kernel: values against the formula, log-space parameters, derivatives, bad input."""

import numpy as np
import pytest

from learning import SquaredExponentialARD


def _formula(X1, X2, sf2, lengths):
    """k(x, x') by the paper's formula, one pair at a time."""
    M = np.diag(1.0 / np.asarray(lengths) ** 2)
    return np.array([[sf2 * np.exp(-0.5 * (a - b) @ M @ (a - b)) for b in X2] for a in X1])


def test_matrix_matches_formula_and_is_symmetric():
    rng = np.random.default_rng(1)
    X1, X2 = rng.uniform(-50, 50, (7, 2)), rng.uniform(-50, 50, (5, 2))
    kern = SquaredExponentialARD(np.e**4, (31.0, 37.0))
    np.testing.assert_allclose(kern(X1, X2), _formula(X1, X2, np.e**4, (31, 37)), rtol=1e-13)
    K = kern(X1)
    assert np.array_equal(K, K.T)
    np.testing.assert_allclose(np.diag(K), kern.diag(X1), rtol=1e-15)


def test_mean_var_adds_a_constant_to_every_entry_and_nothing_at_zero():
    rng = np.random.default_rng(5)
    X1, X2 = rng.uniform(-50, 50, (7, 2)), rng.uniform(-50, 50, (5, 2))
    plain = SquaredExponentialARD(2.0, (31.0, 37.0))
    kern = SquaredExponentialARD(2.0, (31.0, 37.0), mean_var=3.5)
    np.testing.assert_allclose(kern(X1, X2), _formula(X1, X2, 2.0, (31, 37)) + 3.5, rtol=1e-13)
    np.testing.assert_allclose(kern.diag(X1), np.full(7, 5.5), rtol=1e-15)
    assert kern.prior_var == 5.5 and kern.mean_var == 3.5 and kern.signal_var == 2.0
    out = np.empty(7)
    np.testing.assert_allclose(kern.vector(X1, X2[0], out), kern(X1, X2[:1])[:, 0], rtol=1e-14)
    # mean_var = 0 is the plain kernel, bit for bit, and equal to it.
    zero = SquaredExponentialARD(2.0, (31.0, 37.0), mean_var=0.0)
    assert np.array_equal(zero(X1, X2), plain(X1, X2)) and zero == plain and hash(zero) == hash(plain)
    assert kern != plain
    assert SquaredExponentialARD.from_log_params(kern.log_params, mean_var=3.5).mean_var == 3.5


def test_far_from_origin_loses_no_precision():
    # UTM-like coordinates: a formula expanding |a|^2 + |b|^2 - 2ab would cancel catastrophically.
    rng = np.random.default_rng(2)
    X = rng.uniform(0, 100, (6, 2))
    kern = SquaredExponentialARD(2.0, (30.0, 40.0))
    np.testing.assert_allclose(kern(X + 4.0e6), kern(X), rtol=1e-9)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_matrix_with_one_or_two_columns_is_cdists_matrix_bit_for_bit(dim):
    """The axis-by-axis path for one or two columns (and none) gives the doubles of the cdist
    path it replaces, near and far from the origin; three columns take cdist itself."""
    from scipy.spatial.distance import cdist

    rng = np.random.default_rng(dim)
    k = SquaredExponentialARD(3.7, rng.uniform(0.5, 40.0, dim), mean_var=0.9)
    inv_l = 1.0 / np.asarray(k.lengthscales)
    for offset in (0.0, 4e6):
        X1 = offset + rng.uniform(-200.0, 200.0, (5000, dim))
        for m in (0, 1, 2, 3):
            X2 = offset + rng.uniform(-200.0, 200.0, (m, dim))
            expected = 3.7 * np.exp(-0.5 * cdist(X1 * inv_l, X2 * inv_l, "sqeuclidean")) + 0.9
            assert np.array_equal(k.matrix(X1, X2), expected), (offset, m)


def test_vector_equals_matrix_column():
    rng = np.random.default_rng(3)
    X, x = rng.uniform(0, 10, (9, 3)), rng.uniform(0, 10, 3)
    kern = SquaredExponentialARD(1.5, (1.0, 2.0, 3.0))
    out = np.empty(9)
    np.testing.assert_allclose(kern.vector(X, x, out), kern(X, x[None, :])[:, 0], rtol=1e-14)
    # The SOGP's way: Fortran-ordered rows of a larger buffer and a scratch array give the same bits.
    buffer, scratch, into = np.zeros((12, 3), order="F"), np.zeros((12, 3), order="F"), np.zeros(12)
    buffer[:9] = X
    got = kern.vector(buffer[:9], x, into[:9], scratch=scratch[:9])
    assert got.base is into and np.array_equal(into[:9], out) and not into[9:].any()
    # A strided ``out`` (BLAS works on a copy) is still filled, and only where it points.
    wide = np.zeros(18)
    kern.vector(X, x, wide[::2])
    assert np.array_equal(wide[::2], out) and not wide[1::2].any()
    # The differences are formed directly: UTM-like coordinates lose nothing.
    far = kern.vector(X + 4.0e6, x + 4.0e6, np.empty(9))
    np.testing.assert_allclose(far, out, rtol=1e-9)


def test_log_params_round_trip():
    kern = SquaredExponentialARD(np.e**4, (31.0, 37.0))
    np.testing.assert_allclose(kern.log_params, [4.0, np.log(31.0), np.log(37.0)], rtol=1e-15)
    back = SquaredExponentialARD.from_log_params(kern.log_params)
    np.testing.assert_allclose(back.lengthscales, kern.lengthscales, rtol=1e-14)
    assert back.signal_var == pytest.approx(kern.signal_var, rel=1e-14)


@pytest.mark.parametrize("mean_var", [0.0, 2.5])
def test_log_param_gradients_match_central_differences(mean_var):
    rng = np.random.default_rng(4)
    X = rng.uniform(0, 3, (6, 2))
    theta = np.array([0.3, -0.2, 0.5])
    kern = SquaredExponentialARD.from_log_params(theta, mean_var)
    K, grads = kern.log_param_gradients(X)
    np.testing.assert_allclose(K, kern(X), rtol=1e-15)
    h = 1e-6
    for j, dK in enumerate(grads):
        step = h * np.eye(3)[j]
        fd = (SquaredExponentialARD.from_log_params(theta + step, mean_var)(X)
              - SquaredExponentialARD.from_log_params(theta - step, mean_var)(X)) / (2 * h)
        np.testing.assert_allclose(dK, fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("signal_var, lengths, name", [
    (0.0, (1.0, 1.0), "signal_var"),
    (-1.0, (1.0, 1.0), "signal_var"),
    (np.nan, (1.0, 1.0), "signal_var"),
    (1.0, (1.0, 0.0), "lengthscales"),
    (1.0, (1.0, np.inf), "lengthscales"),
    (1.0, (), "lengthscales"),
    (1.0, [[1.0]], "lengthscales"),
])
def test_bad_hyperparameters_name_the_argument(signal_var, lengths, name):
    with pytest.raises(ValueError, match=name):
        SquaredExponentialARD(signal_var, lengths)


@pytest.mark.parametrize("mean_var", [-1e-9, np.nan, np.inf, None, (1.0,)])
def test_bad_mean_var_names_the_argument(mean_var):
    with pytest.raises(ValueError, match="mean_var"):
        SquaredExponentialARD(1.0, (1.0, 1.0), mean_var=mean_var)


def test_bad_inputs_name_the_argument():
    kern = SquaredExponentialARD(1.0, (1.0, 1.0))
    with pytest.raises(ValueError, match="X1"):
        kern(np.ones((3, 3)))
    with pytest.raises(ValueError, match="X2"):
        kern(np.ones((3, 2)), np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="X"):
        kern.diag(np.ones(2))
