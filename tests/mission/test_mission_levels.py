"""Map quality levels of Algorithm 2 on the default lake: no planner ends worse than its prior.

The reference is the mission's untrained prior: a flat map at the first
sounding's depth b0 (the model's initial prior mean), whose MSE over the
evaluation nodes with truth t is mean((t - b0)^2). A learner that blows up
(a zero-mean prior with sf2 on its bound, lengthscales far below the line
spacing) exceeds it many times over; these tests pin that it does not.
"""

import logging

import numpy as np
import pytest

from asvsim.world.geofence import Geofence
from asvsim.mission.config import GPConfig, KinematicConfig, TrialConfig
from asvsim.mission.run import load_trial_world
from asvsim.mission.loop import build_planner, initial_model, make_platform, planning_start, run_mission
from asvsim.errors import ConfigError
from asvsim.mission.trial import Recorder
from asvsim.world.catalogue import load_world
from planning.lawnmower import PRESET_SAMPLES
from tests.mission.coarse import COARSE

PLANNERS = ("informative", "lawnmower-high", "lawnmower-low", "random")
SAMPLES = 2000


class _Probe(Recorder):
    """A recorder that also notes the model's hyperparameters after every sample."""

    def __init__(self, world, uncertainty_every):
        super().__init__(world, uncertainty_every)
        self.params = []

    def sample(self, model, platform, reestimated):
        super().sample(model, platform, reestimated)
        self.params.append((model.kernel.signal_var, *model.kernel.lengthscales, model.noise_var, model.prior_mean))


def _run(**kw):
    cfg = TrialConfig(platform="kinematic", duration_s=0.0, **{**COARSE, **kw})
    world = load_trial_world(cfg)
    rec = _Probe(world, cfg.uncertainty_every)
    run_mission(cfg, world, rec)
    return cfg, world, rec


@pytest.fixture(scope="module")
def runs():
    return {p: _run(planner=p, samples=SAMPLES) for p in PLANNERS}


def _prior_mse(rec):
    """MSE of the flat map at the first sounding's depth (the untrained model's map)."""
    b0 = rec.pings[0].ping.depth_measured
    return float(np.mean((rec.truth(0) - b0) ** 2))


@pytest.mark.parametrize("planner", PLANNERS)
def test_no_planner_ends_worse_than_the_prior_nor_blows_up_on_the_way(runs, planner):
    _, _, rec = runs[planner]
    mse = [m.mse for m in rec.metrics]
    prior = _prior_mse(rec)
    assert rec.params[0][4] == rec.pings[0].ping.depth_measured   # the prior mean starts at the first sounding
    assert max(mse) <= 1.5 * prior
    assert mse[-1] <= prior
    # And the map is good by the end: the best constant map scores NMSE 1 (measured 0.012-0.039).
    assert rec.metrics[-1].nmse < 0.1


def test_lawnmower_low_ends_its_sweep_with_a_good_map(runs):
    _, _, rec = runs["lawnmower-low"]
    end = rec.replan_samples[1]                  # the finished sweep is re-planned (started again)
    assert 0.9 * PRESET_SAMPLES["low"] < end < 1.3 * PRESET_SAMPLES["low"]
    assert rec.metrics[end - 1].nmse < 0.1         # NMSE when the sweep is done (measured 0.012)


@pytest.mark.parametrize("planner", ["informative", "lawnmower-low"])
def test_reestimates_stay_inside_the_physical_box(runs, planner):
    cfg, world, rec = runs[planner]
    gp = cfg.gp
    xmin, xmax, ymin, ymax = world.bathymetry.bounds
    extent = max(xmax - xmin, ymax - ymin)
    depths = np.array([r.ping.depth_measured for r in rec.pings])
    assert len(rec.reestimation_samples) >= 2  # accepted ones (measured 2 on each, 2026-12)
    for n in rec.reestimation_samples:
        sf2, l_e, l_n, sn2, b = rec.params[n - 1]
        v = max(np.var(depths[:n]), gp.refit_min_var)     # no dropouts on the kinematic platform
        lo, hi = gp.refit_signal_var_factors
        rtol = 1e-9
        assert lo * v * (1 - rtol) <= sf2 <= hi * v * (1 + rtol)  # the mean term moves with sf2 (tied)
        for ell in (l_e, l_n):
            assert gp.refit_min_lengthscale_m * (1 - rtol) <= ell <= extent * (1 + rtol)
        sn2_low = max(gp.refit_min_noise_var, gp.refit_min_noise_ratio * v)
        assert sn2_low * (1 - rtol) <= sn2 <= max(v, sn2_low) * (1 + rtol)
        assert min(depths[:n]) <= b <= max(depths[:n])   # re-centred on (BV) soundings


@pytest.mark.parametrize("step_m", [1.0, 3.0])
def test_lawnmower_preset_counts_samples_at_the_kinematic_step(step_m):
    # The sweep must take about PRESET_SAMPLES["low"] samples whatever the step, plus the
    # transit from the start to its first waypoint. Sized at 1.5 m per ping instead, the
    # sweep would take ~1500 samples at 1 m and ~500 at 3 m.
    cfg, world, rec = _run(planner="lawnmower-low", samples=1600, kinematic=KinematicConfig(step_m=step_m))
    start = world.default_start
    first = build_planner(cfg, world, Geofence(world.bathymetry, start)).plan(initial_model(cfg, world), start)[0]
    transit = np.hypot(*(first - start)) / step_m
    end = rec.replan_samples[1]
    assert abs(end - transit - PRESET_SAMPLES["low"]) < 0.05 * PRESET_SAMPLES["low"]


def _pond_world(tmp_path):
    x = np.linspace(0, 100, 51)
    y = np.linspace(0, 80, 41)
    depth = np.full((41, 51), 6.0)
    depth[:, :10] = np.nan                  # land west of x = 18 m; water from x = 20 m on
    path = tmp_path / "w.npz"
    np.savez(path, depth=depth, x=x, y=y)
    return load_world(str(path))


def test_a_position_off_the_water_is_snapped_to_the_nearest_reachable_node(tmp_path, caplog):
    world = _pond_world(tmp_path)
    fence = Geofence(world.bathymetry, (50.0, 40.0))
    here, snapped = planning_start(fence, world, (50.3, 40.1))
    assert not snapped and np.array_equal(here, [50.3, 40.1])
    # Brute force over the water nodes: land ends at x = 18 m, the grid at x = 100 m.
    for pos, expected in (((5.0, 40.3), (20.0, 40.0)), ((107.0, 12.2), (100.0, 12.0)), ((60.0, -9.0), (60.0, 0.0))):
        with caplog.at_level(logging.WARNING, logger="asvsim.mission.loop"):
            here, snapped = planning_start(fence, world, pos)
        assert snapped and np.allclose(here, expected)
        assert bool(fence.contains(*here))
        assert "outside the reachable water" in caplog.text


def test_a_platform_pushed_out_of_the_world_is_routed_back_not_refused(caplog):
    # A platform that starts 30 m west of the lake (as a boat pushed out by a current):
    # the first plan starts from the nearest water node and the route goes there first.
    cfg = TrialConfig(platform="kinematic", planner="random", samples=50, duration_s=0.0)
    world = load_trial_world(cfg)
    outside = np.array([world.bathymetry.bounds[0] - 30.0, world.default_start[1]])
    rec = Recorder(world)
    with caplog.at_level(logging.WARNING, logger="asvsim.mission.loop"):
        run_mission(cfg, world, rec, platform=make_platform(cfg, world, outside))
    assert "outside the reachable water" in caplog.text
    samples = [r.ping for r in rec.pings if r.sample > 0]
    assert len(samples) == 50
    assert min(p.x_true for p in samples) >= world.bathymetry.bounds[0]   # samples only once back on the water
    assert rec.pings[0].sample == 0                                        # the way back pinged nothing


def test_refit_box_settings_are_checked():
    with pytest.raises(ConfigError, match="refit_signal_var_factors"):
        GPConfig(refit_signal_var_factors=(4.0, 0.1))
    with pytest.raises(ConfigError, match="refit_min_noise_var"):
        GPConfig(refit_min_noise_var=2.0, refit_min_var=1.0)
