"""The ocean world: grid, coast and connected water, grey range, seeds, shore start, spatial statistics."""

import math

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt, label

from asvsim.core import rng
from asvsim.errors import WorldError
from asvsim.world import ocean
from asvsim.world.catalogue import WORLD_CHOICES, GPDefaults, load_world
from asvsim.world.geofence import Geofence
from learning import SquaredExponentialARD, fit_hyperparameters

EIGHT = np.ones((3, 3), dtype=int)


@pytest.fixture(scope="module")
def worlds():
    """The default ocean and two seeded ones, built once (about 0.4 s each)."""
    return {spec: load_world(spec) for spec in ("ocean", "ocean:1", "ocean:7")}


def _wet(bathymetry):
    gx, gy = np.meshgrid(bathymetry.x, bathymetry.y)
    return bathymetry.in_water(gx, gy)


def test_grid_is_351_wide_by_391_high_at_one_metre_per_pixel(worlds):
    b = worlds["ocean"].bathymetry
    assert b.depth.shape == (391, 351)                     # (ny north, nx east)
    np.testing.assert_array_equal(b.x, np.arange(351.0))
    np.testing.assert_array_equal(b.y, np.arange(391.0))
    assert b.dx == b.dy == 1.0


@pytest.mark.parametrize("spec", ["ocean", "ocean:1", "ocean:7"])
def test_land_lies_along_an_eastern_coast_and_takes_about_a_third(worlds, spec):
    land = np.isnan(worlds[spec].bathymetry.depth)
    assert 0.25 < land.mean() < 0.45
    assert not land[:, 0].any(), "the open sea reaches the west edge"
    assert land[:, -35:].mean() > 0.8, "the east is land"
    # The coast runs north-north-west: more land in the north than in the south.
    assert land[-50:].mean() > land[:50].mean() + 0.2


@pytest.mark.parametrize("spec", ["ocean", "ocean:1", "ocean:7"])
def test_all_water_is_one_body_reachable_from_the_start(worlds, spec):
    w = worlds[spec]
    wet = _wet(w.bathymetry)
    _, n = label(wet, structure=EIGHT)
    assert n == 1
    gx, gy = np.meshgrid(w.bathymetry.x, w.bathymetry.y)
    fence = Geofence(w.bathymetry, w.default_start)
    assert np.all(fence.contains(gx[wet], gy[wet]))
    # No orphan water: every water pixel belongs to the stencil of some wet node.
    water = np.isfinite(w.bathymetry.depth)
    support = np.zeros_like(water)
    j, i = np.nonzero(wet)
    for dj in (0, 1):
        for di in (0, 1):
            support[np.minimum(j, 389) + dj, np.minimum(i, 349) + di] = True
    np.testing.assert_array_equal(support, water)


@pytest.mark.parametrize("spec", ["ocean", "ocean:1", "ocean:7"])
def test_values_span_the_grey_scale_0_to_255(worlds, spec):
    d = worlds[spec].bathymetry.depth
    v = d[np.isfinite(d)]
    assert v.min() == 0.0 and v.max() == 255.0
    assert 90 < v.mean() < 170 and 25 < v.std() < 65


def test_the_map_is_darker_near_the_coast_on_average(worlds):
    # The coastward salinity gradient (saltier = darker = lower grey) shows through the eddies.
    b = worlds["ocean"].bathymetry
    dist = distance_transform_edt(np.isfinite(b.depth))
    near = np.isfinite(b.depth) & (dist < 40)
    far = np.isfinite(b.depth) & (dist > 150)
    assert b.depth[near].mean() < b.depth[far].mean()


def test_same_seed_same_world_other_seeds_differ(worlds):
    again = load_world("ocean:1")
    np.testing.assert_array_equal(again.bathymetry.depth, worlds["ocean:1"].bathymetry.depth)
    np.testing.assert_array_equal(again.default_start, worlds["ocean:1"].default_start)
    a, c = worlds["ocean:1"].bathymetry.depth, worlds["ocean:7"].bathymetry.depth
    both = np.isfinite(a) & np.isfinite(c)
    assert np.mean((a[both] - c[both]) ** 2) > 500.0
    assert np.mean(np.isnan(a) != np.isnan(c)) > 0.01, "the coasts differ too"
    assert not np.array_equal(worlds["ocean:1"].default_start, worlds["ocean:7"].default_start)


def test_plain_ocean_is_the_default_seed_under_its_own_name(worlds):
    seeded = ocean.make_ocean(ocean.DEFAULT_SEED)
    np.testing.assert_array_equal(worlds["ocean"].bathymetry.depth, seeded.bathymetry.depth)
    np.testing.assert_array_equal(worlds["ocean"].default_start, seeded.start)
    assert worlds["ocean"].bathymetry.name == "ocean" and seeded.bathymetry.name == f"ocean:{ocean.DEFAULT_SEED}"


@pytest.mark.parametrize("spec", ["ocean", "ocean:1", "ocean:7"])
def test_start_is_a_water_node_on_the_mainland_shore(worlds, spec):
    w = worlds[spec]
    b = w.bathymetry
    start = w.check_start(w.default_start)                 # water, inside the geofence
    i, j = int(start[0]), int(start[1])
    assert start.tolist() == [float(i), float(j)], "a grid node"
    land = np.isnan(b.depth)
    window = land[max(j - 2, 0):j + 3, max(i - 2, 0):i + 3]
    assert window.any(), "land within 2 px"
    # Independently of ocean.mainland_mask: that land is connected to the east edge (not an island).
    labels, _ = label(land, structure=EIGHT)
    east = set(np.unique(labels[:, -1])) - {0}
    near = labels[max(j - 2, 0):j + 3, max(i - 2, 0):i + 3]
    assert east & set(np.unique(near[near > 0]))


def test_ocean_supplies_the_papers_initial_hyperparameters(worlds):
    gp = worlds["ocean"].gp_defaults
    assert gp == GPDefaults(signal_var=math.exp(2), noise_var=math.exp(-2),
                            lengthscales_m=(math.exp(1), math.exp(1)))
    assert load_world("lake").gp_defaults is None and load_world("lake:3").gp_defaults is None


@pytest.mark.parametrize("kw, key", [
    (dict(signal_var=0.0, noise_var=1.0, lengthscales_m=(1.0, 1.0)), "signal_var"),
    (dict(signal_var=1.0, noise_var=math.nan, lengthscales_m=(1.0, 1.0)), "noise_var"),
    (dict(signal_var=1.0, noise_var=1.0, lengthscales_m=(1.0,)), "lengthscales_m"),
    (dict(signal_var=1.0, noise_var=1.0, lengthscales_m=(1.0, -2.0)), "lengthscales_m"),
])
def test_gp_defaults_reject_bad_values_by_name(kw, key):
    with pytest.raises(WorldError, match=key):
        GPDefaults(**kw)


def test_full_truth_grid_can_be_scored():
    w = load_world("ocean", eval_max_nodes=351 * 391)
    assert w.eval_grid.stride == 1
    assert w.eval_grid.points.shape[0] == int(np.isfinite(w.bathymetry.depth).sum())
    np.testing.assert_array_equal(w.eval_grid.values(w.bathymetry), w.bathymetry.depth[w.eval_grid.mask])


def test_ocean_names_are_listed_and_bad_seeds_fail():
    assert "ocean" in WORLD_CHOICES and "ocean:SEED" in WORLD_CHOICES
    for spec in ("ocean:", "ocean:x", "ocean:-1"):
        with pytest.raises(WorldError, match="seed"):
            load_world(spec)


def test_mesoscale_field_has_the_stated_se_covariance():
    # Ensemble autocovariance (known zero mean) over 8 seeds against
    # C(d) = exp(-d^2 / 2 l^2) along each axis, l = e^3.4 (x) and e^3.2 (y).
    fields = [ocean.mesoscale_field(rng.stream(s, "worlds.ocean.mesoscale")) for s in range(8)]
    lx, ly = ocean.LENGTHSCALES_PX
    for lag in range(0, 61, 5):
        cx = np.mean([np.mean(f[:, lag:] * f[:, :f.shape[1] - lag]) for f in fields])
        cy = np.mean([np.mean(f[lag:] * f[:f.shape[0] - lag]) for f in fields])
        assert cx == pytest.approx(math.exp(-lag ** 2 / (2 * lx ** 2)), abs=0.05), lag
        assert cy == pytest.approx(math.exp(-lag ** 2 / (2 * ly ** 2)), abs=0.05), lag


@pytest.mark.parametrize("spec", ["ocean", "ocean:1"])
def test_a_gp_fitted_to_the_map_finds_the_papers_lengthscales(worlds, spec):
    # LOO-CV fit of an SE-ARD GP on 400 random water pixels of the finished map
    # (coast, gradient and grey remap included): within 0.3 in log (x 1.35) of
    # the paper's fitted l_x = e^3.4, l_y = e^3.2 px, from a start far from them.
    b = worlds[spec].bathymetry
    j, i = np.nonzero(np.isfinite(b.depth))
    pick = np.random.default_rng(0).choice(j.size, 400, replace=False)
    X = np.column_stack([b.x[i[pick]], b.y[j[pick]]])
    y = b.depth[j[pick], i[pick]]
    y = y - y.mean()
    kernel, _, _ = fit_hyperparameters(X, y, SquaredExponentialARD(y.var(), [10.0, 10.0]), 1.0)
    log_l = np.log(kernel.lengthscales)
    assert log_l[0] == pytest.approx(3.4, abs=0.3)
    assert log_l[1] == pytest.approx(3.2, abs=0.3)
