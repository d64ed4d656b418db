"""The joint information of a route's pings, and the DP over route-valued stages that maximises it.

Objective (docs/planning.md, "Informative paths"): a route pings c_q times at support
node q (planning.legs attributes each ping to its nearest node); with Sigma the
model's latent posterior covariance over the nodes and s2 the noise variance,

    J(route) = I(f; Y_route) = 1/2 log det(I + W Sigma_QQ W / s2),   W = diag(sqrt(c_q)),

which equals 1/2 log det(I + Sigma_pp / s2) over the individual pings (Sylvester's
determinant identity: Sigma_pp = E Sigma_QQ E^T with E the ping-to-node incidence,
E^T E = W^2). J is monotone and submodular in the pings, and a node pinged again gains
only what averaging the noise gains, so a route over its own pings scores less than
one over new water.

Search: the paper's DP (Algorithm 1) with legs for stages. A state is the node a
route of i legs ends at; V_i(x) = max over legs x' -> x of V_{i-1}(x') + g(leg | path(x')),
g being the leg's information given the pings of the best stage-(i-1) route to x'
(path(x') from the back pointers), which is exact by the chain rule
J(A u B) = J(A) + J(B | A). V_i(x) is therefore the exact J of a real route; the DP is
exhaustive for two legs and a lower bound of the best route beyond (one route kept
per end node, as in the paper). Each state keeps the factor G (r, k) of what its route
taught the model, posterior = Sigma - G^T G, so a stage is one batched (E, m, m)
Cholesky over its E legs of at most m nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import finite
from .legs import Legs
from .ties import first_max

#: Jitter tried in turn, in units of the noise variance, if a leg's matrix is not PD by round-off.
_JITTERS = (0.0, 1e-10, 1e-8, 1e-6)


@dataclass(frozen=True)
class RouteResult:
    """A route found by :func:`route_dp`.

    nodes: (L,) its waypoints as support-node indices, in visiting order.
    value: J [nats], the joint information of its pings.
    pings: the pings it takes.
    """

    nodes: np.ndarray
    value: float
    pings: float

    @property
    def rate(self) -> float:
        """Information per ping [nats] (0 for a route without pings)."""
        return self.value / self.pings if self.pings > 0 else 0.0


def _cholesky(mat: np.ndarray, noise_var: float, name: str) -> np.ndarray:
    """Batched lower Cholesky factor of ``mat`` (..., m, m), jittered only if round-off needs it."""
    eye = np.eye(mat.shape[-1])
    for jitter in _JITTERS:
        try:
            return np.linalg.cholesky(mat + jitter * noise_var * eye)
        except np.linalg.LinAlgError:
            continue
    raise ValueError(f"{name} is not positive definite even with jitter {_JITTERS[-1]} x noise_var")


def _leg_matrices(cov: np.ndarray, noise_var: float, blocks: list[np.ndarray], src: np.ndarray,
                  legs: Legs) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """For each leg: its start state's factor blocks at the leg's nodes ((E, m, m_j) each),
    sqrt(counts) (E, m), and the Cholesky factor (E, m, m) of W Sigma_LL|path W + s2 I, the
    measurement covariance of its pings given the route to its first node."""
    nodes = legs.nodes
    g_leg = [b[src[:, None], :, nodes] for b in blocks]                 # (E, m, m_j): G_j[:, L]^T
    cond = cov[nodes[:, :, None], nodes[:, None, :]] - _factor_product(g_leg, [g.transpose(0, 2, 1) for g in g_leg])
    w = np.sqrt(legs.counts)
    chol = _cholesky(w[:, :, None] * cond * w[:, None, :] + noise_var * np.eye(nodes.shape[1]),
                     noise_var, "the model's covariance over a leg")
    return g_leg, w, chol


def _factor_product(left: list[np.ndarray], right: list[np.ndarray]) -> np.ndarray | float:
    """sum_j left_j @ right_j over the factor blocks (batched matrix products; 0 with no blocks)."""
    return sum((a @ b for a, b in zip(left, right)), 0.0)


def leg_gains(chol: np.ndarray, noise_var: float) -> np.ndarray:
    """g = 1/2 log det(I + W A W / s2) [nats] per leg from its Cholesky factor (padding adds 0)."""
    diag = np.diagonal(chol, axis1=1, axis2=2)
    return np.sum(np.log(diag), axis=1) - 0.5 * diag.shape[1] * np.log(noise_var)


def _incoming(legs: Legs, k: int) -> np.ndarray:
    """(k, d) indices of the legs ending at each node, in leg order, padded with -1."""
    counts = np.bincount(legs.dst, minlength=k)
    table = np.full((k, max(1, int(counts.max(initial=0)))), -1, dtype=int)
    order = np.argsort(legs.dst, kind="stable")
    slot = np.arange(len(order)) - np.repeat(np.cumsum(counts) - counts, counts)
    table[legs.dst[order], slot] = order
    return table


def route_information(cov, noise_var: float, nodes, counts) -> float:
    """J [nats] of c pings at each support node (``counts`` (p,)) of ``nodes`` (p,), with
    ``cov`` (k, k) the latent covariance over the nodes and ``noise_var`` > 0."""
    nodes = np.asarray(nodes, dtype=int)
    w = np.sqrt(np.asarray(counts, dtype=float))
    sub = np.asarray(cov)[np.ix_(nodes, nodes)]
    mat = np.eye(len(nodes)) + w[:, None] * sub * w[None, :] / noise_var
    return 0.5 * float(np.linalg.slogdet(mat)[1])


def route_dp(cov, noise_var: float, stages: list[Legs], roots: np.ndarray | None = None) -> RouteResult:
    """The best route the DP finds over ``stages`` (one :class:`Legs` per leg of the route).

    cov: (k, k) latent posterior covariance over the support nodes [depth units^2].
    noise_var: measurement noise variance (> 0) [same units].
    stages: the legs offered at each stage; legs with ``src`` -1 start at the route's start.
    roots: None for a route from the start (the first stage's legs have ``src`` -1);
        else the (k,) bool nodes a free route may begin at (value 0, no pings yet).

    The route ends at the best state of the last stage with a reachable state; ties
    (within TIE_RTOL) go to the lowest node index, and each state's best predecessor to
    the first leg in ``stages``' order.
    """
    cov = np.asarray(cov, dtype=float)
    noise_var = finite(noise_var, "noise_var", gt=0)
    k = len(cov)
    # States: the k nodes plus, at index k (= -1), the start of a rooted route.
    value = np.full(k + 1, -np.inf)
    if roots is None:
        value[k] = 0.0
    else:
        value[:k][np.asarray(roots, dtype=bool)] = 0.0
    pings = np.zeros(k + 1)
    # The states' factors, one (k + 1, m, k) block of rows per stage so far (row k: the start's,
    # which stays zero); a stage gathers each block once for the states it keeps.
    blocks: list[np.ndarray] = []
    backs, values, all_pings = [], [], []
    for legs in stages:
        src = np.where(legs.src < 0, k, legs.src)
        g_leg, w, chol = _leg_matrices(cov, noise_var, blocks, src, legs)
        total = np.append(value[src] + leg_gains(chol, noise_var), -np.inf)   # [-1]: padding
        table = _incoming(legs, k)
        best = table[np.arange(k), first_max(total[table], axis=1)]     # leg into each node, or -1
        reached = (best >= 0) & np.isfinite(total[best])
        e = np.where(reached, best, 0)
        kept = [np.concatenate([b[src[e]], b[-1:]]) for b in blocks]   # (k + 1, m_j, k) each
        # The chosen legs' new rows: M^-1 W (Sigma_L: - G_L^T G) for each node (M is m x m).
        cross = cov[legs.nodes[e]] - _factor_product([g[e] for g in g_leg], [b[:k] for b in kept])
        rows = np.einsum("eij,ejq->eiq", np.linalg.inv(chol[e]), w[e][:, :, None] * cross)
        blocks = kept + [np.concatenate([rows, np.zeros((1,) + rows.shape[1:])])]
        for b in blocks:
            b[:k][~reached] = 0.0
        value = np.append(np.where(reached, total[best], -np.inf), -np.inf)
        pings = np.append(np.where(reached, pings[src[e]] + legs.pings[e], 0.0), 0.0)
        backs.append(np.where(reached, legs.src[e], -2))                # -2: unreachable
        values.append(value[:k])
        all_pings.append(pings[:k])
    return _best(values, all_pings, backs)


def _best(values: list[np.ndarray], pings: list[np.ndarray], backs: list[np.ndarray]) -> RouteResult:
    """The route ending at the best state of the last stage that reached any."""
    for stage in range(len(values) - 1, -1, -1):
        if np.isfinite(values[stage]).any():
            end = int(first_max(values[stage]))
            break
    else:
        raise ValueError("no feasible route: every leg from the start crosses land or leaves the area")
    nodes = [end]
    for i in range(stage, -1, -1):
        prev = int(backs[i][nodes[-1]])
        if prev < 0:
            break                                                       # reached the start
        nodes.append(prev)
    return RouteResult(nodes=np.array(nodes[::-1]), value=float(values[stage][end]),
                       pings=float(pings[stage][end]))
