"""GP learning for bathymetry mapping: SE-ARD kernel, exact GP, sparse online GP, LOO-CV.

numpy/scipy only; imports nothing else of the project. Inputs are (n, d) arrays in
the caller's units (the mission: ENU metres), targets (n,) (depth, m, positive down).

Importing it limits BLAS to one thread for the process, unless the user exported a
thread count (see ``learning._threads``): its matrices are small, and threads only slow them.
"""

from ._threads import limit_blas_threads
from .exact import ExactGP
from .kernels import SquaredExponentialARD
from .loo import DEFAULT_LOG_RANGE, fit_hyperparameters, loo_log_likelihood
from .refit import MIN_IMPROVEMENT, PIN_TOL, Hyperparameters, RefitReport, parameter_names
from .sogp import GAMMA_FLOOR, MAX_MEAN_VAR_RATIO, SOGPBreakdown, SparseOnlineGP, sogp_memory_bytes

limit_blas_threads()  # after the imports above, which load numpy's and scipy's BLAS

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
    "sogp_memory_bytes",
    "fit_hyperparameters",
    "loo_log_likelihood",
    "parameter_names",
]
