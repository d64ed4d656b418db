"""Open-path TSP: exact against brute force, the heuristic against the optimum and the MST bound."""

import itertools

import numpy as np
import pytest
from scipy.sparse.csgraph import minimum_spanning_tree

from planning import EXACT_LIMIT, open_tsp, path_length
from planning.tsp import local_search


def distances(start, pts):
    nodes = np.vstack([start, pts])
    return np.linalg.norm(nodes[:, None] - nodes[None], axis=-1)


def brute_force_length(start, pts):
    """Shortest open path over every permutation, lengths summed edge by edge."""
    perms = np.array(list(itertools.permutations(range(len(pts)))))
    route = pts[perms]                                            # (P, m, 2)
    first = np.linalg.norm(route[:, 0] - start, axis=1)
    legs = np.linalg.norm(np.diff(route, axis=1), axis=2).sum(axis=1)
    return float((first + legs).min())


@pytest.mark.parametrize("m", range(1, 10))
def test_exact_against_brute_force(m):
    rng = np.random.default_rng(100 + m)
    for _ in range(3 if m < 9 else 1):
        start, pts = rng.uniform(0, 50, 2), rng.uniform(0, 50, (m, 2))
        order = open_tsp(start, pts)
        assert sorted(order) == list(range(m))
        assert path_length(start, pts, order) == pytest.approx(brute_force_length(start, pts), rel=1e-12)


def test_open_path_does_not_return():
    # Points on a line beyond the start: the open optimum walks outwards once (length 10);
    # a closed tour would have to come back (length 20).
    pts = np.array([[7.0, 0], [2, 0], [10, 0], [5, 0]])
    order = open_tsp((0.0, 0.0), pts)
    assert list(order) == [1, 3, 0, 2]
    assert path_length((0, 0), pts, order) == pytest.approx(10.0)


def test_heuristic_within_two_percent_of_optimal():
    """Stated factor: the iterated 2-opt/Or-opt search is within 2 % on 10-12 random points."""
    rng = np.random.default_rng(7)
    ratios = []
    for _ in range(25):
        m = int(rng.integers(10, EXACT_LIMIT + 1))
        start, pts = rng.uniform(0, 1, 2), rng.uniform(0, 1, (m, 2))
        heuristic = local_search(distances(start, pts))
        assert sorted(heuristic) == list(range(m))
        ratios.append(path_length(start, pts, heuristic) / path_length(start, pts, open_tsp(start, pts)))
    assert max(ratios) <= 1.02
    assert min(ratios) >= 1 - 1e-12


def test_heuristic_on_large_instances_within_bound_of_spanning_tree():
    """Any open path is a spanning tree, so MST <= optimum; stated factor: within 1.3 x MST."""
    rng = np.random.default_rng(8)
    for m in (25, 60):
        start, pts = rng.uniform(0, 1, 2), rng.uniform(0, 1, (m, 2))
        order = open_tsp(start, pts)
        assert sorted(order) == list(range(m))
        mst = minimum_spanning_tree(distances(start, pts)).sum()
        assert mst <= path_length(start, pts, order) <= 1.3 * mst


def test_degenerate_and_bad_input():
    assert open_tsp((0, 0), np.empty((0, 2))).size == 0
    assert list(open_tsp((0, 0), [[3.0, 4.0]])) == [0]
    with pytest.raises(ValueError, match="start_xy"):
        open_tsp((np.nan, 0), [[1.0, 1.0]])
    with pytest.raises(ValueError, match="points"):
        open_tsp((0, 0), [1.0, 2.0, 3.0])
