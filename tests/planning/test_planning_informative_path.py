"""informative-path: the objective against the joint MI of the pings, the DP against enumeration,
doubling back, legs over land, candidates at the shore, interface and bad input."""

import itertools
import math

import numpy as np
import pytest

from planning import (
    OBJECTIVES,
    CandidateGrid,
    InformativePathPlanner,
    make_planner,
    route_dp,
)
from tests.planning.test_planning_informative import Posterior

BOUNDS = (0.0, 30.0, 0.0, 30.0)
SPACING = 2.5            # metres between pings


def pings_of(start, waypoints, spacing):
    """Ping positions [m] along start -> waypoints: every ``spacing`` m of each leg, from its start."""
    out, a = [], np.asarray(start, float)
    for b in np.asarray(waypoints, float):
        length = math.hypot(*(b - a))
        out += [a + (j * spacing / length) * (b - a) for j in range(1, int(length / spacing + 1e-9) + 1)]
        a = b
    return np.array(out)


def objective_of(model, nodes_xy, pings, objective):
    """J of the pings, each moved to its nearest node, straight from the definitions (no
    counts, no chain rule): "information", I(f; Y) = H(Y) - H(Y | f) with Sigma over the
    repeated ping positions; "variance", the trace of the nodes' posterior covariance before
    minus after a GP conditioned on the model's soundings and the pings is formed anew."""
    nearest = np.argmin(((pings[:, None, :] - nodes_xy[None]) ** 2).sum(-1), axis=1)
    at = nodes_xy[nearest]
    s2 = model.noise_var
    if objective == "variance":
        after = Posterior(np.vstack([model.X, at]), model.lengthscale, s2)
        return float(np.trace(model.predict_cov(nodes_xy)) - np.trace(after.predict_cov(nodes_xy)))
    cov_y = model.predict_cov(at) + s2 * np.eye(len(at))
    h_y = 0.5 * (len(at) * math.log(2 * math.pi * math.e) + np.linalg.slogdet(cov_y)[1])
    h_noise = 0.5 * len(at) * math.log(2 * math.pi * math.e * s2)
    return h_y - h_noise


def model_and_planner(rng, n_legs, objective, max_leg=1.5, shape=(4, 4), n_obs=3):
    grid = CandidateGrid(BOUNDS, shape=shape, layout="edge", margin=1.0)
    obs = rng.uniform(0, 30, (n_obs, 2))
    model = Posterior(obs, lengthscale=9.0, noise_var=0.05)
    return model, InformativePathPlanner(grid, SPACING, n_legs=n_legs, max_leg=max_leg, objective=objective)


def enumerate_routes(planner, start, n_legs):
    """Every route of n_legs legs the planner offers from ``start`` (as node index tuples)."""
    first = planner.legs.from_point(start, planner.max_leg_m)
    nxt = {}
    for s, d in zip(planner.node_legs.src, planner.node_legs.dst):
        nxt.setdefault(int(s), []).append(int(d))
    routes = [(int(d),) for d in first.dst]
    for _ in range(n_legs - 1):
        routes = [r + (d,) for r in routes for d in nxt.get(r[-1], [])]
    return routes


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_route_value_is_the_objective_of_every_ping(objective):
    rng = np.random.default_rng(1)
    model, planner = model_and_planner(rng, 3, objective)
    pts = planner.grid.points
    start = np.array([14.0, 13.0])
    cov = model.predict_cov(pts)
    for route in ([5, 6, 10], [5, 1, 5], [0, 15]):
        got = planner.route_value(cov, model.noise_var, start, route)
        pings = pings_of(start, pts[route], SPACING)
        assert got.pings == len(pings)
        assert got.value == pytest.approx(objective_of(model, pts, pings, objective), rel=1e-9)


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_two_leg_routes_equal_exhaustive_enumeration(objective):
    for seed in range(3):
        rng = np.random.default_rng(seed)
        model, planner = model_and_planner(rng, 2, objective)
        start = rng.uniform(8, 22, 2)
        pts = planner.grid.points
        cov = model.predict_cov(pts)
        values = {r: objective_of(model, pts, pings_of(start, pts[list(r)], SPACING), objective)
                  for r in enumerate_routes(planner, start, 2)}
        best = max(values, key=values.get)
        got = route_dp(cov, model.noise_var, [planner.legs.from_point(start, planner.max_leg_m),
                                              planner.node_legs], objective=objective)
        assert tuple(got.nodes) == best
        assert got.value == pytest.approx(values[best], rel=1e-9)


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_the_rate_choice_takes_the_best_gain_per_ping_of_the_best_route_to_each_node(objective):
    # For two legs the DP's route to each end node is the best of all routes ending there
    # (enumerated independently); "rate" takes, of those, the most gain per ping.
    for seed in range(3):
        rng = np.random.default_rng(seed)
        model, planner = model_and_planner(rng, 2, objective)
        start = rng.uniform(8, 22, 2)
        pts = planner.grid.points
        best_to = {}
        for r in enumerate_routes(planner, start, 2):
            pings = pings_of(start, pts[list(r)], SPACING)
            j = objective_of(model, pts, pings, objective)
            if r[-1] not in best_to or j > best_to[r[-1]][0]:
                best_to[r[-1]] = (j, len(pings), r)
        expected = max(best_to.values(), key=lambda v: v[0] / v[1])
        got = route_dp(model.predict_cov(pts), model.noise_var,
                       [planner.legs.from_point(start, planner.max_leg_m), planner.node_legs],
                       objective=objective, choose="rate")
        assert tuple(got.nodes) == expected[2] and got.pings == expected[1]
        assert got.rate == pytest.approx(expected[0] / expected[1], rel=1e-9)
    with pytest.raises(ValueError, match="choose"):
        route_dp(model.predict_cov(pts), model.noise_var, [planner.node_legs], choose="best")


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_longer_routes_are_real_routes_near_the_enumerated_optimum(objective):
    # Beyond two legs the DP keeps one route per end node: its value is the exact J of the
    # route it returns, at most the optimum, and (measured on these instances) within 10 % of
    # it; (1 - 1/e) would be the greedy bound, which the DP is not bound by but clears.
    for seed in range(3):
        rng = np.random.default_rng(seed)
        model, planner = model_and_planner(rng, 3, objective)
        start = rng.uniform(8, 22, 2)
        pts = planner.grid.points
        cov = model.predict_cov(pts)
        best = max(objective_of(model, pts, pings_of(start, pts[list(r)], SPACING), objective)
                   for r in enumerate_routes(planner, start, 3))
        got = route_dp(cov, model.noise_var, [planner.legs.from_point(start, planner.max_leg_m)]
                       + [planner.node_legs] * 2, objective=objective)
        own = objective_of(model, pts, pings_of(start, pts[got.nodes], SPACING), objective)
        assert got.value == pytest.approx(own, rel=1e-9)
        assert got.value <= best * (1 + 1e-9)
        assert got.value >= 0.9 * best


@pytest.mark.parametrize("objective, margin", [("information", 0.5), ("variance", 1.0)])
def test_a_route_over_its_own_pings_scores_less_than_one_over_new_water(objective, margin):
    grid = CandidateGrid(BOUNDS, shape=(7, 7), layout="edge", margin=0.0)   # nodes every 5 m
    planner = InformativePathPlanner(grid, SPACING, n_legs=2, objective=objective)
    model = Posterior(np.empty((0, 2)), lengthscale=6.0, noise_var=0.05)
    cov = model.predict_cov(grid.points)
    node = {tuple(p): i for i, p in enumerate(grid.points)}
    start = np.array([10.0, 15.0])
    back = planner.route_value(cov, 0.05, start, [node[15.0, 15.0], node[10.0, 15.0]])
    ahead = planner.route_value(cov, 0.05, start, [node[15.0, 15.0], node[20.0, 15.0]])
    assert back.pings == ahead.pings
    # Going back only averages the noise at nodes already pinged (+0.5 log 2 nats at most per
    # node pinged once before); going on pings a node of unknown water (measured: 3.26 vs 4.20
    # nats; 6.99 vs 9.09 units^2 of variance removed over the 49 nodes, prior variance 1 each).
    assert back.value < ahead.value - margin


def test_no_leg_crosses_land():
    def water(x, y):        # a wall of land at 14 < x < 16, open for y > 25
        x, y = np.asarray(x), np.asarray(y)
        return ~((x > 14) & (x < 16) & (y < 25))

    grid = CandidateGrid(BOUNDS, shape=(7, 7), mask=water, layout="edge", margin=0.0)
    planner = InformativePathPlanner(grid, SPACING, n_legs=3, max_leg=2.5)
    pts = grid.points
    t = np.linspace(0, 1, 401)[:, None]

    def through_the_wall(a, b):   # the wall's core, a resolution away from its open end
        x, y = (a + t * (b - a)).T
        return bool(np.any((x > 14.5) & (x < 15.5) & (y < 25 - planner.legs.resolution)))

    assert not any(through_the_wall(pts[s], pts[d]) for s, d in zip(planner.node_legs.src, planner.node_legs.dst))
    # Every pair of nodes within reach whose straight leg stays on the water is offered.
    offered = set(zip(planner.node_legs.src.tolist(), planner.node_legs.dst.tolist()))
    for s, d in itertools.permutations(range(len(pts)), 2):
        near = math.hypot(*(pts[d] - pts[s])) <= planner.max_leg_m
        if near and water(*(pts[s] + t * (pts[d] - pts[s])).T).all():
            assert (s, d) in offered
    route = planner.plan(Posterior(np.empty((0, 2)), 6.0), (10.0, 10.0))
    legs = np.vstack([[10.0, 10.0], route])
    for a, b in itertools.pairwise(legs[1:]):  # the first leg may be a transit (the mission routes it)
        assert not through_the_wall(a, b)


def test_edge_candidates_reach_the_shore_within_the_margin():
    def pond(x, y):        # a round pond of radius 14 m
        return np.hypot(np.asarray(x) - 15, np.asarray(y) - 15) < 14

    margin = 1.5
    edge = CandidateGrid(BOUNDS, shape=(8, 8), mask=pond, layout="edge", margin=margin)
    centres = CandidateGrid(BOUNDS, shape=(8, 8), mask=pond)
    r_edge = np.hypot(*(edge.points - 15).T)
    # Clearance is tested in 8 directions: clear of a straight shore by margin cos(22.5 deg).
    assert r_edge.max() <= 14 - margin * math.cos(math.pi / 8)
    # some candidate near the shore in every direction (the centres stop a cell short)
    angles = np.arctan2(*(edge.points - 15).T[::-1])
    for a in np.linspace(-np.pi, np.pi, 16, endpoint=False):
        near = np.abs(np.angle(np.exp(1j * (angles - a)))) < np.pi / 8
        assert r_edge[near].max() > 14 - margin - 0.5 * edge.spacing
    # The water a margin from the shore is nearer the "edge" candidates than the centres
    # (measured 1.98 m against 2.70 m; cells 3.75-3.86 m).
    a = np.linspace(0, 2 * np.pi, 256, endpoint=False)
    ring = 15 + (14 - margin) * np.column_stack([np.cos(a), np.sin(a)])
    gap = [np.sqrt(((ring[:, None] - g.points[None]) ** 2).sum(-1)).min(axis=1).max() for g in (edge, centres)]
    assert gap[0] < 0.55 * edge.spacing < gap[1]
    box = CandidateGrid(BOUNDS, shape=(4, 5), layout="edge", margin=margin)
    assert box.points[:, 0].min() == margin and box.points[:, 0].max() == 30 - margin
    assert centres.points[:, 0].min() == pytest.approx(30 / 16)                # the paper's half cell


def test_interface_and_the_transit_to_unknown_water():
    grid = CandidateGrid(BOUNDS, shape=(7, 7), layout="edge", margin=0.0)
    planner = make_planner("informative-path", grid=grid, ping_spacing=SPACING, n_legs=3)
    assert not planner.exhausted
    planner.reset()
    # The model knows the west half well: the route goes east, over the unknown water.
    known = np.array([(x, y) for x in np.arange(0, 16, 2.0) for y in np.arange(0, 31, 2.0)])
    model = Posterior(known, lengthscale=4.0, noise_var=0.05)
    route = planner.plan(model, (2.0, 15.0))
    assert route.shape[1] == 2 and len(route) >= 1
    assert all(any(np.allclose(p, q) for q in grid.points) for p in route)
    assert route[:, 0].mean() > 18
    assert planner.last_route.value > 0


@pytest.mark.parametrize("kwargs, match", [
    ({"n_legs": 0}, "n_legs"),
    ({"max_leg": -1.0}, "max_leg"),
    ({"ping_spacing": 0.0}, "ping_spacing"),
    ({"noise_var": 0.0}, "noise_var"),
    ({"grid": "grid"}, "grid must be a CandidateGrid"),
])
def test_bad_arguments_are_named(kwargs, match):
    args = {"grid": CandidateGrid(BOUNDS, shape=(3, 3), layout="edge"), "ping_spacing": SPACING} | kwargs
    with pytest.raises(ValueError, match=match):
        InformativePathPlanner(**args)


def test_bad_plan_inputs_are_named():
    planner = InformativePathPlanner(CandidateGrid(BOUNDS, shape=(3, 3), layout="edge"), SPACING)
    model = Posterior(np.empty((0, 2)), 6.0)
    with pytest.raises(ValueError, match="start_xy"):
        planner.plan(model, (40.0, 5.0))
    with pytest.raises(ValueError, match="predict_cov"):
        planner.plan(object(), (5.0, 5.0))

    model.noise_var = 0.0
    with pytest.raises(ValueError, match="model.noise_var"):
        planner.plan(model, (5.0, 5.0))
    with pytest.raises(ValueError, match="layout"):
        CandidateGrid(BOUNDS, shape=(3, 3), layout="ring")
    with pytest.raises(ValueError, match="margin"):
        CandidateGrid(BOUNDS, shape=(3, 3), layout="edge", margin=20.0)
