"""Equal-valued plans: round-off never decides, the shortest route does, checked by brute force."""

import itertools

import numpy as np
import pytest

from planning import CandidateGrid, InformativePlanner, informative_dp, measurement_cov, open_tsp, path_length
from planning.ties import TIE_RTOL, first_max, first_min
from planning.tsp import held_karp

learning = pytest.importorskip("learning")

#: The default lake's box [m] and the paper's lake prior (sf2 = e^4, sn2 = e^-2, l = 31 m east, 37 m north).
LAKE = (-92.3, 92.3, -83.2, 83.2)


def empty_sogp(signal_var=np.exp(4.0), lengthscales=(31.0, 37.0), noise_var=np.exp(-2.0)):
    """A SparseOnlineGP that has seen nothing: its covariance is the prior's."""
    return learning.SparseOnlineGP(learning.SquaredExponentialARD(signal_var, lengthscales), noise_var)


def set_objective(S, subset):
    """The DP's objective for a set, from log-determinants: H(Z_A) - sum_x H(Z_x | Z_{X minus x}) + const.

    = 1/2 log det S_AA + 1/2 sum_{x in A} log P_xx, P = S^-1 (the 2 pi e terms cancel).
    """
    idx = list(subset)
    P = np.linalg.inv(S)
    return 0.5 * (np.linalg.slogdet(S[np.ix_(idx, idx)])[1] + np.sum(np.log(np.diag(P)[idx])))


def test_first_max_and_first_min_take_the_first_of_values_equal_up_to_round_off():
    assert first_max(np.array([1.0, 1.0 + 1e-13, 0.5])) == 0
    assert first_max(np.array([1.0, 1.0 + 1e-6, 0.5])) == 1            # a real difference wins
    assert first_min(np.array([2.0, 2.0 - 1e-13, 3.0])) == 0
    assert first_min(np.array([2.0, 2.0 - 1e-6, 3.0])) == 1
    table = np.array([[-np.inf, 3.0], [-np.inf, 3.0 * (1 + 0.5 * TIE_RTOL)]])
    np.testing.assert_array_equal(first_max(table, axis=0), [0, 0])   # an unreachable column, a tie
    np.testing.assert_array_equal(first_min(np.full((2, 2), np.inf), axis=1), [0, 0])


def test_the_dp_lists_every_optimal_pair_of_a_symmetric_grid():
    grid = CandidateGrid((0, 3, 0, 3), shape=(3, 3))                  # square cells, isotropic prior
    model = empty_sogp(1.0, (1.2, 1.2), 0.05)
    S = measurement_cov(model.predict_cov(np.array(grid.points)), model.noise_var)
    scores = {frozenset(p): set_objective(S, p) for p in itertools.combinations(range(9), 2)}
    best = max(scores.values())
    optimal = {p for p, v in scores.items() if v >= best - 1e-9 * abs(best)}
    assert len(optimal) > 1, "the symmetric grid must tie"
    result = informative_dp(S, 2)
    assert result.value == pytest.approx(best, rel=1e-9)
    assert {frozenset(t.tolist()) for t in result.ties} == optimal


@pytest.mark.parametrize("start", [(0.0, 0.0), (1.5, 1.5), (3.0, 0.4), (0.7, 2.9), (1.5, 0.1)])
def test_the_plan_has_the_best_mi_and_the_shortest_route_among_the_best(start):
    # 3 x 3 grid, n = 2, empty SOGP: brute force over all 36 pairs and both visiting orders.
    grid = CandidateGrid((0, 3, 0, 3), shape=(3, 3))
    model = empty_sogp(1.0, (1.2, 1.2), 0.05)
    S = measurement_cov(model.predict_cov(np.array(grid.points)), model.noise_var)
    scores = {p: set_objective(S, p) for p in itertools.combinations(range(9), 2)}
    best = max(scores.values())
    route = lambda pts: min(path_length(start, pts, order) for order in itertools.permutations(range(len(pts))))
    shortest = min(route(grid.points[list(p)]) for p, v in scores.items() if v >= best - 1e-9 * abs(best))
    planner = InformativePlanner(2, grid=grid)
    planned = planner.plan(model, start)
    chosen = tuple(sorted(planner.last_selection.indices.tolist()))
    assert scores[chosen] == pytest.approx(best, rel=1e-9)
    assert path_length(start, planned, [0, 1]) == pytest.approx(shortest, rel=1e-12)


def test_round_off_in_the_covariance_does_not_change_the_plan():
    # At the centre of the lake every mirror image of the best plan ties; a relative 1e-12
    # perturbation (what another BLAS build does) must not pick another one.
    grid = CandidateGrid(LAKE, shape=(12, 12))
    model = empty_sogp()
    reference = InformativePlanner(10, grid=grid).plan(model, (0.0, 0.0))

    class Perturbed:
        noise_var = model.noise_var

        def __init__(self, seed):
            self.rng = np.random.default_rng(seed)

        def predict_cov(self, X):
            cov = model.predict_cov(X)
            e = self.rng.standard_normal(cov.shape) * 1e-12 * np.abs(cov)
            return cov + 0.5 * (e + e.T)

    for seed in range(6):
        np.testing.assert_array_equal(InformativePlanner(10, grid=grid).plan(Perturbed(seed), (0.0, 0.0)),
                                      reference)


MOVES = [(3.0, 0.0), (-3.0, 0.0), (0.0, 3.0), (0.0, -3.0)]


def first_hop_routes(points, plans):
    """(first point (c, 2), T (c,)) for every plan and first waypoint f: T = shortest path from f through the rest.

    The shortest open route of a plan from start s is min_f |s - p_f| + T_f, so a
    start move of d changes the chosen plan only where the best and the
    second-best of these differ by at most 2 |d|.
    """
    firsts, lengths = [], []
    for plan in plans:
        pts = points[plan]
        for f in range(len(pts)):
            rest = np.delete(pts, f, axis=0)
            firsts.append(pts[f])
            nodes = np.vstack([pts[f], rest])
            order = held_karp(np.linalg.norm(nodes[:, None] - nodes[None], axis=-1))
            lengths.append(path_length(pts[f], rest, order))
    return np.array(firsts), np.array(lengths)


def test_an_empty_model_plans_the_same_for_starts_moved_3_m():
    # Over a lattice of starts on the lake (off its symmetry axes): wherever the
    # shortest route among the equal-MI plans beats every other plan and first
    # waypoint by more than 6 m, moving the start 3 m either way changes nothing.
    grid = CandidateGrid(LAKE, shape=(12, 12))
    planner, model = InformativePlanner(10, grid=grid), empty_sogp()
    planner.plan(model, (0.0, 0.0))
    ties = planner.last_selection.ties
    assert len(ties) == 4, "the four mirror images of the best plan"
    firsts, tails = first_hop_routes(grid.points, ties)
    robust = 0
    for s in itertools.product(np.linspace(-80, 80, 6), np.linspace(-70, 70, 6)):   # none on an axis
        planned = planner.plan(model, s)
        routes = np.sort(np.linalg.norm(firsts - s, axis=1) + tails)
        assert path_length(s, planned, range(10)) == pytest.approx(routes[0], rel=1e-12)   # the shortest
        if routes[1] - routes[0] > 6.0:
            robust += 1
            for move in MOVES:
                np.testing.assert_array_equal(planner.plan(model, np.add(s, move)), planned)
    assert robust >= 8, "a third of the starts lie more than 3 m from a boundary"


@pytest.mark.parametrize("move", [(3.0, 0.0), (0.0, 3.0), (3.0, 20.0), (-30.0, 3.0)])
def test_across_a_symmetry_axis_the_plan_is_its_mirror_image(move):
    # A start 3 m on either side of an axis of the lake's symmetry: the plans are images of
    # each other under a symmetry taking one start to the other (the boat starts on its side).
    grid = CandidateGrid(LAKE, shape=(12, 12))
    planner, model = InformativePlanner(10, grid=grid), empty_sogp()
    a = np.asarray(move)
    axis = 0 if abs(a[0]) == 3.0 else 1                                   # the coordinate that crosses 0
    b = a.copy()
    b[axis] = -b[axis]
    plan_a, plan_b = planner.plan(model, a), planner.plan(model, b)
    flip = np.ones(2)
    flip[axis] = -1.0
    images = [plan_a * flip]                                              # the mirror across that axis
    if np.allclose(a * -1.0, b):
        images.append(-plan_a)                                            # the half-turn, when it also maps a to b
    assert any(np.allclose(plan_b, img, atol=1e-9) for img in images)
    assert not np.allclose(plan_a, plan_b), "it starts on its own side"


def test_open_tsp_is_the_same_under_round_off_on_a_symmetric_instance():
    # Four corners around the start at their centre: routes tie in pairs by symmetry.
    pts = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [0.0, 2.0], [0.0, -2.0]])
    reference = open_tsp((0.0, 0.0), pts)
    rng = np.random.default_rng(1)
    for _ in range(10):
        np.testing.assert_array_equal(open_tsp((0.0, 0.0), pts + rng.normal(0, 1e-13, pts.shape)), reference)
