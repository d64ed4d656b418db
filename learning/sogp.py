"""Sparse online GP (Csato & Opper 2002; paper section 4.1-4.2).

The prior is f ~ GP(b, k) with a constant mean b (``prior_mean``): the model
learns f - b. A kernel with ``mean_var`` sb2 > 0 adds sb2 to every k, so the
constant itself is uncertain and the data pull the far field to their mean.
The posterior is carried by a basis-vector (BV) set of at most ``capacity``
inputs and three arrays over it:
    mean(x*) = b + alpha^T k*,        var(x*) = k(x*, x*) + k*^T C k*,
    Q = K(BV, BV)^-1,                 k* = [k(x_i, x*)]_i.
A ping (x, y) with Gaussian noise sn2 gives, with m = b + alpha^T k, v = k(x,x) + k^T C k:
    q = (y - m) / (v + sn2),  r = -1 / (v + sn2),  e = Q k,  gamma = k(x,x) - k^T e.
If gamma >= tol * sf2 the point joins the BV set (s = [C k; 1]); otherwise its
effect is projected onto the current set (s = C k + e). Either way
    alpha += q s,   C += r s s^T,
and on joining Q grows by (1/gamma) [e; -1][e; -1]^T. Beyond capacity the entry with
the lowest score |alpha_i| / Q_ii is removed with the paper's re-update; when that
is the newcomer itself, joining then deleting it equals the projected update, which
is what runs (the scores after the join are computed before it).

One rule is ours: after a join, while some entry's residual given the others,
1/Q_ii, is below the novelty threshold, the most redundant entry (largest Q_ii)
is removed by the same re-update. Without it a track of close pings builds a
near-singular K(BV, BV) whose Q, and so every later gamma, is garbage; with it
cond K(BV, BV) <= m * (sf2 + sb2) * m / threshold.

rho is the paper's (Algorithm 2: "if (p, v) replaces some sample in the BV-set,
increase rho"): ``replacements`` counts only the capacity deletions that remove a
BV entry other than the newcomer. A newcomer deleted at once (it had the lowest
score: the BV set is unchanged) counts in ``rejected_newcomers`` and the
conditioning removals in ``removed_redundant``; joins below capacity count nothing.

Re-estimation (``refit_hyperparameters``) fits by LOO-CV on the BV set, refuses
degenerate or useless fits (``learning.refit``), and rebuilds an accepted fit by
replaying pings into an empty state with the new hyperparameters: the BV pings
older than a bounded buffer of the ``history`` most recent pings, then the
buffer, so the rebuilt map keeps what the projected pings taught it.

Storage and numerics (see docs/learning.md): C and Q live in preallocated
Fortran-ordered (capacity + 1)^2 buffers of which only the upper triangle is
read or written, by BLAS symv/syr/syr2 in place, so they are symmetric by
construction and an update allocates only O(m) scratch. Rows and columns beyond
the active BV count are kept exactly zero, so the BLAS calls may run on the full
buffers with zero-padded vectors. Predicted variances are clamped at 0; the
threshold is max(novelty_tol * sf2, GAMMA_FLOOR * (sf2 + sb2)) (see __init__),
so exact and near duplicates cannot make Q singular even with ``novelty_tol=0``;
sb2 <= MAX_MEAN_VAR_RATIO * sf2; and every ``recondition_every`` joins and
removals Q is recomputed from K(BV, BV) by Cholesky. The join update keeps Q the
exact inverse of a kernel matrix perturbed by round-off (backward error ~1e-8
relative on a dense track, where cond K(BV, BV) ~ 1e8 makes |Q K - I| as large
as 1e-3); removals subtract large terms, and the recomputation wipes what they add.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.linalg import LinAlgError, blas, cho_factor, cho_solve

from . import _checks
from .exact import GPPrior, check_hyperparameters
from .history import PingHistory
from .kernels import SquaredExponentialARD
from .loo import search_box
from .refit import MIN_IMPROVEMENT, PIN_TOL, UNSTABLE, RefitReport, judged_fit

#: Novelty, relative to k(x, x), below which a point never joins the BV set, whatever
#: the tolerance. gamma = k(x,x) - k^T Q k carries a rounding error of about
#: eps * cond(K_BV) * k(x,x), and cond(K_BV) grows like 1 / threshold, so the
#: threshold must stay well above sqrt(eps * m) ~ 1e-7 for gamma (and the Q it
#: builds) to keep any accuracy; 1e-7 passed the adversarial duplicate stress test.
GAMMA_FLOOR = 1e-7


#: Largest mean_var / signal_var (sb2 / sf2) the SOGP accepts. Every k carries sb2,
#: so the cancellation in v = k(x,x) + k^T C k and in C grows with sb2 / sf2. On an
#: adversarial stream of exact and near duplicates (the slow stress test, 100,000
#: pings) the implied covariance K + K C K stayed positive definite at ratios 1 and 3,
#: went slightly indefinite (-1e-7 of k(x,x)) at 5 and at 10, and overflowed at 20
#: and 30. The exact GP has no such limit.
MAX_MEAN_VAR_RATIO = 3.0


def sogp_memory_bytes(capacity: int) -> int:
    """Bytes a :class:`SparseOnlineGP` of ``capacity`` holds: its two (capacity + 1)^2 float64
    matrices C and Q; everything else it keeps is O(capacity) (an estimate, before building)."""
    return 2 * (capacity + 1) ** 2 * 8


def check_mean_var_ratio(kernel: SquaredExponentialARD) -> None:
    """Raise ``ValueError`` if the kernel's sb2 exceeds MAX_MEAN_VAR_RATIO x sf2."""
    if kernel.mean_var > MAX_MEAN_VAR_RATIO * kernel.signal_var:
        raise ValueError(f"kernel mean_var must be <= {MAX_MEAN_VAR_RATIO:g} x signal_var for the SOGP, "
                         f"got mean_var={kernel.mean_var!r} with signal_var={kernel.signal_var!r}")


def _symmetric(upper: np.ndarray) -> np.ndarray:
    """Full symmetric matrix from the upper triangle of a square block (a new array)."""
    return np.triu(upper) + np.triu(upper, 1).T


class SOGPBreakdown(FloatingPointError):
    """The SOGP's state (alpha) left the finite numbers: its rank-one updates lost accuracy,
    typically with a noise variance many orders below the prior variance. The model that
    raised it is broken and must not be used further."""


class SparseOnlineGP(GPPrior):
    """Csato-Opper sparse online GP regression with an SE-ARD kernel.

    kernel: prior covariance of the latent field (its ``mean_var`` sb2 included);
    noise_var: observation noise sn2 [target units^2]; capacity: maximum BV set
    size m; novelty_tol: a point joins the BV set when gamma >= novelty_tol * sf2
    (relative to the SE signal variance); recondition_every: changes to Q (joins
    and removals) between its recomputations from K(BV, BV); prior_mean: constant
    prior mean b [target units], what the model predicts far from every BV input
    when sb2 = 0 (with sb2 > 0 the far field goes to b plus sb2 * sum(alpha), the
    data's weighted mean); history: how many of the most recent pings are kept
    for the replay after an accepted refit (memory history * (d + 1) * 8 bytes;
    0 replays the BV pings only).
    """

    def __init__(self, kernel: SquaredExponentialARD, noise_var: float, capacity: int = 100,
                 novelty_tol: float = 1e-6, recondition_every: int = 25, prior_mean: float = 0.0,
                 history: int = 4000):
        super().__init__(kernel, noise_var, prior_mean)
        check_mean_var_ratio(kernel)
        self._capacity = _checks.integer(capacity, "capacity", 1)
        tol = _checks.scalar(novelty_tol, "novelty_tol")
        if not 0.0 <= tol < 1.0:
            raise ValueError(f"novelty_tol must be in [0, 1), got {tol!r}")
        self._novelty_tol = tol
        # The novelty tolerance is relative to sf2, not k(x, x) = sf2 + sb2: gamma is the
        # variance of f(x) given f(BV), and once the set holds one entry f(BV) pins the
        # constant down to a variance below sf2, so every later gamma is below 2 sf2
        # whatever sb2; a tolerance scaled by a large sb2 would refuse every point after
        # the first. The rounding floor is relative to k(x, x): gamma is a difference of
        # two numbers of that size. (At sb2 = 0 both are the same scale.)
        self._threshold = max(tol * kernel.signal_var, GAMMA_FLOOR * kernel.prior_var)
        self._recondition_every = _checks.integer(recondition_every, "recondition_every", 1)
        size, dim = self._capacity + 1, kernel.input_dim
        self._history = PingHistory(_checks.integer(history, "history", 0), dim)
        # Fortran order: the kernel vector's ufuncs then run along the BV axis (kernels.vector).
        self._X = np.zeros((size, dim), order="F")
        self._diff = np.zeros((size, dim), order="F")
        self._y = np.zeros(size)
        self._ping_no = np.zeros(size, dtype=np.int64)  # which ping each BV entry is (for the replay)
        self._alpha = np.zeros(size)
        self._C = np.zeros((size, size), order="F")
        self._Q = np.zeros((size, size), order="F")
        # Zero-padded scratch vectors for the BLAS calls.
        self._k = np.zeros(size)
        self._Ck = np.zeros(size)
        self._e = np.zeros(size)
        self._u = np.zeros(size)
        self._w = np.zeros(size)  # the scores after a join (``_lowest_after_join``)
        self._score = np.zeros(size)
        self._m = 0
        self._n_updates = 0
        self._replacements = 0
        self._rejected_newcomers = 0
        self._removed_redundant = 0
        self._q_changes = 0  # since Q was last recomputed

    # ------------------------------------------------------------------ state
    @property
    def capacity(self) -> int:
        return self._capacity

    @property
    def novelty_tol(self) -> float:
        return self._novelty_tol

    @property
    def n_bv(self) -> int:
        """Current size of the BV set."""
        return self._m

    @property
    def n_updates(self) -> int:
        """Pings absorbed by ``update``/``update_batch`` since construction (a refit keeps it)."""
        return self._n_updates

    @property
    def history(self) -> int:
        """Size of the replay buffer: how many of the most recent pings are kept [pings]."""
        return self._history.size

    @property
    def bv_inputs(self) -> np.ndarray:
        """BV inputs (n_bv, d), a copy."""
        return self._X[: self._m].copy()

    @property
    def bv_targets(self) -> np.ndarray:
        """Observed targets of the BV inputs (n_bv,), a copy."""
        return self._y[: self._m].copy()

    @property
    def alpha(self) -> np.ndarray:
        """Mean weights (n_bv,) of f - prior_mean, a copy."""
        return self._alpha[: self._m].copy()

    @property
    def C(self) -> np.ndarray:
        """Covariance correction (n_bv, n_bv), a symmetric copy."""
        return _symmetric(self._C[: self._m, : self._m])

    @property
    def Q(self) -> np.ndarray:
        """Inverse BV Gram matrix K(BV, BV)^-1 (n_bv, n_bv), a symmetric copy."""
        return _symmetric(self._Q[: self._m, : self._m])

    @property
    def replacements(self) -> int:
        """Capacity deletions that removed a BV entry other than the newcomer (a newcomer
        replaced an old entry, Algorithm 2's event) since the last ``reset_replacements()``."""
        return self._replacements

    @property
    def rejected_newcomers(self) -> int:
        """Joining pings deleted at once because theirs was the lowest score (the BV set
        is unchanged; their information is kept by the projection). Cumulative, never reset."""
        return self._rejected_newcomers

    @property
    def removed_redundant(self) -> int:
        """BV entries removed by the conditioning rule (near duplicates of the others).
        Never counted as replacements. Cumulative, never reset."""
        return self._removed_redundant

    @property
    def rho(self) -> float:
        """The paper's rho: replacements / capacity."""
        return self._replacements / self._capacity

    def reset_replacements(self) -> None:
        """rho = 0 (Algorithm 2, at each plan and re-estimation); the cumulative counters stay."""
        self._replacements = 0

    def scores(self) -> np.ndarray:
        """Deletion scores |alpha_i| / Q_ii of the BV entries (n_bv,)."""
        m = self._m
        return np.abs(self._alpha[:m]) / self._Q.diagonal()[:m]

    # ---------------------------------------------------------------- updates
    def update(self, x, y) -> None:
        """Absorb one observation: input ``x`` (d,) and target ``y`` (scalar)."""
        x = _checks.point(x, "x", self._kernel.input_dim)
        y = _checks.scalar(y, "y")
        self._observe(x, y)

    def update_batch(self, X, y) -> None:
        """Absorb rows of ``X`` (n, d) with targets ``y`` (n,) in order; all checked first."""
        X = _checks.inputs(X, "X", self._kernel.input_dim)
        y = _checks.targets(y, "y", X.shape[0])
        for xi, yi in zip(X, y, strict=True):
            self._observe(xi, float(yi))

    def _observe(self, x: np.ndarray, y: float) -> None:
        """A live ping: absorb it as the next ping number and record it for replay."""
        self._absorb(x, y, self._n_updates)
        self._history.append(x, y)
        self._n_updates += 1

    def _absorb(self, x: np.ndarray, y: float, ping_no: int) -> None:
        # Every step is a BLAS call or a ufunc into a preallocated buffer: at capacity 100
        # the cost is the number of calls, not the flops, so each vector update is one
        # in-place axpy.
        m = self._m
        kxx = self._kernel.prior_var
        k, Ck, e, alpha = self._k, self._Ck, self._e, self._alpha
        # Over the whole buffer (Fortran-contiguous, so BLAS takes it as it is); past m, zeroed.
        self._kernel.vector(self._X, x, out=k, scratch=self._diff)
        k[m:] = 0.0
        blas.dsymv(1.0, self._C, k, y=Ck, overwrite_y=1)
        blas.dsymv(1.0, self._Q, k, y=e, overwrite_y=1)
        var = max(kxx + blas.ddot(k, Ck), 0.0)
        denom = var + self._noise_var
        q = (y - self._prior_mean - blas.ddot(alpha, k)) / denom
        r = -1.0 / denom
        # With Q = (K + E)^-1 for a small round-off E, this gamma and the Q update
        # below give exactly (K' + E')^-1 for the grown K': errors stay backward
        # (a slightly perturbed kernel matrix) instead of being amplified by 1/gamma.
        gamma = kxx - blas.ddot(k, e)
        joins = gamma >= self._threshold
        victim = self._lowest_after_join(q, gamma) if joins and m == self._capacity else None
        if victim == m:
            # The newcomer would be deleted at once. Joining then deleting it is exactly the
            # projected update (docs/learning.md), so that is what runs: Q is left untouched.
            self._rejected_newcomers += 1
            joins = False
        if not joins:
            s = blas.daxpy(e, Ck)  # s = C k + e, in the C k buffer
            blas.daxpy(s, alpha, a=q)
            self._syr(self._C, r, s)
        else:
            self._X[m] = x
            self._y[m] = y
            self._ping_no[m] = ping_no
            Ck[m] = 1.0  # s = [C k; 1]
            blas.daxpy(Ck, alpha, a=q)
            self._syr(self._C, r, Ck)
            e[m] = -1.0
            self._syr(self._Q, 1.0 / gamma, e)
            self._q_changes += 1
            self._m = m + 1
            if victim is not None:
                self._replacements += 1
                self._delete(victim)
            self._restore_conditioning()
            if self._q_changes >= self._recondition_every:
                self._recondition()
        if not math.isfinite(blas.dasum(alpha)):  # O(capacity), no allocation: any inf/NaN shows
            raise SOGPBreakdown(f"SOGP state is no longer finite after ping {ping_no} (noise_var "
                                f"{self._noise_var:.3g} against prior variance {kxx:.3g})")

    def _lowest_after_join(self, q: float, gamma: float) -> int:
        """Which entry a join at capacity would delete: argmin of the scores after it.

        Computed from the state before the join (Ck = C k, e = Q k in their buffers):
        entry i < m would have alpha_i + q (C k)_i and Q_ii + e_i^2 / gamma, the
        newcomer (index m) alpha q and Q 1 / gamma, so score |q| gamma. Ties go to the
        lower index, as argmin over the grown set would give them.
        """
        m = self._m
        after = np.multiply(self._Ck[:m], q, out=self._w[:m])
        after += self._alpha[:m]
        np.abs(after, out=after)
        q_diag = np.square(self._e[:m], out=self._score[:m])
        q_diag *= 1.0 / gamma
        q_diag += self._Q.diagonal()[:m]
        after /= q_diag
        j = int(after.argmin())
        return m if abs(q) * gamma < after[j] else j

    def _restore_conditioning(self) -> None:
        """Delete the most redundant BV entries until every 1/Q_ii >= the novelty threshold.

        1/Q_ii is entry i's residual given all the others; joining shrinks the
        residuals of the entries near the newcomer. Keeping them all above the
        threshold bounds cond K(BV, BV) (lambda_min >= threshold / m), so Q and
        the next novelty stay accurate. The removed entry's information is kept
        by the same projection as a capacity deletion; it counts in ``removed_redundant``.
        """
        limit = 1.0 / self._threshold
        while self._m > 1:
            diag = self._Q.diagonal()[: self._m]
            j = int(np.argmax(diag))
            if diag[j] <= limit:
                return
            self._delete(j)
            self._removed_redundant += 1

    @staticmethod
    def _syr(mat: np.ndarray, scale: float, u: np.ndarray) -> None:
        """Upper triangle of mat += scale * u u^T, in place."""
        out = blas.dsyr(scale, u, a=mat, overwrite_a=1)
        assert out is mat, "BLAS copied the buffer: it must stay Fortran-contiguous"

    def _column(self, mat: np.ndarray, j: int, out: np.ndarray) -> np.ndarray:
        """Column j of the upper-stored active block with entry j (and the padding) zeroed."""
        m = self._m
        out[:j] = mat[:j, j]
        out[j] = 0.0
        out[j + 1 : m] = mat[j, j + 1 : m]
        out[m:] = 0.0
        return out

    def _delete(self, j: int) -> None:
        """Remove BV entry j with the paper's re-update of alpha, C and Q."""
        a_j, c_j, q_j = float(self._alpha[j]), float(self._C[j, j]), float(self._Q[j, j])
        Qj = self._column(self._Q, j, self._e)
        Cj = self._column(self._C, j, self._Ck)
        blas.daxpy(Qj, self._alpha, a=-a_j / q_j)
        # C + c Qj Qj^T / q^2 - (Qj Cj^T + Cj Qj^T) / q  ==  C + u v^T + v u^T
        # with u = -Qj / q and v = Cj + (c / 2) u: one symmetric rank-2 update.
        u = np.multiply(Qj, -1.0 / q_j, out=self._u)
        v = blas.daxpy(u, Cj, a=0.5 * c_j)  # in the Cj buffer
        out = blas.dsyr2(1.0, u, v, a=self._C, overwrite_a=1)
        assert out is self._C, "BLAS copied the buffer: it must stay Fortran-contiguous"
        self._syr(self._Q, -1.0 / q_j, Qj)
        self._q_changes += 1
        self._move_last_into(j)

    def _move_last_into(self, j: int) -> None:
        """Fill slot j with the last BV entry and zero the freed last slot."""
        last = self._m - 1
        if j != last:
            self._X[j] = self._X[last]
            self._y[j] = self._y[last]
            self._ping_no[j] = self._ping_no[last]
            self._alpha[j] = self._alpha[last]
            for mat in (self._C, self._Q):
                mat[:j, j] = mat[:j, last]
                mat[j, j] = mat[last, last]
                mat[j, j + 1 : last] = mat[j + 1 : last, last]
        self._alpha[last] = 0.0
        for mat in (self._C, self._Q):
            mat[: last + 1, last] = 0.0
        self._m = last

    def _recondition(self) -> None:
        """Recompute Q = K(BV, BV)^-1 from scratch; keep the propagated Q if K will not factor."""
        m = self._m
        self._q_changes = 0
        X = self._X[:m]
        try:
            self._Q[:m, :m] = cho_solve(cho_factor(self._kernel.matrix(X, X), lower=True), np.eye(m))
        except LinAlgError:
            pass  # K(BV, BV) numerically singular: the propagated Q is the better inverse

    # ------------------------------------------------------------- prediction
    def _cross(self, X) -> tuple[np.ndarray, np.ndarray]:
        X = _checks.inputs(X, "X", self._kernel.input_dim)
        return X, self._kernel.matrix(X, self._X[: self._m])

    def predict(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Latent posterior mean and variance at ``X`` (n, d); each (n,), variance >= 0."""
        X, Ks = self._cross(X)
        var = self._kernel.prior_var + np.einsum("ij,ij->i", Ks @ self.C, Ks)
        return self._prior_mean + Ks @ self._alpha[: self._m], np.maximum(var, 0.0)

    def predict_cov(self, X) -> np.ndarray:
        """Latent posterior covariance at ``X`` (n, d), shape (n, n), symmetric."""
        X, Ks = self._cross(X)
        cov = self._kernel.matrix(X, X) + Ks @ self.C @ Ks.T
        return 0.5 * (cov + cov.T)

    # -------------------------------------------------------- hyperparameters
    def replay_pings(self) -> tuple[np.ndarray, np.ndarray]:
        """Inputs (n, d) and targets (n,) that a rebuild replays, in the order they were absorbed.

        They are the BV pings older than the replay buffer, then every buffered ping:
        with a buffer that holds every ping, exactly the pings absorbed so far.
        """
        _, X, y = self._replay_set()
        return X, y

    def _replay_set(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ping numbers, inputs, targets) of ``replay_pings``."""
        numbers, X, y = self._history.pings()
        m = self._m
        older = np.flatnonzero(self._ping_no[:m] < self._history.first)
        older = older[np.argsort(self._ping_no[older], kind="stable")]
        return (np.concatenate((self._ping_no[older], numbers)), np.vstack((self._X[older], X)),
                np.concatenate((self._y[older], y)))

    def with_hyperparameters(self, kernel: SquaredExponentialARD, noise_var: float,
                             prior_mean: float | None = None) -> "SparseOnlineGP":
        """A new model with these hyperparameters, as if it had absorbed ``replay_pings()`` (self unchanged).

        ``prior_mean`` [target units]: None keeps this model's. The replayed pings
        go through the online update into an empty state, so points the new kernel
        finds redundant are projected and the capacity rule runs again. The new
        model has a copy of this one's replay buffer, its ``n_updates``,
        ``rejected_newcomers`` and ``removed_redundant`` (the replay is not counted),
        and ``replacements`` 0 (rho counts from the rebuild). Cost O(n m^2) for n
        replayed pings and capacity m.
        """
        check_hyperparameters(kernel, noise_var)
        if kernel.input_dim != self._kernel.input_dim:
            raise ValueError(f"kernel must have input_dim {self._kernel.input_dim}, got {kernel.input_dim}")
        if prior_mean is None:
            prior_mean = self._prior_mean
        model = SparseOnlineGP(kernel, noise_var, self._capacity, self._novelty_tol, self._recondition_every,
                               prior_mean, history=0)
        for number, x, y in zip(*self._replay_set(), strict=True):
            model._absorb(x, float(y), int(number))
        model._history = self._history.copy()
        model._n_updates = self._n_updates
        model._rejected_newcomers = self._rejected_newcomers
        model._removed_redundant = self._removed_redundant
        model._replacements = 0
        return model

    def refit_hyperparameters(self, method: str = "lbfgs", bounds=None, recentre: bool = True,
                              pin_tol: float = PIN_TOL, min_improvement: float = MIN_IMPROVEMENT,
                              noise_floor: bool = False, tie_mean_var: bool = False, **options) -> RefitReport:
        """Re-estimate (kernel, noise_var) by LOO-CV on the BV set; apply the fit only if it is sound.

        The fit runs on the BV inputs and the BV targets less the new prior mean:
        their mean with ``recentre`` (default), else the current prior mean. The
        kernel's ``mean_var`` is held fixed, or with ``tie_mean_var`` in proportion to
        sf2 (``learning.loo``). ``method`` ("lbfgs" or the paper's
        "gradient_ascent"), ``bounds`` and ``options`` (max_iter, learning_rate,
        tol) go to ``fit_hyperparameters``.

        The fit is rejected (``learning.refit``) when a fitted log hyperparameter
        lies within ``pin_tol`` of its bound (with a fixed sb2 > 0 the box's low end for
        log sf2 is raised to log(sb2 / MAX_MEAN_VAR_RATIO); a tied sb2 keeps its ratio,
        which the model already satisfies), or when it raises
        the LOO log-likelihood of the BV set over the current hyperparameters'
        by less than ``min_improvement`` nats, or when the rebuild with the fit breaks down
        numerically (reason "unstable", ``SOGPBreakdown``'s message kept; measured on an ocean
        trial at sn2 / (sf2 + sb2) ~ 4e-5); with ``noise_floor`` the low end of the
        box's noise row is a stated floor, and a fit there is accepted (``learning.refit``).
        A rejected fit changes nothing, not even
        ``replacements``: the caller resets rho if it wants to (Algorithm 2 does).
        An accepted fit rebuilds the model in place by ``with_hyperparameters``
        (replaying the buffered pings: O(history m^2)) and so zeroes
        ``replacements``. Returns the ``RefitReport``. Raises ``ValueError`` with
        fewer than 2 BV entries or a bad argument (model unchanged).
        """
        if self._m < 2:
            raise ValueError(f"refit_hyperparameters needs at least 2 BV entries, have {self._m}")
        if not isinstance(recentre, bool):
            raise ValueError(f"recentre must be True or False, got {recentre!r}")
        targets = self.bv_targets
        centre = float(np.mean(targets)) if recentre else self._prior_mean
        report = judged_fit(self.bv_inputs, targets - centre, self._kernel, self._noise_var,
                            (self._prior_mean, centre), method=method,
                            bounds=self._fit_box(bounds, tie_mean_var), pin_tol=pin_tol,
                            min_improvement=min_improvement, noise_floor=noise_floor,
                            tie_mean_var=tie_mean_var, **options)
        if not report.accepted:
            return report
        fit = report.hyperparameters_after
        n_replayed = len(self.replay_pings()[1])
        try:
            rebuilt = self.with_hyperparameters(fit.kernel, fit.noise_var, fit.prior_mean)
        except SOGPBreakdown as err:
            return replace(report, accepted=False, reason=UNSTABLE, message=str(err))
        self.__dict__.update(rebuilt.__dict__)
        return replace(report, n_replayed=n_replayed)

    def _fit_box(self, bounds, tie_mean_var: bool) -> np.ndarray:
        """The refit's search box: ``bounds`` (or the default around the current values) with,
        for a fixed sb2, log sf2 kept above log(sb2 / MAX_MEAN_VAR_RATIO), so no fit leaves the
        SOGP's valid range (a fit pressed against that floor is pinned, hence rejected)."""
        theta = np.concatenate((self._kernel.log_params, [np.log(self._noise_var)]))
        box = search_box(bounds, theta)
        if self._kernel.mean_var > 0.0 and not tie_mean_var:
            floor = np.log(self._kernel.mean_var / MAX_MEAN_VAR_RATIO) + 1e-9  # + a hair against round-off
            if box[0, 1] < floor:
                raise ValueError(f"bounds: the signal_var row ends at log sf2 = {box[0, 1]!r}, below "
                                 f"log(mean_var / {MAX_MEAN_VAR_RATIO:g}) = {floor!r}")
            box[0, 0] = max(box[0, 0], floor)
        return box
