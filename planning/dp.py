"""The paper's dynamic programme (Algorithm 1) for picking n informative cells.

With S the measurement covariance over all k candidates X and P = S^-1, the
chain-rule approximation of I(Z_{x_1:n}; Z_{X\\x_1:n}) has the stage gains

    g(x | A) = I(Z_x; Z_{X \\ (A u {x})} | Z_A) = H(Z_x | Z_A) - H(Z_x | Z_{X\\{x}})
             = 1/2 log( var(Z_x | Z_A) * P[x, x] ),

where A = x_1:i-1 is the path so far (g(x | {}) is the base case V_1). The
recursion is

    V_1(x) = g(x | {}),
    V_i(x) = max over x' with x not on path(x') of  V_{i-1}(x') + g(x | path(x')),

path(x') being the stage-(i-1) path ending in x' recovered by the back pointers.
It is a Viterbi-style search over k states per stage: O(n k^2) gain evaluations.

Vectorisation: every stage-i state x keeps a factor G_x (i, k) with
var(Z_y | Z_path(x)) = S[y, y] - sum_j G_x[j, y]^2 (an incremental Cholesky of
S over its path), so all k^2 gains of a stage are one array operation, and
extending the best predecessor's factor by the new row
(S[:, x] - G^T G[:, x]) / sqrt(var(Z_x | path)) is one einsum over all x.

Ties (values within :data:`~planning.ties.TIE_RTOL` relative, i.e. equal up to
round-off; an empty model on a symmetric grid makes every mirror image of a
plan tie): each stage's best predecessor is the lowest-indexed one of those that
tie, and the result lists every distinct plan that ties with the best at the
last stage (up to :data:`MAX_TIES`), so that the caller can choose among them
on other grounds (the informative planner: the shortest route). Which plan wins
never depends on round-off, hence not on the machine or the BLAS build.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import positive_int
from .mi import precision_diag
from .ties import first_max, ties_with

#: Most tied plans listed in DPResult.ties (a model that knows everything makes
#: every plan worth 0 nats, and all k^2 last-stage pairs would tie).
MAX_TIES = 16


@dataclass(frozen=True)
class DPResult:
    """Outcome of :func:`informative_dp`.

    indices: (n,) chosen candidate indices, in DP stage order x_1..x_n: the
        first of ``ties`` unless a caller chose another of them.
    value: max V_n [nats], the approximate MI of the best plan (every tie is
        within TIE_RTOL of it).
    values: (n, k) the tables V_i(x); -inf where a state is unreachable.
    back: (n, k) back pointers (index of the best stage-(i-1) state; -1 at stage 1).
    ties: the distinct plans (index sets, stage order) whose value ties with
        ``value``: every last-stage pair (stage-(n-1) path of x', cell x) that
        does, ordered by x then x' (for n = 1: the tied cells), at most MAX_TIES.
    """

    indices: np.ndarray
    value: float
    values: np.ndarray
    back: np.ndarray
    ties: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class DPCost:
    """What :func:`informative_dp` costs over k candidates and n stages.

    gains: stage-gain evaluations, n k^2 (each stage scores every (state, cell) pair);
    memory_bytes: the two (n, k, k) float64 factor buffers (n = 1 needs none), which dominate.
    """

    gains: int
    memory_bytes: int


def dp_cost(k: int, n: int) -> DPCost:
    """The cost of the DP over ``k`` candidate cells and ``n`` waypoints, before running it."""
    k, n = positive_int(k, "k"), positive_int(n, "n_waypoints")
    return DPCost(gains=n * k * k, memory_bytes=0 if n == 1 else 2 * n * k * k * 8)


def informative_dp(cov_z, n: int) -> DPResult:
    """Run the DP over the (k, k) positive-definite measurement covariance ``cov_z``.

    Ties up to round-off go to the lowest index (see the module docstring), so
    the result is deterministic and the same on every machine.
    """
    cov_z = np.asarray(cov_z, dtype=float)
    k = len(cov_z)
    n = positive_int(n, "n_waypoints")
    if n > k:
        raise ValueError(f"n_waypoints={n} exceeds the {k} free candidate cells")
    pdiag = precision_diag(cov_z)
    # var(Z_x | everything else) = 1 / P[x, x] is the floor of every conditional
    # variance; clamping to it keeps round-off from producing negative gains.
    floor = 1.0 / pdiag
    diag = np.diag(cov_z)

    values = np.full((n, k), -np.inf)
    back = np.full((n, k), -1, dtype=int)
    values[0] = 0.5 * np.log(np.maximum(diag, floor) * pdiag)
    if n == 1:
        return _result(values, back, None)
    # factor[j, s, :] is row j of state s's factor; two buffers, swapped each stage,
    # so extending the paths copies each surviving row once. Every (k, k) temporary
    # of a stage lives in a buffer allocated once: at k ~ 150 each would be a fresh
    # mmap (and its page faults) per array operation.
    factor = np.empty((n, k, k))
    spare = np.empty((n, k, k))
    factor[0] = cov_z / np.sqrt(diag)[:, None]                        # path (s,): S[s, :] / sqrt(S[s, s])
    cond_var = diag[None, :] - factor[0] ** 2                         # (state, cell)
    next_var, gains, total, cross = (np.empty((k, k)) for _ in range(4))
    on_path = np.eye(k, dtype=bool)                                   # (state, cell)
    rows = np.arange(k)

    for i in range(1, n):
        np.maximum(cond_var, floor[None, :], out=gains)                # gains = 1/2 log(max(var, floor) P_xx)
        gains *= pdiag[None, :]
        np.log(gains, out=gains)
        gains *= 0.5
        np.add(values[i - 1][:, None], gains, out=total)
        total[on_path] = -np.inf
        best = first_max(total, axis=0)                               # best predecessor of each cell
        values[i] = total[best, rows]
        back[i] = best
        if i == n - 1:
            break                                                     # no stage left to extend for
        reachable = np.isfinite(values[i])
        for j in range(i):
            np.take(factor[j], best, axis=0, out=spare[j])
        factor, spare = spare, factor
        coef = factor[:i, rows, rows]                                 # G_prev[:, x] for each x: (i, cell)
        np.einsum("jx,jxy->xy", coef, factor[:i], out=cross)
        np.subtract(cov_z, cross, out=cross)                          # cov(Z_x, Z_y | path(prev))
        pivot = np.where(reachable, cond_var[best, rows], 1.0)
        cross /= np.sqrt(np.maximum(pivot, floor))[:, None]
        factor[i] = 0.0                                               # rows of unreachable states
        np.copyto(factor[i], cross, where=reachable[:, None])
        np.take(cond_var, best, axis=0, out=next_var)
        np.square(factor[i], out=cross)
        np.subtract(next_var, cross, out=next_var)
        cond_var, next_var = next_var, cond_var
        on_path = on_path[best]
        on_path[rows, rows] = True
    return _result(values, back, total)


def _path(back: np.ndarray, stage: int, state: int) -> list[int]:
    """Cells x_1..x_stage+1 of the stage-``stage`` (0-based) path ending in ``state``, from the back pointers."""
    path = [state]
    for i in range(stage, 0, -1):
        path.append(int(back[i, path[-1]]))
    return path[::-1]


def _result(values: np.ndarray, back: np.ndarray, last_total: np.ndarray | None) -> DPResult:
    """The DPResult with its tied plans; ``last_total`` (k, k): the last stage's (predecessor, cell) values."""
    n = values.shape[0]
    best = float(values[-1].max())
    if last_total is None:                                            # n = 1: a plan is one cell
        plans = [[int(x)] for x in np.nonzero(ties_with(values[0], best))[0]]
    else:
        cells, preds = np.nonzero(ties_with(last_total, best).T)      # ordered by cell, then predecessor
        plans = [_path(back, n - 2, int(p)) + [int(x)] for x, p in zip(cells, preds, strict=True)]
    ties, seen = [], set()
    for plan in plans:
        if frozenset(plan) not in seen and len(ties) < MAX_TIES:
            seen.add(frozenset(plan))
            ties.append(np.array(plan))
    return DPResult(indices=ties[0], value=best, values=values, back=back, ties=tuple(ties))
