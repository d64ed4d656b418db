"""Mutual information between candidate measurements, from a GP's posterior covariance.

A measurement at grid cell x is Z_x = f(x) + e with e ~ N(0, noise_var), so the
measurements over the whole candidate set X have covariance

    S = Sigma + noise_var * I        (Sigma: the model's latent posterior covariance)

For Gaussian Z, H(Z_A) = 1/2 log((2 pi e)^|A| det S_AA), and with P = S^-1 the
conditional covariance of A given the rest of the grid is (P_AA)^-1, hence

    I(Z_A; Z_{X\\A}) = H(Z_A) - H(Z_A | Z_{X\\A}) = 1/2 [log det S_AA + log det P_AA].

The noise matters: without it Sigma is often singular (a sparse GP's posterior
has low rank), and a cell whose latent value is already known would still look
informative through numerical noise; with it, measuring a cell twice gains only
what averaging the noise gains (see docs/planning.md).
"""

from __future__ import annotations

import numpy as np

from ._checks import finite

#: Relative jitter tried, in turn, when S is not numerically positive definite.
_JITTERS = (0.0, 1e-10, 1e-8, 1e-6)


def measurement_cov(latent_cov, noise_var: float, name: str = "model.predict_cov") -> np.ndarray:
    """S = sym(latent_cov) + noise_var I, after checking it; ValueError naming ``name``.

    latent_cov: (k, k) posterior covariance of f over the candidates [depth units^2].
    noise_var: measurement noise variance (>= 0) [same units].
    """
    cov = np.asarray(latent_cov, dtype=float)
    if cov.ndim != 2 or cov.shape[0] != cov.shape[1]:
        raise ValueError(f"{name} must return a square (k, k) covariance, got shape {cov.shape}")
    if not np.all(np.isfinite(cov)):
        raise ValueError(f"{name} returned a covariance with NaN or inf entries")
    noise = finite(noise_var, "noise_var", ge=0)
    # Averaging the two triangles removes the asymmetry left by the model's round-off.
    return 0.5 * (cov + cov.T) + noise * np.eye(len(cov))


def _inverse_cholesky(cov_z: np.ndarray, name: str) -> np.ndarray:
    """L^-1 for S = L L^T (with jitter only if S is not numerically PD)."""
    k = len(cov_z)
    scale = float(np.mean(np.diag(cov_z)))
    for jitter in _JITTERS:
        try:
            lower = np.linalg.cholesky(cov_z + jitter * scale * np.eye(k))
        except np.linalg.LinAlgError:
            continue
        return np.linalg.inv(lower)
    raise ValueError(f"{name} is not positive definite even with jitter {_JITTERS[-1]} x mean variance")


def precision_diag(cov_z: np.ndarray, name: str = "measurement covariance") -> np.ndarray:
    """diag(S^-1): with S = L L^T, the column sums of squares of L^-1."""
    linv = _inverse_cholesky(cov_z, name)
    return np.einsum("ij,ij->j", linv, linv)


def mutual_information(cov_z, subset) -> float:
    """I(Z_A; Z_{X\\A}) [nats] for index set ``subset`` = A, from S = ``cov_z``.

    Uses the precision identity of the module docstring; A must be a proper,
    non-empty subset of the k candidates.
    """
    cov_z = np.asarray(cov_z, dtype=float)
    idx = np.unique(np.asarray(subset, dtype=int))
    k = len(cov_z)
    if idx.size == 0 or idx.size >= k or idx.min() < 0 or idx.max() >= k:
        raise ValueError(f"subset must be a non-empty proper subset of range({k}), got {subset!r}")
    linv = _inverse_cholesky(cov_z, "cov_z")
    precision_aa = linv[:, idx].T @ linv[:, idx]
    _, logdet_s = np.linalg.slogdet(cov_z[np.ix_(idx, idx)])
    _, logdet_p = np.linalg.slogdet(precision_aa)
    return 0.5 * (logdet_s + logdet_p)
