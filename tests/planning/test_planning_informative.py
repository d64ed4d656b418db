"""Informative planner: MI against log-determinants, the DP against brute force, behaviour, bad input."""

import itertools

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from planning import (CandidateGrid, InformativePlanner, informative_dp, measurement_cov,
                      mutual_information)


def se_kernel(A, B, lengthscale, signal_var=1.0):
    sq = ((np.asarray(A)[:, None, :] - np.asarray(B)[None, :, :]) ** 2).sum(-1)
    return signal_var * np.exp(-0.5 * sq / lengthscale ** 2)


class Posterior:
    """Exact GP posterior over f after noisy observations at ``X_train`` (the test's own model)."""

    def __init__(self, X_train, lengthscale, noise_var=0.01):
        self.X = np.asarray(X_train, dtype=float).reshape(-1, 2)
        self.lengthscale = lengthscale
        self.noise_var = noise_var

    def predict_cov(self, X):
        prior = se_kernel(X, X, self.lengthscale)
        if len(self.X) == 0:
            return prior
        cross = se_kernel(X, self.X, self.lengthscale)
        gram = se_kernel(self.X, self.X, self.lengthscale) + self.noise_var * np.eye(len(self.X))
        return prior - cross @ np.linalg.solve(gram, cross.T)


def entropy(S, idx):
    """H(Z_idx) [nats] straight from the definition 1/2 log((2 pi e)^k det S_idx)."""
    idx = sorted(idx)
    if not idx:
        return 0.0
    _, logdet = np.linalg.slogdet(S[np.ix_(idx, idx)])
    return 0.5 * (len(idx) * np.log(2 * np.pi * np.e) + logdet)


def chain_objective(S, seq):
    """The paper's approximation: sum_i I(Z_xi; Z_{X minus x_1:i} | Z_x_1:i-1), each from entropies."""
    k, total = len(S), 0.0
    for i, x in enumerate(seq):
        before = set(seq[:i])
        rest = set(range(k)) - before - {x}
        # I(a; B | C) = H(a, C) - H(C) - H(a, B, C) + H(B, C)
        total += (entropy(S, before | {x}) - entropy(S, before)
                  - entropy(S, rest | before | {x}) + entropy(S, rest | before))
    return total


def random_cov(rng, k=16, lengthscale=1.3, n_obs=3):
    """Measurement covariance over k jittered 4x4 cells with a few observations (no ties)."""
    side = int(np.sqrt(k))
    pts = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)
    pts = pts + rng.uniform(-0.2, 0.2, pts.shape)
    model = Posterior(rng.uniform(0, side - 1, (n_obs, 2)), lengthscale, noise_var=0.05)
    return measurement_cov(model.predict_cov(pts), model.noise_var)


@pytest.mark.parametrize("seed", range(3))
def test_mi_of_a_set_equals_entropy_difference(seed):
    rng = np.random.default_rng(seed)
    S = random_cov(rng)
    k = len(S)
    for size in (1, 2, 5, k - 1):
        A = sorted(rng.choice(k, size, replace=False))
        R = sorted(set(range(k)) - set(A))
        schur = S[np.ix_(A, A)] - S[np.ix_(A, R)] @ np.linalg.solve(S[np.ix_(R, R)], S[np.ix_(R, A)])
        h_cond = 0.5 * (len(A) * np.log(2 * np.pi * np.e) + np.linalg.slogdet(schur)[1])
        assert mutual_information(S, A) == pytest.approx(entropy(S, A) - h_cond, rel=1e-9, abs=1e-12)


def brute_force_recursion(S, n):
    """The V_1, V_i recursion with explicit loops; each value is the chain objective of its path."""
    k = len(S)
    paths = {x: [x] for x in range(k)}
    values = [[chain_objective(S, [x]) for x in range(k)]]
    for _ in range(1, n):
        new_paths, row = {}, []
        for x in range(k):
            options = [(chain_objective(S, paths[s] + [x]), s) for s in range(k) if x not in paths[s]]
            best_value, best_s = max(options, key=lambda o: (o[0], -o[1]))
            new_paths[x] = paths[best_s] + [x]
            row.append(best_value)
        paths = new_paths
        values.append(row)
    return np.array(values), paths


@pytest.mark.parametrize("seed", range(3))
def test_dp_equals_brute_force_recursion_on_4x4(seed):
    S = random_cov(np.random.default_rng(10 + seed))
    n = 3
    result = informative_dp(S, n)
    values, paths = brute_force_recursion(S, n)
    np.testing.assert_allclose(result.values, values, rtol=1e-9, atol=1e-12)
    best = int(np.argmax(values[-1]))
    # The chain objective telescopes to H(A) - sum_x H(x | X minus x), a set function, so
    # orderings of one set tie exactly and round-off may pick another order of the same set.
    assert set(result.indices) == set(paths[best])
    assert result.value == pytest.approx(values[-1, best], rel=1e-12)
    assert len(set(result.indices)) == n
    # Its waypoints attain the value it reports.
    assert result.value == pytest.approx(chain_objective(S, list(result.indices)), rel=1e-9)


def test_dp_is_exact_for_two_points_and_a_lower_bound_beyond():
    S = random_cov(np.random.default_rng(5))
    k = len(S)
    two = max(chain_objective(S, list(p)) for p in itertools.permutations(range(k), 2))
    assert informative_dp(S, 2).value == pytest.approx(two, rel=1e-9)
    three = max(chain_objective(S, list(p)) for p in itertools.permutations(range(k), 3))
    assert informative_dp(S, 3).value <= three + 1e-9


def test_measured_cell_carries_almost_no_information():
    grid = CandidateGrid((0, 6, 0, 6), shape=(6, 6))
    model = Posterior(np.repeat(grid.points[[14]], 20, axis=0), 1.0, noise_var=0.01)
    S = measurement_cov(model.predict_cov(grid.points), model.noise_var)
    v1 = informative_dp(S, 1).values[0]
    # 20 pings of noise 0.01 leave variance ~5e-4 there: 1/2 log(1 + 5e-4/0.01) ~ 0.02 nats.
    assert v1[14] < 0.05 < np.median(v1)
    planned = InformativePlanner(4, grid=grid).plan(model, (0, 0))
    assert not np.any(np.all(np.isclose(planned, grid.points[14]), axis=1))


def nearest_neighbour_spacing(points):
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1).mean()


@pytest.mark.parametrize("n", [4, 6])
def test_prior_points_spread_wider_for_longer_lengthscales(n):
    grid = CandidateGrid((0, 12, 0, 12), shape=(12, 12))
    spacing = []
    for lengthscale in (1.0, 2.0, 3.0):
        planned = InformativePlanner(n, grid=grid).plan(Posterior([], lengthscale), (0, 0))
        assert pdist(planned).min() >= 2.0          # never adjacent cells
        spacing.append(nearest_neighbour_spacing(planned))
    assert spacing[0] < spacing[1] < spacing[2]
    assert spacing[2] > 1.5 * spacing[0]


def test_plans_in_the_half_it_does_not_know():
    grid = CandidateGrid((0, 12, 0, 12), shape=(12, 12))
    known = grid.points[grid.points[:, 0] < 6]
    for lengthscale in (1.0, 2.0):
        planned = InformativePlanner(10, grid=grid).plan(Posterior(known, lengthscale), (0, 0))
        assert np.all(planned[:, 0] > 6)


def test_waypoints_are_ordered_by_the_open_tsp_from_the_start():
    grid = CandidateGrid((0, 8, 0, 8), shape=(8, 8))
    planner = InformativePlanner(6, grid=grid)
    planned = planner.plan(Posterior([], 2.0), (0, 0))
    chosen = grid.points[planner.last_selection.indices]
    assert sorted(map(tuple, planned)) == sorted(map(tuple, chosen))
    route = lambda pts: np.linalg.norm(np.diff(np.vstack([[0, 0], pts]), axis=0), axis=1).sum()
    assert all(route(planned) <= route(chosen[list(p)]) + 1e-9 for p in itertools.permutations(range(6)))


def test_noise_comes_from_the_model_or_the_argument():
    grid = CandidateGrid((0, 6, 0, 6), shape=(6, 6))
    model = Posterior(grid.points[:5], 1.5, noise_var=0.2)
    a = InformativePlanner(5, grid=grid).plan(model, (0, 0))
    b = InformativePlanner(5, grid=grid, noise_var=0.2).plan(Posterior(grid.points[:5], 1.5, 0.2), (0, 0))
    np.testing.assert_array_equal(a, b)


def test_singular_latent_covariance_without_noise_attribute_still_plans():
    class RankOne:
        def predict_cov(self, X):
            v = np.ones(len(X))
            return np.outer(v, v)            # a single shared offset: rank 1
    grid = CandidateGrid((0, 4, 0, 4), shape=(4, 4))
    planned = InformativePlanner(3, grid=grid).plan(RankOne(), (0, 0))
    assert planned.shape == (3, 2) and len({tuple(p) for p in planned}) == 3


def test_matches_learning_exact_gp():
    learning = pytest.importorskip("learning")
    grid = CandidateGrid((0, 10, 0, 10), shape=(10, 10))
    rng = np.random.default_rng(3)
    X = rng.uniform(0, 10, (8, 2))
    gp = learning.ExactGP(learning.SquaredExponentialARD(1.0, [2.0, 2.0]), 0.05).fit(X, rng.normal(size=8))
    np.testing.assert_allclose(gp.predict_cov(grid.points), Posterior(X, 2.0, 0.05).predict_cov(grid.points),
                               atol=1e-9)
    ours = InformativePlanner(8, grid=grid).plan(Posterior(X, 2.0, 0.05), (0, 0))
    theirs = InformativePlanner(8, grid=grid).plan(gp, (0, 0))
    np.testing.assert_array_equal(ours, theirs)


def test_bad_input_is_named():
    grid = CandidateGrid((0, 4, 0, 4), shape=(4, 4))
    with pytest.raises(ValueError, match="n_waypoints=17 exceeds the 16 free cells"):
        InformativePlanner(17, grid=grid)
    with pytest.raises(ValueError, match="n_waypoints"):
        InformativePlanner(0, grid=grid)
    planner = InformativePlanner(3, grid=grid)
    with pytest.raises(ValueError, match="start_xy.*outside the bounds"):
        planner.plan(Posterior([], 1.0), (5, 1))
    with pytest.raises(ValueError, match="start_xy"):
        planner.plan(Posterior([], 1.0), (np.nan, 1))

    class NaNModel(Posterior):
        def predict_cov(self, X):
            cov = super().predict_cov(X)
            cov[2, 3] = np.nan
            return cov
    with pytest.raises(ValueError, match="predict_cov.*NaN"):
        planner.plan(NaNModel([], 1.0), (0, 0))

    class WrongShape(Posterior):
        def predict_cov(self, X):
            return super().predict_cov(X[:-1])
    with pytest.raises(ValueError, match="predict_cov returned shape"):
        planner.plan(WrongShape([], 1.0), (0, 0))
    with pytest.raises(ValueError, match="model must have predict_cov"):
        planner.plan(object(), (0, 0))
    with pytest.raises(ValueError, match="model.noise_var"):
        planner.plan(Posterior([], 1.0, noise_var=-1.0), (0, 0))
    with pytest.raises(ValueError, match="not positive definite"):
        informative_dp(-np.eye(4), 2)


def test_chain_objective_telescopes_to_a_set_function():
    """sum_i [H(x_i | x_1:i-1) - H(x_i | X minus x_i)] = H(A) - sum_x H(x | X minus x), any order."""
    S = random_cov(np.random.default_rng(21))
    k, A = len(S), [3, 9, 12]
    residual = sum(entropy(S, range(k)) - entropy(S, set(range(k)) - {x}) for x in A)
    for order in itertools.permutations(A):
        assert chain_objective(S, list(order)) == pytest.approx(entropy(S, A) - residual, rel=1e-10)


def test_plans_from_a_sparse_online_gp():
    learning = pytest.importorskip("learning")
    grid = CandidateGrid((0, 12, 0, 12), shape=(12, 12))
    sogp = learning.SparseOnlineGP(learning.SquaredExponentialARD(1.0, [2.0, 2.0]), 0.01, capacity=100)
    for x, y in grid.points[grid.points[:, 0] < 6]:
        sogp.update(np.array([x, y]), 0.0)
    planned = InformativePlanner(10, grid=grid).plan(sogp, (0, 0))
    # The SOGP's basis vectors summarise the west half (fewer than the 72 soundings): plan in the east.
    assert sogp.n_bv < 72
    assert planned.shape == (10, 2) and np.all(planned[:, 0] > 6)
