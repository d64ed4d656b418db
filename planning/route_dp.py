"""What a route's pings, all of them, teach the model, and the DP over route-valued stages
that maximises it.

Objectives (docs/planning.md, "Informative paths"): a route pings c_q times at support
node q (planning.legs attributes each ping to its nearest node); with Sigma the
model's latent posterior covariance over the k nodes, s2 the noise variance and
W = diag(sqrt(c_q)) over the pinged nodes L,

* "variance" (default): the posterior variance the pings remove, summed over all k
  nodes (the map's integrated variance, a stand-in for its expected squared error),
      J = tr(Sigma) - tr(Sigma | Y) = tr(Sigma_:L W (W Sigma_LL W + s2 I)^-1 W Sigma_L:)   [depth units^2];
* "information": the joint mutual information of the pings and the field,
      J = I(f; Y) = 1/2 log det(I + W Sigma_LL W / s2)   [nats],
  which equals 1/2 log det(I + Sigma_pp / s2) over the individual pings (Sylvester:
  Sigma_pp = E Sigma_LL E^T with E the ping-to-node incidence, E^T E = W^2). It depends
  on the pinged nodes only, so it does not prefer a line that informs many nodes (in the
  middle of the lake) to one that informs few (along the shore): measured worse.

Both are exact for c pings at q itself (c pings = one with noise s2 / c), monotone in
the pings, and a node pinged again gains only what averaging the noise gains, so a
route over its own pings scores less than one over new water.

Search: the paper's DP (Algorithm 1) with legs for stages. A state is the node a
route of i legs ends at; V_i(x) = max over legs x' -> x of V_{i-1}(x') + g(leg | path(x')),
g being the leg's gain given the pings of the best stage-(i-1) route to x'
(path(x') from the back pointers), which is exact by the chain rule
J(A u B) = J(A) + J(B | A) (both objectives are differences of a function of the
posterior before and after). V_i(x) is therefore the exact J of a real route; the DP is
exhaustive for two legs and a lower bound of the best route beyond (one route kept
per end node, as in the paper). Each state keeps the factor G (r, k) of what its route
taught the model, posterior = Sigma - G^T G; a stage conditions, per state, the rows of
the nodes its legs ping (one small product each), then is one batched (E, m, m)
Cholesky over its E legs of at most m nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import finite
from .legs import Legs
from .ties import first_max

#: The objectives a route can be valued by.
OBJECTIVES = ("variance", "information")
#: Jitter tried in turn, in units of the noise variance, if a leg's matrix is not PD by round-off.
_JITTERS = (0.0, 1e-10, 1e-8, 1e-6)


@dataclass(frozen=True)
class RouteResult:
    """A route found by :func:`route_dp`.

    nodes: (L,) its waypoints as support-node indices, in visiting order.
    value: J of its pings (see the module docstring for the units).
    pings: the pings it takes.
    """

    nodes: np.ndarray
    value: float
    pings: float

    @property
    def rate(self) -> float:
        """J per ping (0 for a route without pings)."""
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


@dataclass(frozen=True)
class _StageLegs:
    """One stage's legs, each given the route to its first node (the posterior there).

    chol: (E, m, m) Cholesky factors M of B = W Sigma_LL|path W + s2 I, the covariance of a
        leg's pings; minv: their inverses.
    gram: (E, m, m) W (Sigma_L:|path Sigma_:L|path) W, for the variance objective.
    rows_near: (S, n, k) per state with legs, the posterior rows of the nodes its legs ping;
    src, local: (E,), (E, m) which of those states and which of its rows each leg slot reads;
    w: (E, m) sqrt(counts).
    """

    chol: np.ndarray
    minv: np.ndarray
    gram: np.ndarray
    rows_near: np.ndarray
    src: np.ndarray
    local: np.ndarray
    w: np.ndarray

    def gains(self, noise_var: float, objective: str) -> np.ndarray:
        """Each leg's gain: 1/2 log det(B / s2) [nats], or tr(B^-1 W Sigma_L: Sigma_:L W), the
        posterior variance it removes summed over the nodes [depth units^2]."""
        if objective == "information":
            diag = np.diagonal(self.chol, axis1=1, axis2=2)
            return np.sum(np.log(diag), axis=1) - 0.5 * diag.shape[1] * np.log(noise_var)
        return np.einsum("eij,ejl,eil->e", self.minv, self.gram, self.minv, optimize=True)

    def rows(self, e: np.ndarray) -> np.ndarray:
        """(n, m, k) the rows legs ``e`` add to their state's factor: M^-1 W Sigma_L:|path."""
        cross = self.rows_near[self.src[e][:, None], self.local[e]]      # Sigma_L:|path (n, m, k)
        return self.minv[e] @ (self.w[e][:, :, None] * cross)


def _stage_legs(cov: np.ndarray, noise_var: float, factor: np.ndarray, src: np.ndarray,
                legs: Legs) -> _StageLegs:
    """The legs of a stage given their start states' factors ``factor`` (r, k + 1, k).

    Per state with legs, the posterior rows of the nodes its legs ping are formed once, in
    one batched product over those states (``near``: each one's nodes, padded with node 0).
    """
    k = len(cov)
    pairs, slot_pair = np.unique(src[:, None] * k + legs.nodes, return_inverse=True)
    slot_pair = slot_pair.reshape(legs.nodes.shape)
    state, node = np.divmod(pairs, k)
    used, compact = np.unique(state, return_inverse=True)              # the states with legs
    rank = np.arange(len(pairs)) - np.searchsorted(state, state)        # position in its state's list
    near = np.zeros((len(used), int(rank.max()) + 1), dtype=int)
    near[compact, rank] = node
    rows_near = cov[near]                                               # (S, n, k)
    if len(factor):
        f_used = factor[:, used]                                        # (r, S, k)
        g_near = np.take_along_axis(f_used, near[None], axis=2)         # (r, S, n)
        rows_near -= g_near.transpose(1, 2, 0) @ f_used.transpose(1, 0, 2)
    src = np.searchsorted(used, src)                                    # legs' states, compacted
    local = rank[slot_pair]                                             # (E, m)
    gram_near = rows_near @ rows_near.transpose(0, 2, 1)                # (S, n, n)
    w = np.sqrt(legs.counts)
    cond = rows_near[src[:, None, None], local[:, :, None], legs.nodes[:, None, :]]   # Sigma_LL|path
    chol = _cholesky(w[:, :, None] * cond * w[:, None, :] + noise_var * np.eye(legs.nodes.shape[1]),
                     noise_var, "the model's covariance over a leg")
    gram = gram_near[src[:, None, None], local[:, :, None], local[:, None, :]]
    return _StageLegs(chol=chol, minv=np.linalg.inv(chol), gram=w[:, :, None] * gram * w[:, None, :],
                      rows_near=rows_near, src=src, local=local, w=w)


def _incoming(legs: Legs, k: int) -> np.ndarray:
    """(k, d) indices of the legs ending at each node, in leg order, padded with -1."""
    counts = np.bincount(legs.dst, minlength=k)
    table = np.full((k, max(1, int(counts.max(initial=0)))), -1, dtype=int)
    order = np.argsort(legs.dst, kind="stable")
    slot = np.arange(len(order)) - np.repeat(np.cumsum(counts) - counts, counts)
    table[legs.dst[order], slot] = order
    return table


def route_objective(cov, noise_var: float, nodes, counts, objective: str = "variance") -> float:
    """J of c pings at each support node (``counts`` (p,)) of ``nodes`` (p,), with ``cov`` (k, k)
    the latent covariance over the nodes and ``noise_var`` > 0: the summed posterior variance
    removed over all k nodes [depth units^2] ("variance") or I(f; Y) [nats] ("information")."""
    check_objective(objective)
    nodes = np.asarray(nodes, dtype=int)
    w = np.sqrt(np.asarray(counts, dtype=float))
    cov = np.asarray(cov)
    sub = w[:, None] * cov[np.ix_(nodes, nodes)] * w[None, :]
    if objective == "information":
        return 0.5 * float(np.linalg.slogdet(np.eye(len(nodes)) + sub / noise_var)[1])
    cross = w[:, None] * cov[nodes]
    return float(np.sum(cross * np.linalg.solve(sub + noise_var * np.eye(len(nodes)), cross)))


def check_objective(objective: str) -> str:
    """``objective`` if it is one of OBJECTIVES, else ValueError naming it."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    return objective


def route_dp(cov, noise_var: float, stages: list[Legs], roots: np.ndarray | None = None,
             objective: str = "variance", choose: str = "value") -> RouteResult:
    """The best route the DP finds over ``stages`` (one :class:`Legs` per leg of the route).

    cov: (k, k) latent posterior covariance over the support nodes [depth units^2].
    noise_var: measurement noise variance (> 0) [same units].
    stages: the legs offered at each stage; legs with ``src`` -1 start at the route's start.
    roots: None for a route from the start (the first stage's legs have ``src`` -1);
        else the (k,) bool nodes a free route may begin at (value 0, no pings yet).
    objective: "variance" (posterior variance removed, summed over the nodes) or
        "information" (I(f; Y)); see the module docstring.
    choose: which of the last stage's routes (one per end node, each the best J to that
        node) is returned: the largest J ("value": for two legs the best route of all) or
        the largest J per ping ("rate").

    The route ends at the best state of the last stage with a reachable state; ties
    (within TIE_RTOL) go to the lowest node index, and each state's best predecessor to
    the first leg in ``stages``' order.
    """
    cov = np.asarray(cov, dtype=float)
    noise_var = finite(noise_var, "noise_var", gt=0)
    check_objective(objective)
    if choose not in ("value", "rate"):
        raise ValueError(f"choose must be 'value' or 'rate', got {choose!r}")
    k = len(cov)
    # States: the k nodes plus, at index k (= -1), the start of a rooted route.
    value = np.full(k + 1, -np.inf)
    if roots is None:
        value[k] = 0.0
    else:
        value[:k][np.asarray(roots, dtype=bool)] = 0.0
    pings = np.zeros(k + 1)
    # factor[:r, s] (r, k): what state s's route taught the model, posterior = Sigma - G^T G;
    # state k is the start's (empty route), kept zero. Two buffers, rows first and swapped
    # per stage, so extending the routes copies each surviving row once.
    total_rows = sum(legs.nodes.shape[1] for legs in stages)
    factor, spare = np.zeros((total_rows, k + 1, k)), np.zeros((total_rows, k + 1, k))
    r = 0
    backs, values, all_pings = [], [], []
    for legs in stages:
        # Legs from states no route reaches yet cannot extend one: dropped before any work.
        legs = legs.subset(np.isfinite(value[np.where(legs.src < 0, k, legs.src)]))
        if not len(legs):
            break
        src = np.where(legs.src < 0, k, legs.src)
        stage = _stage_legs(cov, noise_var, factor[:r], src, legs)
        total = np.append(value[src] + stage.gains(noise_var, objective), -np.inf)  # [-1]: padding
        table = _incoming(legs, k)
        best = table[np.arange(k), first_max(total[table], axis=1)]     # leg into each node, or -1
        reached = (best >= 0) & np.isfinite(total[best])
        e = np.where(reached, best, 0)
        m = legs.nodes.shape[1]
        for j in range(r):
            np.take(factor[j], src[e], axis=0, out=spare[j, :k])
        spare[r:r + m, :k] = stage.rows(e).transpose(1, 0, 2)
        spare[:r + m, :k][:, ~reached] = 0.0
        factor, spare = spare, factor
        r += m
        value = np.append(np.where(reached, total[best], -np.inf), -np.inf)
        pings = np.append(np.where(reached, pings[src[e]] + legs.pings[e], 0.0), 0.0)
        backs.append(np.where(reached, legs.src[e], -2))                # -2: unreachable
        values.append(value[:k])
        all_pings.append(pings[:k])
    return _best(values, all_pings, backs, choose)


def _best(values: list[np.ndarray], pings: list[np.ndarray], backs: list[np.ndarray],
          choose: str) -> RouteResult:
    """The route ending at the best state (by J, or by J per ping) of the last stage that
    reached any."""
    for stage in range(len(values) - 1, -1, -1):
        if np.isfinite(values[stage]).any():
            score = values[stage] if choose == "value" else \
                np.where(np.isfinite(values[stage]), values[stage] / np.maximum(pings[stage], 1.0), -np.inf)
            end = int(first_max(score))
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
