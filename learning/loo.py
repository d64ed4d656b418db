"""Leave-one-out cross-validation (LOO-CV) hyperparameters (paper section 3.2).

With Ky = K(X, X) + sn2 I, Kinv = Ky^-1, alpha = Kinv y and d_i = [Kinv]_ii,
inversion by partitioning gives every LOO prediction from one factorisation:
    mean_i = y_i - alpha_i / d_i,   var_i = 1 / d_i,
    L_LOO  = sum_i [ 0.5 log d_i - alpha_i^2 / (2 d_i) - 0.5 log 2 pi ].
The gradient wrt a log hyperparameter theta_j (paper eq. for dL/dtheta_j) is
    sum_i ( alpha_i [Z_j alpha]_i - 0.5 (1 + alpha_i^2 / d_i) [Z_j Kinv]_ii ) / d_i,
    Z_j = Kinv dKy/dtheta_j,
which we evaluate as sum_kl [dKy/dtheta_j]_kl W_kl with one matrix W shared by
all parameters (derivation in docs/learning.md), so each parameter costs O(n^2)
after a single O(n^3) step.

Parameter vector order everywhere: [log sf2, log l_1, ..., log l_d, log sn2].
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve
from scipy.optimize import minimize

from . import _checks
from .exact import check_hyperparameters
from .kernels import SquaredExponentialARD

#: Default search box: each log hyperparameter within this of its starting value
#: (a factor of about 1100 either way), wide enough for any sensible start and
#: narrow enough to keep Ky factorisable.
DEFAULT_LOG_RANGE = 7.0

_LOG_2PI = np.log(2.0 * np.pi)


def _kernel_at(theta: np.ndarray, mean_var: float, tied: bool) -> SquaredExponentialARD:
    """The kernel at log hyperparameters ``theta``: sb2 = ``mean_var``, or ``mean_var`` x sf2 if ``tied``."""
    return SquaredExponentialARD.from_log_params(theta[:-1], mean_var * np.exp(theta[0]) if tied else mean_var)


def _loo_checked(X: np.ndarray, y: np.ndarray, theta: np.ndarray, mean_var: float,
                 tied: bool = False) -> tuple[float, np.ndarray]:
    """LOO log-likelihood and gradient at log hyperparameters ``theta``; raises LinAlgError.

    ``tied`` False: sb2 = ``mean_var``, fixed. True: ``mean_var`` is the ratio sb2 / sf2, so
    sb2 moves with sf2 and dK/dlog sf2 = K_se + sb2 = K.
    """
    kernel = _kernel_at(theta, mean_var, tied)
    noise_var = float(np.exp(theta[-1]))
    n = X.shape[0]
    K, dK = kernel.log_param_gradients(X)
    if tied:
        dK[0] = K
    Ky = K.copy()
    Ky[np.diag_indices(n)] += noise_var
    Kinv = cho_solve(cho_factor(Ky, lower=True), np.eye(n))
    alpha = Kinv @ y
    d = np.diag(Kinv).copy()
    value = 0.5 * np.sum(np.log(d)) - 0.5 * np.sum(alpha**2 / d) - 0.5 * n * _LOG_2PI
    # W collects both terms of the paper's gradient: a^T Kinv dK alpha with
    # a = alpha / d, and -0.5 tr(diag(c) Kinv dK Kinv) with c = (1 + alpha^2/d)/d.
    c = (1.0 + alpha**2 / d) / d
    W = np.outer(Kinv @ (alpha / d), alpha) - 0.5 * (Kinv * c) @ Kinv
    W = 0.5 * (W + W.T)  # every dK is symmetric: only W's symmetric part counts
    grad = np.empty(theta.size)
    for j, dKj in enumerate(dK):
        grad[j] = np.sum(dKj * W)
    grad[-1] = noise_var * np.trace(W)  # dKy/dlog sn2 = sn2 I
    return float(value), grad


def _check_data(X, y, kernel, noise_var) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    noise_var = check_hyperparameters(kernel, noise_var)
    X = _checks.inputs(X, "X", kernel.input_dim)
    y = _checks.targets(y, "y", X.shape[0])
    if X.shape[0] < 2:
        raise ValueError(f"X needs at least 2 points for leave-one-out, got {X.shape[0]}")
    theta = np.concatenate((kernel.log_params, [np.log(noise_var)]))
    return X, y, theta


def loo_log_likelihood(X, y, kernel: SquaredExponentialARD, noise_var: float,
                       tie_mean_var: bool = False) -> tuple[float, np.ndarray]:
    """LOO-CV log-likelihood of targets ``y`` (n,) at inputs ``X`` (n, d), and its gradient.

    The gradient is wrt [log sf2, log l_1, ..., log l_d, log sn2]; the kernel's
    ``mean_var`` sb2 enters K and stays fixed, or with ``tie_mean_var`` moves with sf2
    (the ratio sb2 / sf2 held, so the sf2 component of the gradient includes it). Raises
    ``numpy.linalg.LinAlgError`` if K + sn2 I is not numerically positive definite.
    """
    X, y, theta = _check_data(X, y, kernel, noise_var)
    tie_mean_var = _tie_flag(tie_mean_var)
    return _loo_checked(X, y, theta, _mean_term(kernel, tie_mean_var), tie_mean_var)


def _tie_flag(tie_mean_var) -> bool:
    if not isinstance(tie_mean_var, bool):
        raise ValueError(f"tie_mean_var must be True or False, got {tie_mean_var!r}")
    return tie_mean_var


def _mean_term(kernel: SquaredExponentialARD, tied: bool) -> float:
    """What _loo_checked holds: sb2, or the ratio sb2 / sf2 when ``tied``."""
    return kernel.mean_var / kernel.signal_var if tied else kernel.mean_var


def search_box(bounds, theta: np.ndarray) -> np.ndarray:
    """The (n_params, 2) box of (low, high) log values a fit from ``theta`` searches: ``bounds``
    checked, or theta +/- DEFAULT_LOG_RANGE when None (a new array either way)."""
    if bounds is None:
        return np.column_stack((theta - DEFAULT_LOG_RANGE, theta + DEFAULT_LOG_RANGE))
    box = _checks.finite_array(bounds, "bounds", ndim=2)
    if box.shape != (theta.size, 2):
        raise ValueError(f"bounds must have shape ({theta.size}, 2): (low, high) of "
                         f"[log sf2, log l..., log sn2], got {box.shape}")
    if np.any(box[:, 0] > box[:, 1]):
        raise ValueError(f"bounds must have low <= high in every row, got {box.tolist()}")
    return box


def fit_hyperparameters(X, y, kernel: SquaredExponentialARD, noise_var: float, method: str = "lbfgs",
                        bounds=None, max_iter: int = 200, learning_rate: float = 0.05,
                        tol: float = 1e-6, tie_mean_var: bool = False) -> tuple[SquaredExponentialARD, float, dict]:
    """Maximise the LOO-CV log-likelihood over the log hyperparameters, from (kernel, noise_var).

    The kernel's ``mean_var`` sb2 is not fitted: it is held fixed (default), or with
    ``tie_mean_var`` held in proportion to sf2 (the start's ratio sb2 / sf2 kept, so the
    mean's prior spread scales with the signal's). The returned kernel carries it.

    method: "lbfgs" (default, scipy L-BFGS-B on the box ``bounds``) or
        "gradient_ascent" (the paper's theta += eta * dL/dtheta, projected onto
        the box; ``learning_rate`` eta is per sample: the step is eta/n * dL/dtheta,
        so one eta suits any n).
    bounds: (d + 2, 2) rows of (low, high) for [log sf2, log l_1..l_d, log sn2];
        default: the start +/- DEFAULT_LOG_RANGE.
    tol: stop when the largest log-parameter step (gradient ascent) or the
        projected gradient of the mean LOO log-likelihood (L-BFGS) falls below it.
    Returns (kernel, noise_var, info); info has the LOO value before and after,
    iterations, evaluations, convergence flag and message, the final
    ``log_params`` and the ``bounds`` searched (both in the order above). Raises
    ``numpy.linalg.LinAlgError`` if K + sn2 I does not factor at the start.
    """
    if method not in ("lbfgs", "gradient_ascent"):
        raise ValueError(f"method must be 'lbfgs' or 'gradient_ascent', got {method!r}")
    X, y, theta0 = _check_data(X, y, kernel, noise_var)
    box = search_box(bounds, theta0)
    max_iter = _checks.integer(max_iter, "max_iter", 1)
    tol = _checks.scalar(tol, "tol", positive=True)
    eta = _checks.scalar(learning_rate, "learning_rate", positive=True)
    theta0 = np.clip(theta0, box[:, 0], box[:, 1])
    tied = _tie_flag(tie_mean_var)
    mean_term = _mean_term(kernel, tied)

    def loo(theta):
        return _loo_checked(X, y, theta, mean_term, tied)

    value0, _ = loo(theta0)
    if method == "lbfgs":
        theta, info = _fit_lbfgs(loo, X.shape[0], theta0, value0, box, max_iter, tol)
    else:
        theta, info = _fit_gradient_ascent(loo, X.shape[0], theta0, box, max_iter, tol, eta)
    info.update(method=method, loo_initial=value0, loo=loo(theta)[0], log_params=theta.tolist(),
                bounds=box.tolist())
    return _kernel_at(theta, mean_term, tied), float(np.exp(theta[-1])), info


def _fit_lbfgs(loo, n, theta0, value0, box, max_iter, tol) -> tuple[np.ndarray, dict]:
    def objective(theta):
        # Mean negative LOO, so the gradient tolerance is per sample.
        try:
            value, grad = loo(theta)
        except LinAlgError:
            # A huge value makes the line search back off from where Ky fails.
            return 1e10, np.zeros_like(theta)
        return -value / n, -grad / n

    res = minimize(objective, theta0, jac=True, method="L-BFGS-B", bounds=box,
                   options={"maxiter": max_iter, "gtol": tol})
    theta = res.x if -res.fun * n > value0 else theta0  # never return worse than the start
    return theta, {"n_iter": int(res.nit), "n_eval": int(res.nfev), "converged": bool(res.success),
                   "message": str(res.message)}


def _fit_gradient_ascent(loo, n, theta0, box, max_iter, tol, eta) -> tuple[np.ndarray, dict]:
    """Projected fixed-step ascent on ``loo`` over n points; returns the last point whose LOO
    was evaluated."""
    theta, good = theta0.copy(), theta0.copy()
    message = f"reached max_iter={max_iter}"
    converged = False
    for it in range(1, max_iter + 1):
        try:
            _, grad = loo(theta)
        except LinAlgError:
            message = "K + sn2 I lost positive definiteness; kept the last good point"
            break
        good = theta
        step = np.clip(theta + eta * grad / n, box[:, 0], box[:, 1]) - theta
        if np.max(np.abs(step)) < tol:
            converged, message = True, "step below tol"
            break
        theta = theta + step
    return good, {"n_iter": it, "n_eval": it, "converged": converged, "message": message}
