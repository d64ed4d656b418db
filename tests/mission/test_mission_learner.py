"""Issue 12 on the mission side: honest-uncertainty scores, refits accepted or refused, the
calibration trigger, the sweep's end and the world's own GP defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from learning import SOGPBreakdown, SparseOnlineGP, SquaredExponentialARD
from asvsim.core.config import load_toml
from asvsim.errors import SimulationDiverged
from asvsim.mission.config import GPConfig, TrialConfig
from asvsim.mission.loop import initial_model, run_mission, with_world_gp_defaults
from asvsim.mission.run import load_trial_world, run_trial
from asvsim.mission.scoring import NLPD_VAR_FLOOR, MapScorer
from asvsim.mission.trial import Recorder
from tests.mission.coarse import COARSE


def _field(p):
    return 8 + 3 * np.sin(p[:, 0] / 25) + 2 * np.cos(p[:, 1] / 30)


def test_nlpd_and_coverage_equal_the_predictive_density_computed_directly():
    g = np.random.default_rng(5)
    nodes = g.uniform(-80, 80, size=(400, 2))
    # Over-confident on purpose (sf2 far below the field's spread), so coverage is not trivially 1.
    model = SparseOnlineGP(SquaredExponentialARD(0.3, [20.0, 25.0], mean_var=0.3), 0.05, capacity=25)
    for p in g.uniform(-80, 80, size=(200, 2)):
        model.update(p, _field(p[None])[0] + 0.2 * g.standard_normal())
    scorer = MapScorer(nodes)
    truth = _field(nodes)
    scorer.set_truth(truth)
    nugget = 0.03
    nlpd, coverage, nlpd_nugget, coverage_nugget = scorer.uncertainty(model, nugget=nugget)
    mean, var = model.predict(nodes)
    for extra, got_nlpd, got_coverage in ((0.0, nlpd, coverage), (nugget, nlpd_nugget, coverage_nugget)):
        sd = np.sqrt(var + NLPD_VAR_FLOOR + extra)
        assert got_nlpd == pytest.approx(-np.mean(norm.logpdf(truth, loc=mean, scale=sd)), rel=1e-10)
        inside = (truth >= norm.ppf(0.025, mean, sd)) & (truth <= norm.ppf(0.975, mean, sd))
        assert got_coverage == pytest.approx(np.mean(inside), abs=1.0 / len(nodes))
        assert 0.0 < got_coverage < 1.0
    assert coverage_nugget > coverage  # a wider interval covers more
    with pytest.raises(ValueError, match="nugget"):
        scorer.uncertainty(model, nugget=-1.0)
    assert scorer.flat_nmse(7.0) == pytest.approx(np.mean((7.0 - truth) ** 2) / np.var(truth))


def test_uncertainty_is_scored_at_its_cadence_and_the_summary_has_the_final_one(tmp_path):
    cfg = TrialConfig(platform="kinematic", samples=95, uncertainty_every=20)
    summary = run_trial(cfg, tmp_path / "run", progress=False, figures=False)
    import csv

    rows = list(csv.DictReader((tmp_path / "run" / "metrics.csv").open()))
    scored = [int(r["sample"]) for r in rows if r["nlpd"] != "nan"]
    assert scored == [20, 40, 60, 80]
    assert math.isfinite(summary["final_nlpd"]) and 0.0 <= summary["final_coverage95"] <= 1.0
    assert [int(r["sample"]) for r in rows if r["coverage95_nugget"] != "nan"] == scored
    # Exact soundings: the whole fitted noise is nugget, so the wider interval covers at least as much.
    assert summary["final_coverage95_nugget"] >= summary["final_coverage95"]
    world = load_trial_world(cfg)
    first = float(next(csv.DictReader((tmp_path / "run" / "samples.csv").open()))["depth_measured"])
    truth = world.eval_grid.values(world.truth(0))
    assert summary["flat_prior_nmse"] == pytest.approx(np.mean((first - truth) ** 2) / np.var(truth))


class _Refusing(SparseOnlineGP):
    """An SOGP whose every re-estimation fails learning's improvement rule."""

    def refit_hyperparameters(self, **kw):
        return super().refit_hyperparameters(min_improvement=1e12, **kw)


def _mission(model_cls=None, **kw):
    cfg = TrialConfig(platform="kinematic", duration_s=0.0, **kw)
    world = load_trial_world(cfg)
    rec = Recorder(world)
    model = None
    if model_cls is not None:
        base = initial_model(cfg, world)
        model = model_cls(base.kernel, base.noise_var, capacity=cfg.capacity,
                          novelty_tol=cfg.gp.novelty_tol, prior_mean=8.0)
    final = run_mission(cfg, world, rec, model=model)
    return rec, final


def test_a_refused_refit_changes_nothing_and_does_not_replan():
    kw = dict(samples=400, capacity=20, rho0=0.3, planner="random")
    rec, final = _mission(_Refusing, **kw)
    assert len(rec.refit_infos) >= 2
    assert all(not info["accepted"] and info["reason"] in ("not_improving", "pinned")
               for info in rec.refit_infos)
    assert any(info["reason"] == "not_improving" for info in rec.refit_infos)
    assert rec.reestimation_samples == [] and not any(m.reestimated for m in rec.metrics)
    start = initial_model(TrialConfig(platform="kinematic", samples=1), load_trial_world(TrialConfig()))
    assert final.kernel.signal_var == start.kernel.signal_var and final.noise_var == start.noise_var
    accepted_rec, _ = _mission(SparseOnlineGP, **kw)
    accepted = accepted_rec.reestimation_samples
    assert accepted and all(n in accepted_rec.replan_samples for n in accepted)


def test_the_calibration_check_calls_a_refit_that_rho_never_would():
    kw = dict(samples=300, rho0=1.0, planner="random")  # rho = replacements / capacity never exceeds 1
    rec, _ = _mission(**kw, gp=GPConfig(calibration_window=25))
    assert len(rec.refit_infos) >= 1
    off, _ = _mission(**kw, gp=GPConfig(calibration_window=0))
    assert off.refit_infos == []


def test_calibration_band_must_contain_one():
    from asvsim.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^gp\.calibration_band"):
        GPConfig(calibration_band=(1.5, 4.0))


@pytest.mark.parametrize("planner,expect_end", [("lawnmower-low", True), ("informative", False)])
def test_sweep_end_sample_is_when_the_first_pass_ends(tmp_path, planner, expect_end):
    cfg = TrialConfig(platform="kinematic", samples=1600, planner=planner, **COARSE)
    world = load_trial_world(cfg)
    rec = Recorder(world, cfg.uncertainty_every)
    run_mission(cfg, world, rec)
    if expect_end:
        assert rec.sweep_end_sample == rec.replan_samples[1]  # the next plan starts the sweep again
    else:
        assert rec.sweep_end_sample is None


def test_the_ocean_brings_the_papers_initial_hyperparameters_into_config_toml(tmp_path):
    ocean = load_trial_world(TrialConfig(world="ocean:1", platform="kinematic", samples=1))
    cfg = with_world_gp_defaults(TrialConfig(world="ocean:1", platform="kinematic", samples=30), ocean)
    assert cfg.gp.signal_var == pytest.approx(math.exp(2)) and cfg.gp.noise_var == pytest.approx(math.exp(-2))
    assert cfg.gp.lengthscales_m == pytest.approx((math.e, math.e))
    mine = TrialConfig(world="ocean:1", platform="kinematic", samples=30, gp=GPConfig(signal_var=3.0))
    assert with_world_gp_defaults(mine, ocean).gp.signal_var == 3.0  # a value set by the user stays
    lake = load_trial_world(TrialConfig())
    plain = TrialConfig(platform="kinematic", samples=30)
    assert with_world_gp_defaults(plain, lake) is plain
    run_trial(TrialConfig(world="ocean:1", platform="kinematic", samples=30), tmp_path / "o",
              progress=False, figures=False)
    assert load_toml(TrialConfig, tmp_path / "o" / "config.toml").gp == cfg.gp


class _BreaksAtTen(SparseOnlineGP):
    """An SOGP whose 10th update breaks down numerically."""

    def update(self, x, y):
        if self.n_updates == 9:
            raise SOGPBreakdown("SOGP state is no longer finite after ping 9")
        super().update(x, y)


def test_a_breakdown_of_the_sogp_stops_the_trial_naming_the_sample_and_the_key():
    cfg = TrialConfig(platform="kinematic", planner="random", samples=30, duration_s=0.0)
    world = load_trial_world(cfg)
    model = _BreaksAtTen(initial_model(cfg, world).kernel, cfg.gp.noise_var, capacity=cfg.capacity)
    with pytest.raises(SimulationDiverged, match=r"sample 10: .*gp\.refit_min_noise_ratio"):
        run_mission(cfg, world, Recorder(world), model=model)
