"""Sensor error processes: white noise plus first-order Gauss-Markov bias, drawn in blocks.

A fixed-rate sensor axis reads ``truth + w[k] + b[k]`` where ``w`` is white with standard
deviation ``white_sigma`` per sample and ``b`` is a first-order Gauss-Markov process
(stationary standard deviation ``bias_sigma``, correlation time ``bias_tau_s``):

    b[k] = a b[k-1] + sqrt(1 - a^2) bias_sigma n[k],   a = exp(-dt / bias_tau_s).

That recursion keeps ``b`` stationary at any ``dt`` (so the bias statistics do not depend on the
sample rate, unlike a per-step decay constant), and ``b[0]`` is drawn from the stationary law: the
turn-on bias. Samples are generated ``block`` at a time with one vectorised filter call, so the
per-sample cost on the simulation's hot path is an index into a preallocated array.

Also here: the overlapping Allan deviation, the standard way to read noise density and bias
instability back from a recording.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter


def white_sigma_from_density(density: float, rate_hz: float) -> float:
    """Per-sample standard deviation of white noise of ``density`` [unit/sqrt(Hz)] sampled at ``rate_hz``."""
    return float(density) * math.sqrt(float(rate_hz))


class ErrorProcess:
    """Independent white + Gauss-Markov error on ``n`` axes at a fixed sample period ``dt`` [s].

    white_sigma, bias_sigma, bias_tau_s: per-axis arrays (or scalars) in the sensor's unit; a zero
    ``bias_sigma`` gives a bias-free axis. ``next()`` returns the (n,) error of the next sample;
    ``bias`` is the Gauss-Markov part of the last one.
    """

    def __init__(self, rng: np.random.Generator, dt: float, white_sigma, bias_sigma, bias_tau_s,
                 block: int = 4096) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive finite period in s, got {dt!r}")
        white = np.asarray(white_sigma, dtype=float)
        sigma_b = np.asarray(bias_sigma, dtype=float)
        tau = np.asarray(bias_tau_s, dtype=float)
        white, sigma_b, tau = np.broadcast_arrays(np.atleast_1d(white), sigma_b, tau)
        for name, arr in (("white_sigma", white), ("bias_sigma", sigma_b)):
            if not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ValueError(f"{name} must be finite and >= 0, got {arr}")
        if not np.all(np.isfinite(tau)) or np.any(tau <= 0):
            raise ValueError(f"bias_tau_s must be finite and > 0, got {tau}")
        if block < 1:
            raise ValueError(f"block must be >= 1, got {block}")
        self._rng = rng
        self._n = white.size
        self._white = white.copy()
        self._a = np.exp(-dt / tau)
        self._drive = np.sqrt(1.0 - self._a ** 2) * sigma_b
        self._block = int(block)
        # Turn-on bias from the stationary law; carried between blocks as the filter state.
        self._state = sigma_b * rng.standard_normal(self._n)
        self._errors = np.empty((0, self._n))
        self._rows: list[list[float]] = []
        self._bias = self._state[None, :].copy()  # before any sample: the turn-on bias
        self._row = self._block  # the first sample draws a block

    @property
    def bias(self) -> np.ndarray:
        """(n,) Gauss-Markov part of the last sample's error (the turn-on bias before any)."""
        return self._bias[min(self._row, self._bias.shape[0]) - 1].copy()

    def _refill(self) -> None:
        draws = self._rng.standard_normal((self._block, 2 * self._n))
        bias = np.empty((self._block, self._n))
        for i in range(self._n):
            # b[k] = a b[k-1] + drive n[k], started from the carried state.
            bias[:, i], _ = lfilter([self._drive[i]], [1.0, -self._a[i]], draws[:, i],
                                    zi=[self._a[i] * self._state[i]])
        self._state = bias[-1].copy()
        self._bias = bias
        self._errors = bias + self._white * draws[:, self._n:]
        self._rows = self._errors.tolist()  # plain floats: the hot path adds them to scalars
        self._row = 0

    def next(self) -> np.ndarray:
        """The (n,) error of the next sample (a view into the block: copy it to keep it)."""
        if self._row >= self._block:
            self._refill()
        self._row += 1
        return self._errors[self._row - 1]

    def next_list(self) -> list[float]:
        """As :meth:`next`, as a list of floats (cheaper to add to scalars on the hot path)."""
        if self._row >= self._block:
            self._refill()
        self._row += 1
        return self._rows[self._row - 1]


def allan_deviation(samples, dt: float, cluster_sizes) -> tuple[np.ndarray, np.ndarray]:
    """Overlapping Allan deviation of a rate signal.

    samples: (N,) or (N, k) rate samples at period ``dt`` [s]; cluster_sizes: iterable of integer
    cluster lengths m (each 1 <= m <= (N - 1) / 2). Returns (tau = m dt [s], adev (len(m),) or
    (len(m), k)) in the samples' unit.
    """
    y = np.asarray(samples, dtype=float)
    if y.ndim not in (1, 2) or y.shape[0] < 3:
        raise ValueError(f"samples must be (N,) or (N, k) with N >= 3, got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("samples contain non-finite values")
    m = np.asarray(list(cluster_sizes), dtype=int)
    n = y.shape[0]
    if m.size == 0 or np.any(m < 1) or np.any(2 * m > n - 1):
        raise ValueError(f"cluster sizes must lie in [1, {(n - 1) // 2}], got {m.tolist()}")
    # Integrated signal theta[j] = dt * sum_{i<j} y[i]; the Allan variance is the mean squared
    # second difference of theta over lag m, divided by 2 tau^2.
    theta = np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(y, axis=0) * dt])
    adev = []
    for mi in m:
        d2 = theta[2 * mi:] - 2.0 * theta[mi:-mi] + theta[:-2 * mi]
        tau = mi * dt
        adev.append(np.sqrt(np.mean(d2 ** 2, axis=0) / (2.0 * tau ** 2)))
    return m * dt, np.array(adev)
