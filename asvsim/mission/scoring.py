"""Per-sample map scores of an SOGP without predicting the whole map each time.

Over N evaluation nodes with truth t (N,), let K (N, m) be the kernel between
the nodes and the m BV inputs. The SOGP's mean is b + K alpha (b: its constant
prior mean) and its latent variance sf2 + diag(K C K^T), so

    MSE      = mean_i (b + (K alpha)_i - t_i)^2             O(N m), as predict does
    mean var = sf2 + sum_ab C_ab G_ab / N,   G = K^T K     O(m^2) instead of O(N m^2)

Honest uncertainty, at a cadence (the per-node variance costs O(N m^2)): with the latent
variance v_i = k(x_i, x_i) + (K C K^T)_ii floored at 0 and the fixed floor
NLPD_VAR_FLOOR added (s_i^2 = v_i + floor, so a collapsed variance cannot make the density
infinite), over the nodes

    nlpd       = mean_i [ 0.5 log(2 pi s_i^2) + (mean_i - t_i)^2 / (2 s_i^2) ]
    coverage95 = mean_i [ |mean_i - t_i| <= 1.959964 s_i ]

and the same two with the model's *nugget* added to s_i^2 (``nlpd_nugget``,
``coverage95_nugget``): the part of the fitted noise variance sn2 that the sounder's
own stated noise does not explain, max(sn2 - sounder noise variance, 0). With exact
soundings (the kinematic platform) LOO-CV still fits sn2 ~ 0.1-0.5 m^2 on the lakes:
depth structure finer than the lengthscale, which the latent map cannot carry but the
truth has, so the truth at a node is latent + nugget (the geostatistical nugget of
micro-scale variation). The first pair is the issue's definition, fixed before measuring;
the second is reported beside it, not instead of it.

K and G change only when a BV input changes (an addition/deletion moves one
row of the BV set) or the kernel does (a re-estimation); only those columns
are recomputed, O(N m) each, and the kernel is not re-evaluated otherwise.
(The mean is formed directly, not through G, so a large alpha cannot make
the MSE cancel.) The per-node mean and error live in one preallocated (N,) vector:
at N ~ 16000 each fresh (N,) temporary is an mmap and its page faults. What is
left per sample is the mat-vec K alpha, which must read all of K (13 MB at
N = 16384, m = 100: memory-bound), and one K^T K column per changed BV input.
The SOGP clamps a negative variance to 0 per node; the sum does not, which
differs only when the model's variance is already broken.
"""

from __future__ import annotations

import numpy as np

#: Variance [value units^2] added to the latent variance for nlpd and coverage95, fixed before
#: any measuring: 0.01 m^2 = (10 cm)^2, the resolution a single-beam sounder reports depth at;
#: on the ocean's 0-255 grey scale it is a hundredth of one grey level squared (negligible).
NLPD_VAR_FLOOR = 0.01
#: The two-sided 95 % quantile of the standard normal.
Z95 = 1.959963984540054


def scorer_memory_bytes(nodes: int, capacity: int) -> int:
    """Bytes a :class:`MapScorer` over ``nodes`` evaluation nodes needs with up to ``capacity`` BV
    inputs: K (nodes, capacity) and G (capacity, capacity), each twice (the old and the new
    while the BV set grows), float64 (an estimate, before building)."""
    return 2 * (nodes * capacity + capacity**2) * 8


class MapScorer:
    """MSE, NMSE and mean predictive variance of a model over fixed nodes ``points`` (N, 2) [m]."""

    def __init__(self, points: np.ndarray):
        self.points = np.asarray(points, dtype=float)
        self._kernel = None
        self._bv = np.empty((0, self.points.shape[1]))
        self._K = np.empty((self.points.shape[0], 0))
        self._node = np.empty(self.points.shape[0])  # per-node mean, then error, then squared error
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
        err = np.dot(self._K, alpha, out=self._node)
        err += model.prior_mean
        err -= self._t
        mse = float(np.mean(np.square(err, out=err)))
        mean_var = model.kernel.prior_var + float(np.sum(C * self._G)) / n
        nmse = mse / self._truth_var if self._truth_var > 0 else np.nan
        return float(mse), float(nmse), float(mean_var)

    def uncertainty(self, model, nugget: float = 0.0) -> tuple[float, float, float, float]:
        """(nlpd, coverage95, nlpd_nugget, coverage95_nugget) of ``model`` against the current
        truth, over every node: O(N m^2) once for both pairs. The first pair's variance is the
        latent one + NLPD_VAR_FLOOR; the second adds ``nugget`` [m^2] (see the module)."""
        if self._t is None:
            raise ValueError("set_truth must be called before uncertainty")
        if not (np.isfinite(nugget) and nugget >= 0.0):
            raise ValueError(f"nugget must be a finite variance >= 0, got {nugget!r}")
        self._sync(model)
        mean = model.prior_mean + self._K @ model.alpha
        latent = model.kernel.prior_var + np.einsum("ij,ij->i", self._K @ model.C, self._K)
        s2 = np.maximum(latent, 0.0) + NLPD_VAR_FLOOR
        err2 = (mean - self._t) ** 2
        return (*_density_scores(err2, s2), *_density_scores(err2, s2 + nugget))

    def flat_nmse(self, level: float) -> float:
        """NMSE of the flat map at ``level`` (e.g. the prior mean a model starts from)."""
        if self._t is None:
            raise ValueError("set_truth must be called before flat_nmse")
        mse = float(np.mean((level - self._t) ** 2))
        return mse / self._truth_var if self._truth_var > 0 else np.nan


def _density_scores(err2: np.ndarray, s2: np.ndarray) -> tuple[float, float]:
    """(mean negative log normal density, 95 % coverage) of errors^2 ``err2`` under variances ``s2``."""
    nlpd = float(np.mean(0.5 * np.log(2.0 * np.pi * s2) + err2 / (2.0 * s2)))
    return nlpd, float(np.mean(err2 <= Z95 * Z95 * s2))
