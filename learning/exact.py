"""Exact GP regression with a constant prior mean, by Cholesky factorisation (paper eq. 1).

The prior is f ~ GP(b, k) with a constant b (``prior_mean``, target units); a kernel
with ``mean_var`` sb2 > 0 makes b the prior mean of an unknown constant (variance
sb2) that the data then estimate (Rasmussen & Williams 2006, eq. 2.41). With
Ky = K(X, X) + sn2 I = L L^T:
    mean(X*) = b + K(X*, X) Ky^-1 (y - b)
    cov(X*)  = K(X*, X*) - K(X*, X) Ky^-1 K(X, X*)
Predictions are of the latent field f (no noise added). This is the reference
the sparse model is tested against, and the benchmark's baseline.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve, solve_triangular

from . import _checks
from .kernels import SquaredExponentialARD


def check_hyperparameters(kernel, noise_var) -> float:
    """Validate a (kernel, noise_var) pair; returns noise_var as a float."""
    if not isinstance(kernel, SquaredExponentialARD):
        raise ValueError(f"kernel must be a SquaredExponentialARD, got {type(kernel).__name__}")
    return _checks.scalar(noise_var, "noise_var", positive=True)


class GPPrior:
    """The hyperparameters both GP models share, validated once: the SE-ARD ``kernel``,
    Gaussian noise variance ``noise_var`` [target units^2] and constant prior mean
    ``prior_mean`` [target units] (what the model predicts far from the data when the
    kernel's ``mean_var`` is 0)."""

    def __init__(self, kernel: SquaredExponentialARD, noise_var: float, prior_mean: float = 0.0):
        self._noise_var = check_hyperparameters(kernel, noise_var)
        self._prior_mean = _checks.scalar(prior_mean, "prior_mean")
        self._kernel = kernel

    @property
    def kernel(self) -> SquaredExponentialARD:
        return self._kernel

    @property
    def noise_var(self) -> float:
        return self._noise_var

    @property
    def prior_mean(self) -> float:
        """Constant prior mean b [target units]."""
        return self._prior_mean


class ExactGP(GPPrior):
    """Exact GP with SE-ARD ``kernel``, Gaussian noise variance ``noise_var`` [target units^2]
    and constant prior mean ``prior_mean`` [target units] (what it predicts far from the data
    when the kernel's ``mean_var`` is 0; otherwise the posterior mean of the constant)."""

    def __init__(self, kernel: SquaredExponentialARD, noise_var: float, prior_mean: float = 0.0):
        super().__init__(kernel, noise_var, prior_mean)
        self._X: np.ndarray | None = None
        self._chol = None
        self._weights: np.ndarray | None = None

    @property
    def n_train(self) -> int:
        return 0 if self._X is None else self._X.shape[0]

    def fit(self, X, y) -> "ExactGP":
        """Condition on inputs ``X`` (n, d) and targets ``y`` (n,); returns self."""
        X = _checks.inputs(X, "X", self._kernel.input_dim)
        y = _checks.targets(y, "y", X.shape[0])
        Ky = self._kernel.matrix(X, X)
        Ky[np.diag_indices_from(Ky)] += self._noise_var
        chol = cho_factor(Ky, lower=True)
        self._X, self._chol = X, chol
        self._weights = cho_solve(chol, y - self._prior_mean)
        return self

    def _cross(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Checked ``X`` and K(X, training inputs)."""
        if self._X is None:
            raise RuntimeError("ExactGP.predict called before fit")
        X = _checks.inputs(X, "X", self._kernel.input_dim)
        return X, self._kernel.matrix(X, self._X)

    def predict(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Latent posterior mean and variance at ``X`` (n, d); each (n,)."""
        X, Ks = self._cross(X)
        V = solve_triangular(self._chol[0], Ks.T, lower=True)
        var = self._kernel.prior_var - np.einsum("ij,ij->j", V, V)
        return self._mean(Ks), np.maximum(var, 0.0)

    def predict_mean(self, X) -> np.ndarray:
        """Latent posterior mean at ``X`` (n, d), shape (n,): ``predict``'s mean without the
        variance's triangular solve (O(n m^2) for m training points)."""
        return self._mean(self._cross(X)[1])

    def _mean(self, Ks: np.ndarray) -> np.ndarray:
        return self._prior_mean + Ks @ self._weights

    def predict_cov(self, X) -> np.ndarray:
        """Latent posterior covariance at ``X`` (n, d), shape (n, n)."""
        X, Ks = self._cross(X)
        V = solve_triangular(self._chol[0], Ks.T, lower=True)
        return self._kernel.matrix(X, X) - V.T @ V
