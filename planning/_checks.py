"""Argument checks shared by the planners; every error names the argument and the value."""

from __future__ import annotations

import math

import numpy as np


def positive_int(value, name: str) -> int:
    """``value`` as an int >= 1 (bools rejected), or ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def finite(value, name: str, *, gt: float | None = None, ge: float | None = None, unit: str = "") -> float:
    """``value`` as a finite float, optionally > ``gt`` or >= ``ge``, or ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number{unit and f' [{unit}]'}, got {value!r}") from None
    ok = math.isfinite(v) and (gt is None or v > gt) and (ge is None or v >= ge)
    if not ok:
        limit = f" and > {gt}" if gt is not None else f" and >= {ge}" if ge is not None else ""
        raise ValueError(f"{name} must be finite{limit}{unit and f' [{unit}]'}, got {value!r}")
    return v


def model_covariance(model, points: np.ndarray) -> np.ndarray:
    """The (k, k) latent covariance ``model.predict_cov(points)`` at the (k, 2) ``points`` [m],
    or ValueError naming the model's missing method or the wrong shape."""
    # ValueError, as for every bad planning input (docs/planning.md, "Bad input").
    if not callable(getattr(model, "predict_cov", None)):
        raise ValueError(f"model must have predict_cov(X), got {type(model).__name__}")  # noqa: TRY004
    latent = np.asarray(model.predict_cov(np.array(points)), dtype=float)
    if latent.shape != (len(points), len(points)):
        raise ValueError(f"model.predict_cov returned shape {latent.shape}, "
                         f"expected {(len(points), len(points))}")
    return latent


def noise_variance(model, latent: np.ndarray, noise_var: float | None, default_ratio: float,
                   *, positive: bool = False) -> float:
    """The measurement noise variance: ``noise_var`` if given, else ``model.noise_var`` if the
    model has one, else ``default_ratio`` x the mean of diag(``latent``); must be > 0 if
    ``positive`` (else >= 0), or ValueError naming ``model.noise_var``."""
    if noise_var is not None:
        return noise_var
    noise = getattr(model, "noise_var", None)
    if noise is None:
        return default_ratio * float(np.mean(np.diag(latent)))
    return finite(noise, "model.noise_var", **({"gt": 0} if positive else {"ge": 0}))
