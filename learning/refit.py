"""Judging a LOO-CV re-estimation before it changes anything (the SOGP's refit rules).

A fit of theta = [log sf2, log l_1, ..., log l_d, log sn2] on points X and targets y
(``fit_hyperparameters``) is accepted only if both hold:

1. **not pinned**: no fitted log hyperparameter lies within ``pin_tol`` (log units)
   of the low or high end of its row of the box searched. A parameter pressed
   against a bound means the LOO optimum lies outside the box, where the model
   is degenerate (issue 12: a fit that pinned sn2 at its 1e-4 floor with
   sf2 = 50 made the map confidently wrong for ~200 samples). Rows whose low and
   high are equal were fixed by the caller and are not checked. With
   ``noise_floor=True`` the low end of the noise row is a *floor* the caller
   states rather than a bound of the search (the sensor's resolution, or the
   jitter the model needs for exact samples): LOO on soundings cleaner than
   that floor presses sn2 onto it, which says "the noise is at most the floor",
   not that the model is degenerate, so a fit there is accepted and listed in
   ``at_floor``.
2. **improving**: the LOO log-likelihood at the fit beats the one at the current
   hyperparameters, on the same points and targets, by at least
   ``min_improvement`` nats (a likelihood ratio of e; a smaller gain is within
   what re-sampling the same field would change, and not worth a rebuild).

Pinning is reported first when both fail. The report is deterministic: it holds
no wall time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import _checks
from .kernels import SquaredExponentialARD
from .loo import fit_hyperparameters, loo_log_likelihood

#: Distance [log units] from a bound within which a fitted parameter counts as pinned:
#: 0.1 % of the bound's value. L-BFGS-B and the projected ascent land exactly on an
#: active bound, so any tolerance above round-off catches them; 1e-3 also catches an
#: optimum that creeps along a bound without quite touching it.
PIN_TOL = 1e-3

#: Least gain [nats, summed over the fit set] of the LOO log-likelihood for a fit to be accepted.
MIN_IMPROVEMENT = 1.0

ACCEPTED, PINNED, NOT_IMPROVING = "accepted", "pinned", "not_improving"
#: The reason of an accepted fit whose rebuilt model broke down numerically (set by the SOGP).
UNSTABLE = "unstable"


def parameter_names(dim: int) -> tuple[str, ...]:
    """Names of the log hyperparameters in fit order: signal_var, lengthscale_0..d-1, noise_var."""
    return ("signal_var", *(f"lengthscale_{k}" for k in range(dim)), "noise_var")


@dataclass(frozen=True)
class Hyperparameters:
    """One model's hyperparameters: sf2, l (input units), sn2, sb2 [target units^2], b [target units]."""

    signal_var: float
    lengthscales: tuple[float, ...]
    noise_var: float
    mean_var: float
    prior_mean: float

    @classmethod
    def of(cls, kernel: SquaredExponentialARD, noise_var: float, prior_mean: float) -> "Hyperparameters":
        return cls(kernel.signal_var, tuple(kernel.lengthscales.tolist()), float(noise_var), kernel.mean_var,
                   float(prior_mean))

    @property
    def kernel(self) -> SquaredExponentialARD:
        return SquaredExponentialARD(self.signal_var, self.lengthscales, self.mean_var)

    def to_dict(self) -> dict:
        """JSON-ready: floats, and the lengthscales as a list."""
        out = asdict(self)
        out["lengthscales"] = list(self.lengthscales)
        return out


@dataclass(frozen=True)
class RefitReport:
    """What a refit attempt found and did.

    accepted: whether the model now has ``hyperparameters_after``; reason: "accepted",
    "pinned", "not_improving" or "unstable" (the rebuild broke down); objective_before / objective_after: LOO
    log-likelihood [nats] of the fit set at the current and the fitted
    hyperparameters (same points, same targets); pinned: names (``parameter_names``)
    of the fitted parameters within the pin tolerance of a bound; at_floor: the
    noise when it sits on a stated floor (``noise_floor``; not a refusal); method, n_iter,
    converged, message: from the optimiser; n_fit: points in the fit set (the BV
    set); n_replayed: pings replayed into the rebuilt model (0 when rejected).
    """

    accepted: bool
    reason: str
    objective_before: float
    objective_after: float
    hyperparameters_before: Hyperparameters
    hyperparameters_after: Hyperparameters
    pinned: tuple[str, ...]
    at_floor: tuple[str, ...]
    method: str
    n_fit: int
    n_iter: int
    converged: bool
    message: str
    n_replayed: int = 0

    @property
    def improvement(self) -> float:
        """objective_after - objective_before [nats]."""
        return self.objective_after - self.objective_before

    def to_dict(self) -> dict:
        """JSON-ready dict of every field (hyperparameters as nested dicts, pinned as a list)."""
        out = asdict(self)
        out["hyperparameters_before"] = self.hyperparameters_before.to_dict()
        out["hyperparameters_after"] = self.hyperparameters_after.to_dict()
        out["pinned"] = list(self.pinned)
        out["at_floor"] = list(self.at_floor)
        return out


def _at_low(theta: np.ndarray, box: np.ndarray, tol: float) -> np.ndarray:
    return (box[:, 0] < box[:, 1]) & (theta - box[:, 0] <= tol)


def _named(theta: np.ndarray, hits: np.ndarray) -> tuple[str, ...]:
    return tuple(name for name, hit in zip(parameter_names(theta.size - 2), hits) if hit)


def pinned_parameters(theta: np.ndarray, box: np.ndarray, tol: float, noise_floor: bool = False) -> tuple[str, ...]:
    """Names of the entries of ``theta`` within ``tol`` of their row of ``box`` (free rows only).

    ``noise_floor``: the noise row's low end is a stated floor, not a bound (see the module).
    """
    low_hit = _at_low(theta, box, tol)
    if noise_floor:
        low_hit[-1] = False
    high_hit = (box[:, 0] < box[:, 1]) & (box[:, 1] - theta <= tol)
    return _named(theta, low_hit | high_hit)


def floored_parameters(theta: np.ndarray, box: np.ndarray, tol: float, noise_floor: bool) -> tuple[str, ...]:
    """("noise_var",) when ``noise_floor`` and the fitted noise sits on the floor, else ()."""
    if not noise_floor:
        return ()
    at_floor = _at_low(theta, box, tol)
    at_floor[:-1] = False
    return _named(theta, at_floor)


def judged_fit(X: np.ndarray, y: np.ndarray, kernel: SquaredExponentialARD, noise_var: float,
               prior_means: tuple[float, float], method: str = "lbfgs", bounds=None, pin_tol: float = PIN_TOL,
               min_improvement: float = MIN_IMPROVEMENT, noise_floor: bool = False, tie_mean_var: bool = False,
               **options) -> RefitReport:
    """Fit by LOO-CV on (X, y) from (kernel, noise_var) and judge the result by the rules above.

    y are the fit targets (already less the new prior mean); prior_means: (current,
    new) prior mean [target units], recorded in the report's hyperparameters.
    ``method``, ``bounds``, ``tie_mean_var`` and ``options`` go to ``fit_hyperparameters``
    (and ``tie_mean_var`` to the objective before, so both sides are judged alike). Nothing is
    changed: the caller applies an accepted fit.
    """
    pin_tol = _checks.scalar(pin_tol, "pin_tol")
    if pin_tol < 0.0:
        raise ValueError(f"pin_tol must be >= 0, got {pin_tol!r}")
    min_improvement = _checks.scalar(min_improvement, "min_improvement")
    before, _ = loo_log_likelihood(X, y, kernel, noise_var, tie_mean_var=tie_mean_var)
    fitted, fitted_noise, info = fit_hyperparameters(X, y, kernel, noise_var, method=method, bounds=bounds,
                                                     tie_mean_var=tie_mean_var, **options)
    if not isinstance(noise_floor, bool):
        raise ValueError(f"noise_floor must be True or False, got {noise_floor!r}")
    theta, box = np.array(info["log_params"]), np.array(info["bounds"])
    pinned = pinned_parameters(theta, box, pin_tol, noise_floor)
    after = info["loo"]
    reason = PINNED if pinned else (NOT_IMPROVING if after - before < min_improvement else ACCEPTED)
    return RefitReport(
        accepted=reason == ACCEPTED, reason=reason, objective_before=float(before), objective_after=float(after),
        hyperparameters_before=Hyperparameters.of(kernel, noise_var, prior_means[0]),
        hyperparameters_after=Hyperparameters.of(fitted, fitted_noise, prior_means[1]),
        pinned=pinned, at_floor=floored_parameters(theta, box, pin_tol, noise_floor), method=method,
        n_fit=int(X.shape[0]), n_iter=int(info["n_iter"]),
        converged=bool(info["converged"]), message=str(info["message"]))
