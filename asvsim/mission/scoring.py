"""Per-sample map scores of an SOGP without predicting the whole map each time.

Over N evaluation nodes with truth t (N,), let K (N, m) be the kernel between
the nodes and the m BV inputs. The SOGP's mean is b + K alpha (b: its constant
prior mean) and its latent variance sf2 + diag(K C K^T), so

    MSE      = mean_i (b + (K alpha)_i - t_i)^2             O(N m), as predict does
    mean var = sf2 + sum_ab C_ab G_ab / N,   G = K^T K     O(m^2) instead of O(N m^2)

K and G change only when a BV input changes (an addition/deletion moves one
row of the BV set) or the kernel does (a re-estimation); only those columns
are recomputed, O(N m) each, and the kernel is not re-evaluated otherwise.
(The mean is formed directly, not through G, so a large alpha cannot make
the MSE cancel.) The SOGP clamps a negative variance to 0 per node; the sum
does not, which differs only when the model's variance is already broken.
"""

from __future__ import annotations

import numpy as np


class MapScorer:
    """MSE, NMSE and mean predictive variance of a model over fixed nodes ``points`` (N, 2) [m]."""

    def __init__(self, points: np.ndarray):
        self.points = np.asarray(points, dtype=float)
        self._kernel = None
        self._bv = np.empty((0, self.points.shape[1]))
        self._K = np.empty((self.points.shape[0], 0))
        self._t = None
        self._truth_var = np.nan

    def _sync(self, model) -> None:
        """Bring K and G up to date with the model's kernel and BV inputs."""
        bv = model.bv_inputs
        kernel = model.kernel
        if self._kernel is None or kernel != self._kernel:
            self._kernel = kernel
            self._K = kernel.matrix(self.points, bv)
            self._G = self._K.T @ self._K
            self._bv = bv
            return
        m_old, m = self._bv.shape[0], bv.shape[0]
        common = min(m_old, m)
        changed = np.nonzero(np.any(bv[:common] != self._bv[:common], axis=1))[0]
        changed = np.concatenate([changed, np.arange(common, m)]).astype(int)
        if m != m_old:
            K = np.empty((self.points.shape[0], m))
            K[:, :common] = self._K[:, :common]
            G = np.empty((m, m))
            G[:common, :common] = self._G[:common, :common]
            self._K, self._G = K, G
        if changed.size:
            self._K[:, changed] = kernel.matrix(self.points, bv[changed])
            cols = self._K.T @ self._K[:, changed]
            self._G[:, changed] = cols
            self._G[changed, :] = cols.T
        self._bv = bv

    def set_truth(self, truth: np.ndarray) -> None:
        """Use ``truth`` (N,) [m] until the next call (a new frame of a dynamic world)."""
        self._t = np.asarray(truth, dtype=float)
        self._truth_var = float(np.var(self._t))

    def score(self, model) -> tuple[float, float, float]:
        """(MSE [m^2], NMSE, mean predictive variance [m^2]) of ``model`` against the current truth."""
        if self._t is None:
            raise ValueError("set_truth must be called before score")
        self._sync(model)
        n = self.points.shape[0]
        alpha, C = model.alpha, model.C
        mse = float(np.mean((model.prior_mean + self._K @ alpha - self._t) ** 2))
        mean_var = model.kernel.signal_var + float(np.sum(C * self._G)) / n
        nmse = mse / self._truth_var if self._truth_var > 0 else np.nan
        return float(mse), float(nmse), float(mean_var)
