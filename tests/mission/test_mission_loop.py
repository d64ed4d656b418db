"""Algorithm 2 on the kinematic platform: hyperparameter conversion, stepping, rho, re-planning, scoring."""

import math

import numpy as np
import pytest
from pyproj import Geod

from asvsim.world import lake
from asvsim.core.geo import Datum
from asvsim.mission.config import GPConfig, TrialConfig
from asvsim.mission.run import load_trial_world
from asvsim.mission.loop import initial_model, lengthscales_m, run_mission
from asvsim.platforms.carriers import KinematicPlatform
from asvsim.mission.scoring import MapScorer
from asvsim.mission.trial import Recorder
from asvsim.sensors.sounder import Ping
from learning import SparseOnlineGP, SquaredExponentialARD
from tests.mission.coarse import COARSE


def test_lengthscale_conversion_matches_geodesic_distances():
    d = math.exp(-8.0)
    geod = Geod(ellps="WGS84")
    lat0, lon0 = lake.DATUM.lat0, lake.DATUM.lon0
    _, _, east = geod.inv(lon0, lat0, lon0 + d, lat0)
    _, _, north = geod.inv(lon0, lat0, lon0, lat0 + d)
    got = lengthscales_m(GPConfig(), lake.DATUM)
    np.testing.assert_allclose(got, [east, north], rtol=1e-4)
    np.testing.assert_allclose(got, [31.0, 37.0], atol=0.5)        # the paper's "31 m, 37 m"
    assert lengthscales_m(GPConfig(), Datum(60.0, 0.0))[0] < got[0]  # parallels shrink northwards
    np.testing.assert_array_equal(lengthscales_m(GPConfig(lengthscales_m=(5.0, 6.0)), lake.DATUM), [5, 6])


def test_kinematic_platform_pings_every_step_along_a_polyline():
    world = load_trial_world(TrialConfig(platform="kinematic", samples=10))
    plat = KinematicPlatform(world, (0.0, 0.0), step_m=1.5, speed_mps=1.5)
    route = np.array([[10.0, 0.0], [10.0, 7.3], [-4.0, 7.3]])
    pings = list(plat.travel(route))
    length = 10.0 + 7.3 + 14.0
    assert len(pings) == int(length // 1.5)
    # Consecutive pings are exactly one step apart *along the path*: arc length = k * step.
    def arc(p):
        x, y = p.x_true, p.y_true
        if y == 0.0:
            return x
        if x == 10.0:
            return 10.0 + y
        return 17.3 + (10.0 - x)
    s = np.array([arc(p) for p in pings])
    np.testing.assert_allclose(s, 1.5 * np.arange(1, len(pings) + 1), atol=1e-9)
    np.testing.assert_allclose([p.time for p in pings], s / 1.5)
    assert plat.distance_m == pytest.approx(length)
    # Exact truth at the exact position.
    for p in pings:
        assert p.depth_measured == p.depth_true == world.bathymetry.depth_at(p.x_true, p.y_true)
        assert (p.x_est, p.y_est) == (p.x_true, p.y_true)
        assert p.status == "ok"
    # The spacing carries over into the next route.
    nxt = next(plat.travel([[-4.0, 20.0]]))
    assert (nxt.y_true - 7.3) + (length - 1.5 * len(pings)) == pytest.approx(1.5)


class _Probe(Recorder):
    """A recorder that also notes the model's rho, BV count and kernel after every sample."""

    def __init__(self, world, uncertainty_every):
        super().__init__(world, uncertainty_every)
        self.probes = []

    def sample(self, model, platform, reestimated):
        super().sample(model, platform, reestimated)
        self.probes.append((model.rho, model.n_bv, tuple(model.kernel.log_params), reestimated))


def _run(**kw):
    cfg = TrialConfig(platform="kinematic", duration_s=0.0, **{**COARSE, **kw})
    world = load_trial_world(cfg)
    rec = _Probe(world, uncertainty_every=cfg.uncertainty_every)
    model = run_mission(cfg, world, rec)
    return cfg, rec, model


def test_reestimation_follows_rho_and_triggers_a_replan():
    cfg, rec, _ = _run(samples=400, capacity=30, rho0=0.3)
    events = rec.reestimation_samples
    assert len(events) >= 2
    previous = None
    for n, (rho, n_bv, theta, reestimated) in enumerate(rec.probes, start=1):
        if reestimated:
            assert rho == 0.0                                   # reset after the re-estimation
            assert n in rec.replan_samples                      # Algorithm 2: break and re-plan
            assert n_bv <= cfg.capacity
        else:
            # Nobody passes the threshold unnoticed (unless the BV set is too small to fit on).
            assert rho <= cfg.rho0 or n_bv < cfg.gp.min_refit_bv
            if previous is not None:
                assert theta == previous                        # hyperparameters change only on re-estimation
        previous = theta
    assert rec.replan_samples[0] == 0
    assert max(p[1] for p in rec.probes) <= cfg.capacity


def test_lawnmower_keeps_its_sweep_through_reestimations():
    _, rec, _ = _run(samples=500, capacity=20, rho0=0.3, planner="lawnmower-low")
    assert len(rec.reestimation_samples) >= 3
    assert rec.replan_samples == [0]        # planned once; re-estimation does not re-plan it


def test_budget_stops_at_samples_or_duration():
    _, rec, _ = _run(samples=123)
    assert len(rec.metrics) == 123
    cfg = TrialConfig(platform="kinematic", duration_s=60.0)
    world = load_trial_world(cfg)
    rec = Recorder(world)
    run_mission(cfg, world, rec)
    assert rec.metrics[-1].sim_time_s >= 60.0 > rec.metrics[-2].sim_time_s


def test_map_scorer_equals_direct_prediction_through_deletions_and_refits():
    g = np.random.default_rng(3)
    pts = g.uniform(-80, 80, size=(300, 2))
    truth_pts = g.uniform(-80, 80, size=(500, 2))
    f = lambda p: 8 + 3 * np.sin(p[:, 0] / 25) + 2 * np.cos(p[:, 1] / 30)
    model = SparseOnlineGP(SquaredExponentialARD(20.0, [25.0, 25.0]), 0.1, capacity=15)
    scorer = MapScorer(truth_pts)
    t = f(truth_pts)
    scorer.set_truth(t)
    for i, p in enumerate(pts):
        model.update(p, f(p[None])[0] + 0.1 * g.standard_normal())
        if i in (120, 250):
            model.refit_hyperparameters()
        if i % 7 == 0 or i in (121, 251):
            mse, nmse, mean_var = scorer.score(model)
            mean, var = model.predict(truth_pts)
            assert mse == pytest.approx(np.mean((mean - t) ** 2), rel=1e-9, abs=1e-12)
            assert nmse == pytest.approx(mse / np.var(t), rel=1e-12)
            # sf2 + mean(k^T C k) cancels (sf2 up to ~500 here): compare at sf2's precision.
            assert mean_var == pytest.approx(np.mean(var), rel=1e-9, abs=1e-8 * model.kernel.signal_var)
    assert model.replacements > 0 or model.n_bv == 15


def test_recorder_scores_against_the_frame_in_force():
    world = load_trial_world(TrialConfig(world="dynamic:1", platform="kinematic", samples=10,
                                         dynamic_period_samples=50))
    rec = Recorder(world)
    grid = world.eval_grid
    np.testing.assert_array_equal(rec.truth(49), grid.values(world.field.frame(0)))
    np.testing.assert_array_equal(rec.truth(50), grid.values(world.field.frame(1)))
    assert not np.array_equal(rec.truth(49), rec.truth(50))


def test_informative_beats_random_on_the_lake_over_seeds():
    # At 1000 samples (NMSE over seeds 0-4: informative 0.030 +/- 0.012, random 0.115 +/- 0.074);
    # at 400 both are still covering the lake and score alike (0.23 each).
    n = 1000
    results = {}
    for planner in ("informative", "random"):
        results[planner] = []
        for seed in range(4):
            _, rec, _ = _run(samples=n, planner=planner, seed=seed, world=f"lake:{seed}")
            results[planner].append(rec.metrics[-1].nmse)
    inf, rnd = np.array(results["informative"]), np.array(results["random"])
    assert inf.mean() < 0.6 * rnd.mean()
    assert np.sum(inf < rnd) >= 3


class _ScriptedPlatform:
    """Pings from a script whatever the route, 1 s apart; the estimate is 2 m east, 1 m south of the truth."""

    def __init__(self, script):
        self.script, self.time, self.distance_m, self.closed = list(script), 0.0, 0.0, False
        self.yielded = []
        self.position = np.array(self.script[0][:2]) + (2.0, -1.0)

    def travel(self, route):
        while self.script:
            x, y, depth = self.script.pop(0)
            self.time += 1.0
            self.distance_m += 1.5
            self.position = np.array([x + 2.0, y - 1.0])
            self.yielded.append(Ping(time=self.time, x_true=x, y_true=y, x_est=x + 2.0, y_est=y - 1.0,
                                     depth_measured=depth, depth_true=depth + 0.1,
                                     status="ok" if math.isfinite(depth) else "dropout"))
            yield self.yielded[-1]

    def hold(self, seconds):
        return 0.0

    def close(self):
        self.closed = True


class _FixedPlanner:
    """Always the same two waypoints; notes each call's start."""

    exhausted = False

    def __init__(self, waypoints):
        self.waypoints, self.starts = np.asarray(waypoints, dtype=float), []

    def plan(self, model, start):
        self.starts.append(np.array(start))
        return self.waypoints


def test_collaborators_passed_in_are_the_ones_used():
    # A scripted platform and planner: the SOGP must learn exactly the scripted samples, at the
    # *estimated* positions, skipping the dropout; the prior mean is the first sounding's depth.
    cfg = TrialConfig(platform="kinematic", samples=5, duration_s=0.0)
    world = load_trial_world(cfg)
    x0, y0 = world.default_start
    script = [(x0 + 3.0 * i, y0 + 1.0 * i, 4.0 + 0.5 * i) for i in range(8)]
    script[2] = (script[2][0], script[2][1], math.nan)                          # a dropout
    platform, planner = _ScriptedPlatform(script), _FixedPlanner([[x0 + 10.0, y0], [x0 + 20.0, y0]])
    rec = Recorder(world)
    model = run_mission(cfg, world, rec, platform=platform, planner=planner)
    assert len(platform.yielded) == 6                                            # 5 samples and the dropout
    assert all(r.ping is p for r, p in zip(rec.pings, platform.yielded, strict=True))   # recorded unchanged
    assert [r.sample for r in rec.pings] == [1, 2, 0, 3, 4, 5]
    assert len(rec.metrics) == 5 and not platform.closed                       # the caller's to close
    np.testing.assert_array_equal(planner.starts[0], np.array([x0, y0]) + (2.0, -1.0))
    reference = initial_model(cfg, world, prior_mean=4.0)
    for p in platform.yielded:
        if math.isfinite(p.depth_measured):
            reference.update((p.x_est, p.y_est), p.depth_measured)
    probe = np.array([[x0 + 5.0, y0 + 2.0], [x0 - 7.0, y0 + 9.0]])
    np.testing.assert_array_equal(model.predict(probe)[0], reference.predict(probe)[0])
    assert model.prior_mean == 4.0


def test_a_model_passed_in_is_learned_as_given():
    # Its prior mean is kept (no re-centring on the first sounding); it is the model returned.
    cfg = TrialConfig(platform="kinematic", planner="random", samples=30, duration_s=0.0)
    world = load_trial_world(cfg)
    given = initial_model(cfg, world, prior_mean=3.0)
    rec = Recorder(world)
    assert run_mission(cfg, world, rec, model=given) is given
    assert given.prior_mean == 3.0 and given.n_updates == 30 and not rec.reestimation_samples
    default = run_mission(cfg, world, Recorder(world))
    assert default.prior_mean == rec.pings[0].ping.depth_measured != 3.0     # same seed: the same first ping
