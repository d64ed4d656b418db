"""Candidate grid, lawnmower, random baseline and the registry: geometry, coverage, bad input."""

import time

import numpy as np
import pytest
from scipy.spatial import cKDTree

from planning import (PRESET_SAMPLES, CandidateGrid, LawnmowerPlanner, NoSweepError, Planner,
                      RandomPlanner, dp_cost, make_planner, open_tsp)

LAKE = (0.0, 170.0, 0.0, 165.0)


def ellipse(x, y):
    """An elliptical lake filling the LAKE box."""
    return ((x - 85) / 85) ** 2 + ((y - 82.5) / 82.5) ** 2 < 1


def island_lake(x, y):
    """The box with a round island of radius 30 m in the middle."""
    return (x - 85) ** 2 + (y - 82.5) ** 2 > 30 ** 2


def distance_to_segments(points, segments):
    """Distance [m] from each point to the nearest of the (2, 2) segments."""
    best = np.full(len(points), np.inf)
    for a, b in segments:
        ab = b - a
        t = np.clip(((points - a) @ ab) / max(ab @ ab, 1e-12), 0, 1)
        best = np.minimum(best, np.linalg.norm(points - (a + t[:, None] * ab), axis=1))
    return best


def far_from_shore(points, feasible, clearance):
    """The points at least ``clearance`` [m] from land and from the box's edge."""
    grid = dense((LAKE[0] - clearance, LAKE[1] + clearance, LAKE[2] - clearance, LAKE[3] + clearance))
    inside = (grid[:, 0] >= LAKE[0]) & (grid[:, 0] <= LAKE[1]) & (grid[:, 1] >= LAKE[2]) & (grid[:, 1] <= LAKE[3])
    land = grid[~(inside & feasible(*grid.T))]
    return points[cKDTree(land).query(points)[0] >= clearance]


def dense(bounds, step=1.0):
    xs = np.arange(bounds[0], bounds[1] + 1e-9, step)
    ys = np.arange(bounds[2], bounds[3] + 1e-9, step)
    return np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)


def test_grid_cell_centres_and_masks():
    grid = CandidateGrid((0, 40, 0, 30), shape=(3, 4))
    assert grid.size == 12
    np.testing.assert_allclose(grid.xs, [5, 15, 25, 35])
    np.testing.assert_allclose(grid.ys, [5, 15, 25])
    mask = np.ones((3, 4), bool)
    mask[1, 2] = mask[0, 0] = False
    masked = CandidateGrid((0, 40, 0, 30), shape=(3, 4), mask=mask)
    assert masked.size == 10
    assert {(5.0, 5.0), (25.0, 15.0)}.isdisjoint(map(tuple, masked.points))
    disc = CandidateGrid((0, 40, 0, 30), shape=(3, 4), mask=lambda x, y: np.hypot(x - 20, y - 15) < 11)
    np.testing.assert_allclose(disc.points, [[15, 15], [25, 15]])


def test_grid_bad_input():
    with pytest.raises(ValueError, match="shape"):
        CandidateGrid((0, 1, 0, 1), shape=(0, 3))
    with pytest.raises(ValueError, match="fully masked"):
        CandidateGrid((0, 1, 0, 1), shape=(2, 2), mask=np.zeros((2, 2), bool))
    with pytest.raises(ValueError, match="no feasible cell"):
        CandidateGrid((0, 1, 0, 1), shape=(2, 2), mask=lambda x, y: np.zeros(np.shape(x), bool))
    with pytest.raises(ValueError, match="mask has shape"):
        CandidateGrid((0, 1, 0, 1), shape=(2, 2), mask=np.ones((3, 2), bool))
    with pytest.raises(ValueError, match="bounds"):
        CandidateGrid((0, 0, 0, 1))
    with pytest.raises(ValueError, match="dtype bool"):
        CandidateGrid((0, 1, 0, 1), shape=(2, 2), mask=np.ones((2, 2)))


@pytest.mark.parametrize("spacing", [10.0, 23.0])
def test_lawnmower_lines_at_spacing_cover_the_box(spacing):
    planner = LawnmowerPlanner(spacing, 0.0, bounds=LAKE)
    ys = np.unique(np.round(planner.waypoints[:, 1], 9))
    np.testing.assert_allclose(np.diff(ys), spacing)
    assert ys[0] - LAKE[2] <= spacing / 2 + 1e-9 and LAKE[3] - ys[-1] <= spacing / 2 + 1e-9
    gaps = distance_to_segments(dense(LAKE), planner.segments)
    assert gaps.max() <= spacing / 2 + 1e-9


def test_lawnmower_diagonal_heading_covers_the_box():
    spacing = 15.0
    planner = LawnmowerPlanner(spacing, np.radians(30), bounds=LAKE)
    segs = planner.segments
    direction = np.array([np.cos(np.radians(30)), np.sin(np.radians(30))])
    for a, b in segs:
        unit = (b - a) / np.linalg.norm(b - a)
        assert abs(direction[0] * unit[1] - direction[1] * unit[0]) < 1e-9
    box = dense(LAKE)
    # Corners cut by the slanted lines are reached within one spacing, the rest within half.
    assert distance_to_segments(box, segs).max() <= spacing + planner.resolution
    inner = far_from_shore(box, lambda x, y: np.ones(np.shape(x), bool), spacing)
    assert distance_to_segments(inner, segs).max() <= spacing / 2 + planner.resolution


def test_lawnmower_stays_in_water_and_covers_a_lake():
    spacing = 12.0
    for mask in (ellipse, island_lake):
        planner = LawnmowerPlanner(spacing, 0.0, bounds=LAKE, mask=mask)
        assert mask(*planner.waypoints.T).all()
        for a, b in planner.segments:
            t = np.linspace(0, 1, 200)[:, None]
            assert mask(*(a + t * (b - a)).T).all()       # sweep runs never cross land
        water = dense(LAKE)
        water = water[mask(*water.T)]
        gaps = distance_to_segments(water, planner.segments)
        # Slivers between a line's run end and a slanting shore are reached within one
        # spacing; everywhere at least a spacing from the shore, within half a spacing.
        assert gaps.max() <= spacing + planner.resolution
        inner = far_from_shore(water, mask, spacing)
        assert len(inner) > 0.5 * len(water)
        assert distance_to_segments(inner, planner.segments).max() <= spacing / 2 + planner.resolution


def test_lawnmower_margin_keeps_clear_of_the_shore():
    planner = LawnmowerPlanner(12.0, 0.0, bounds=LAKE, mask=island_lake, margin=5.0)
    centre_gap = np.hypot(planner.waypoints[:, 0] - 85, planner.waypoints[:, 1] - 82.5)
    on_island_lines = np.abs(planner.waypoints[:, 1] - 82.5) < 20
    assert np.all(centre_gap[on_island_lines] >= 30 + 4.0)
    assert np.all(planner.waypoints[:, 0] >= 5 - 1e-9) and np.all(planner.waypoints[:, 0] <= 165 + 1e-9)


def test_lawnmower_exhaustion_and_orientation():
    planner = LawnmowerPlanner(20.0, 0.0, bounds=LAKE)
    assert isinstance(planner, Planner) and not planner.exhausted
    sweep = planner.plan(None, (170.0, 165.0))
    assert planner.exhausted
    assert np.linalg.norm(sweep[0] - [170, 165]) < 20
    assert planner.plan(None, (0, 0)).shape == (0, 2)
    planner.reset()
    again = planner.plan(None, (0.0, 0.0))
    assert np.linalg.norm(again[0]) < 20
    np.testing.assert_allclose(sorted(map(tuple, again)), sorted(map(tuple, sweep)))
    with pytest.raises(ValueError, match="start_xy"):
        planner.plan(None, (-1.0, 0.0))


@pytest.mark.parametrize("mask", [None, ellipse])
def test_presets_take_the_papers_sample_counts(mask):
    high = LawnmowerPlanner.preset("high", LAKE, mask)
    low = LawnmowerPlanner.preset("low", LAKE, mask)
    # Re-derive the count from the waypoints: path length over 1.5 m per ping.
    for planner, level in ((high, "high"), (low, "low")):
        length = np.linalg.norm(np.diff(planner.waypoints, axis=0), axis=1).sum()
        assert length / 1.5 == pytest.approx(PRESET_SAMPLES[level], rel=0.05)
    assert high.spacing < low.spacing
    assert high.sweep_samples() / low.sweep_samples() == pytest.approx(1812 / 1000, rel=0.08)
    # Faster boat, same ping rate: fewer pings per metre, so the sweep must be longer.
    assert LawnmowerPlanner.preset("low", LAKE, mask, speed=3.0).spacing < low.spacing


def test_lawnmower_bad_input():
    with pytest.raises(ValueError, match="spacing"):
        LawnmowerPlanner(0.0, bounds=LAKE)
    with pytest.raises(ValueError, match="level"):
        LawnmowerPlanner.preset("medium", LAKE)
    with pytest.raises(ValueError, match="no sweep line"):
        LawnmowerPlanner(10.0, bounds=LAKE, mask=lambda x, y: np.zeros(np.shape(x), bool))


def test_random_waypoints_inside_the_mask_and_uniform():
    planner = RandomPlanner(4000, np.random.default_rng(1), bounds=LAKE, mask=island_lake, order=False)
    pts = planner.plan(None, (0, 0))
    assert pts.shape == (4000, 2) and island_lake(*pts.T).all()
    # Uniform over the water: the share east of x = 85 is 1/2 by symmetry, the share of
    # the annulus 30-50 m from the island's centre is its area over the water area.
    assert np.mean(pts[:, 0] > 85) == pytest.approx(0.5, abs=4 * np.sqrt(0.25 / 4000))
    water = LAKE[1] * LAKE[3] - np.pi * 30 ** 2
    share = np.pi * (50 ** 2 - 30 ** 2) / water
    r = np.hypot(pts[:, 0] - 85, pts[:, 1] - 82.5)
    assert np.mean(r < 50) == pytest.approx(share, abs=4 * np.sqrt(share * (1 - share) / 4000))


def test_random_is_reproducible_masked_by_arrays_and_tsp_ordered():
    mask = np.zeros((4, 4), bool)
    mask[2:, :2] = True                                  # north-west quarter only
    a = RandomPlanner(8, np.random.default_rng(5), bounds=(0, 4, 0, 4), mask=mask).plan(None, (0, 0))
    b = RandomPlanner(8, np.random.default_rng(5), bounds=(0, 4, 0, 4), mask=mask).plan(None, (0, 0))
    np.testing.assert_array_equal(a, b)
    assert np.all(a[:, 0] <= 2) and np.all(a[:, 1] >= 2)
    assert list(open_tsp((0, 0), a)) == list(range(8))   # already in optimal open-path order
    with pytest.raises(ValueError, match="rng"):
        RandomPlanner(3, 42, bounds=LAKE)
    with pytest.raises(ValueError, match="almost empty"):
        RandomPlanner(3, np.random.default_rng(0), bounds=LAKE,
                      mask=lambda x, y: np.hypot(x, y) < 1e-3, max_draws=10).plan(None, (1, 1))


def test_registry_builds_every_planner():
    class Prior:
        noise_var = 0.1

        def predict_cov(self, X):
            return np.exp(-0.5 * ((X[:, None] - X[None]) ** 2).sum(-1) / 30.0 ** 2)

    kw = {"bounds": LAKE, "mask": ellipse}
    planners = {
        "informative": make_planner("informative", n_waypoints=5, **kw),
        "lawnmower-high": make_planner("lawnmower-high", **kw),
        "lawnmower-low": make_planner("lawnmower-low", **kw),
        "random": make_planner("random", rng=np.random.default_rng(0), n_waypoints=5, **kw),
    }
    for name, planner in planners.items():
        assert isinstance(planner, Planner), name
        waypoints = planner.plan(Prior(), (85.0, 0.0))
        assert waypoints.ndim == 2 and waypoints.shape[1] == 2 and len(waypoints) > 0, name
        assert ellipse(*waypoints.T).all(), name
    assert planners["lawnmower-low"].exhausted and not planners["informative"].exhausted
    with pytest.raises(ValueError, match="unknown planner 'zigzag'"):
        make_planner("zigzag", **kw)


def test_lawnmower_preset_reports_bad_options_not_a_missing_sweep():
    with pytest.raises(ValueError, match="margin"):
        LawnmowerPlanner.preset("low", LAKE, margin=-1.0)
    with pytest.raises(ValueError, match="speed"):
        LawnmowerPlanner.preset("low", LAKE, speed=0.0)


def test_lawnmower_alternates_across_an_all_land_line():
    # A land strip swallows the middle line; the sweep must still zigzag, not return west.
    strip = lambda x, y: np.abs(y - 50) > 3
    planner = LawnmowerPlanner(20.0, 0.0, bounds=(0, 100, 0, 100), mask=strip)
    ys = [seg[0, 1] for seg in planner.segments]
    assert 50.0 not in ys and len(ys) == 4
    directions = [np.sign(seg[1, 0] - seg[0, 0]) for seg in planner.segments]
    assert directions == [1, -1, 1, -1]


def test_a_preset_no_sweep_can_cross_is_refused_at_once():
    """Issue 14: 10 x 10 m of water in a 100 x 100 m box with a 5 m margin leaves no run; the
    preset used to try all 1000 line counts (487 s in a trial) before saying so."""
    def pond(x, y):
        return (np.abs(x - 50) <= 5) & (np.abs(y - 50) <= 5)

    t0 = time.perf_counter()
    with pytest.raises(NoSweepError, match="no sweep of up to 1000 lines"):
        LawnmowerPlanner.preset("high", (0, 100, 0, 100), pond, margin=5.0)
    assert time.perf_counter() - t0 < 20
    # With less clearance than half the pond, the same pond is swept.
    assert LawnmowerPlanner(1.0, bounds=(0, 100, 0, 100), mask=pond, margin=2.0).segments


def test_a_preset_whose_sparse_sweeps_miss_the_water_still_finds_it():
    """Water off the box's centre line: the first sweeps miss it, which must not refuse it."""
    def band(x, y):
        return np.abs(y - 80) <= 15

    planner = LawnmowerPlanner.preset("low", (0, 100, 0, 100), band, margin=1.0)
    ends = np.vstack(planner.segments)
    assert len(planner.segments) > 3 and np.all(np.abs(ends[:, 1] - 80) <= 15)


def test_dp_cost_counts_the_gains_and_the_factor_buffers():
    """Stage i scores k x k (state, cell) pairs: n k^2 gains; two (n, k, k) float64 buffers."""
    cost = dp_cost(144, 10)
    assert (cost.gains, cost.memory_bytes) == (10 * 144**2, 2 * 10 * 144**2 * 8)
    assert dp_cost(5, 1).memory_bytes == 0
    with pytest.raises(ValueError, match="n_waypoints"):
        dp_cost(5, 0)
