"""Squared-exponential ARD covariance (paper section 3.1, without the noise term), plus a constant.

    k(x, x') = sf2 * exp(-0.5 * (x - x')^T diag(l)^-2 (x - x')) + sb2

Inputs are in whatever unit the caller uses (the mission: metres, ENU), and the
lengthscales ``l`` share it; ``sf2`` and ``sb2`` are in target units squared (m^2
for depth). The observation noise sn2 is kept out of the kernel and belongs to
the models, so that ``k`` is the covariance of the latent field only.

``sb2`` (``mean_var``, default 0: the paper's kernel) is the prior variance of an
unknown constant mean: f = b + beta + g with beta ~ N(0, sb2) and g ~ GP(0, SE),
marginalised over beta, is the GP with this kernel (Rasmussen & Williams 2006,
section 2.7). It lets the data pull the far-field mean towards their own
(weighted) mean instead of the fixed ``prior_mean`` b. It is a fixed modelling
choice, not a fitted hyperparameter.

Hyperparameters are also exposed in log space, as the paper optimises them:
``log_params = [log sf2, log l_1, ..., log l_d]`` (sb2 is not among them).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import blas
from scipy.spatial.distance import cdist

from . import _checks


class SquaredExponentialARD:
    """Immutable SE-ARD kernel with signal variance ``signal_var``, per-axis ``lengthscales``
    and the prior variance ``mean_var`` (>= 0) of a constant mean, added to every entry."""

    __slots__ = ("_signal_var", "_lengthscales", "_inv_l", "_mean_var", "_log_signal_var", "_half_inv_l2")

    def __init__(self, signal_var, lengthscales, mean_var=0.0):
        self._signal_var = _checks.scalar(signal_var, "signal_var", positive=True)
        lengths = _checks.finite_array(lengthscales, "lengthscales", ndim=1)
        if lengths.size == 0 or np.any(lengths <= 0.0):
            raise ValueError(f"lengthscales must be a non-empty 1-D array of values > 0, got {lengths!r}")
        self._mean_var = _checks.scalar(mean_var, "mean_var")
        if self._mean_var < 0.0:
            raise ValueError(f"mean_var must be >= 0, got {self._mean_var!r}")
        lengths.setflags(write=False)
        self._lengthscales = lengths
        self._inv_l = 1.0 / lengths
        self._log_signal_var = float(np.log(self._signal_var))  # for ``vector``
        self._half_inv_l2 = 0.5 * self._inv_l**2

    @classmethod
    def from_log_params(cls, log_params, mean_var=0.0) -> "SquaredExponentialARD":
        """Kernel from ``[log sf2, log l_1, ..., log l_d]`` and a (linear) ``mean_var``."""
        theta = _checks.finite_array(log_params, "log_params", ndim=1)
        if theta.size < 2:
            raise ValueError(f"log_params needs [log sf2, log l_1, ...] (>= 2 values), got {theta.size}")
        return cls(np.exp(theta[0]), np.exp(theta[1:]), mean_var)

    @property
    def signal_var(self) -> float:
        """Prior variance sf2 of the SE part of the latent field [target units^2]."""
        return self._signal_var

    @property
    def mean_var(self) -> float:
        """Prior variance sb2 of the constant mean [target units^2] (0: the mean is known)."""
        return self._mean_var

    @property
    def prior_var(self) -> float:
        """k(x, x) = sf2 + sb2: the prior variance of f at any point [target units^2]."""
        return self._signal_var + self._mean_var

    @property
    def lengthscales(self) -> np.ndarray:
        """Lengthscales l (d,), read-only, in input units."""
        return self._lengthscales

    @property
    def input_dim(self) -> int:
        return self._lengthscales.size

    @property
    def log_params(self) -> np.ndarray:
        """``[log sf2, log l_1, ..., log l_d]`` (a new array)."""
        return np.concatenate(([np.log(self._signal_var)], np.log(self._lengthscales)))

    def __call__(self, X1, X2=None) -> np.ndarray:
        """Covariance matrix K(X1, X2), shape (n1, n2); ``X2`` defaults to ``X1``."""
        X1 = _checks.inputs(X1, "X1", self.input_dim)
        X2 = X1 if X2 is None else _checks.inputs(X2, "X2", self.input_dim)
        return self.matrix(X1, X2)

    def diag(self, X) -> np.ndarray:
        """k(x, x) for each row of ``X``: sf2 + sb2 everywhere, shape (n,)."""
        X = _checks.inputs(X, "X", self.input_dim)
        return np.full(X.shape[0], self.prior_var)

    def matrix(self, X1: np.ndarray, X2: np.ndarray) -> np.ndarray:
        """K(X1, X2) for already-checked float arrays (the models' inner loop).

        The differences are formed directly (by cdist, or axis by axis for one or two
        columns), so points far from the origin (e.g. UTM metres) lose no precision to
        cancellation.
        """
        K = self._se_matrix(X1, X2)
        if self._mean_var:  # skipped at 0, so the paper's kernel is computed as it always was
            K += self._mean_var
        return K

    def _se_matrix(self, X1: np.ndarray, X2: np.ndarray) -> np.ndarray:
        """The SE part sf2 exp(-0.5 d^2) of K(X1, X2)."""
        A, B = X1 * self._inv_l, X2 * self._inv_l
        # cdist costs ~30 ns a row of X1 whatever X2 holds: for one or two columns (a map
        # scorer's changed BV inputs over ~10^4 nodes) the same sums in the same order, by axis,
        # are ~9x cheaper and the same doubles (tested)
        d2 = _squared_distances(A, B) if B.shape[0] <= 2 else cdist(A, B, "sqeuclidean")
        return self._signal_var * np.exp(-0.5 * d2)

    def vector(self, X: np.ndarray, x: np.ndarray, out: np.ndarray, scratch: np.ndarray | None = None) -> np.ndarray:
        """k(X_i, x) for checked (n, d) ``X`` and (d,) ``x``, written into ``out`` (n,).

        The per-ping SOGP update calls this with its preallocated buffers, so it
        allocates nothing: ``X`` and the (n, d) ``scratch`` Fortran-ordered, ``out``
        contiguous. Its cost is numpy's per-call overhead, so it is five calls: the
        differences and their squares (formed directly, as ``matrix`` does: no
        cancellation far from the origin), log sf2 - sum_k (x_ik - x_k)^2 / (2 l_k^2)
        by one BLAS gemv into ``out`` filled with log sf2, and exp (plus sb2 if set).
        """
        diff = np.subtract(X, x, out=scratch)
        np.square(diff, out=diff)
        out.fill(self._log_signal_var)
        exponent = blas.dgemv(-1.0, diff, self._half_inv_l2, beta=1.0, y=out, overwrite_y=1)
        if exponent is not out:  # f2py worked on a copy (``out`` not contiguous)
            out[:] = exponent
        np.exp(out, out=out)
        if self._mean_var:
            out += self._mean_var
        return out

    def log_param_gradients(self, X: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """K(X, X) and its derivatives wrt ``log_params``, for checked (n, d) ``X``.

        With K_se the SE part: dK/dlog sf2 = K_se;  dK/dlog l_k = K_se * (x_k - x'_k)^2 / l_k^2
        (sb2 is a constant: it enters K, not the derivatives).
        Returns (K, [dK/dlog sf2, dK/dlog l_1, ...]); with sb2 = 0, K is the array dK/dlog sf2.
        """
        K_se = self._se_matrix(X, X)
        grads = [K_se]
        for k in range(self.input_dim):
            col = X[:, k : k + 1] * self._inv_l[k]
            grads.append(K_se * cdist(col, col, "sqeuclidean"))
        return (K_se + self._mean_var if self._mean_var else K_se), grads

    def __eq__(self, other) -> bool:
        if not isinstance(other, SquaredExponentialARD):
            return NotImplemented
        return (self._signal_var == other._signal_var and self._mean_var == other._mean_var
                and np.array_equal(self._lengthscales, other._lengthscales))

    def __hash__(self) -> int:
        return hash((self._signal_var, self._mean_var, self._lengthscales.tobytes()))

    def __repr__(self) -> str:
        return (f"SquaredExponentialARD(signal_var={self._signal_var!r}, "
                f"lengthscales={self._lengthscales.tolist()!r}, mean_var={self._mean_var!r})")


def _squared_distances(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(n, m) sum_k (A_ik - B_jk)^2, summed over k in order, as cdist's "sqeuclidean" does."""
    d = np.subtract.outer(A[:, 0], B[:, 0])
    out = np.multiply(d, d, out=d)
    for k in range(1, A.shape[1]):
        d = np.subtract.outer(A[:, k], B[:, k])
        out += np.multiply(d, d, out=d)
    return out
