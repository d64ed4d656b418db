"""GP learning for bathymetry mapping: SE-ARD kernel, exact GP, sparse online GP, LOO-CV.

numpy/scipy only; imports nothing else of the project. Inputs are (n, d) arrays in
the caller's units (the mission: ENU metres), targets (n,) (depth, m, positive down).
"""

from .exact import ExactGP
from .kernels import SquaredExponentialARD
from .loo import DEFAULT_LOG_RANGE, fit_hyperparameters, loo_log_likelihood
from .refit import MIN_IMPROVEMENT, PIN_TOL, Hyperparameters, RefitReport, parameter_names
from .sogp import GAMMA_FLOOR, MAX_MEAN_VAR_RATIO, SOGPBreakdown, SparseOnlineGP

__all__ = [
    "DEFAULT_LOG_RANGE",
    "ExactGP",
    "GAMMA_FLOOR",
    "Hyperparameters",
    "MAX_MEAN_VAR_RATIO",
    "MIN_IMPROVEMENT",
    "PIN_TOL",
    "RefitReport",
    "SOGPBreakdown",
    "SparseOnlineGP",
    "SquaredExponentialARD",
    "fit_hyperparameters",
    "loo_log_likelihood",
    "parameter_names",
]
