"""run_trial's folder: every file, their consistency, determinism, and failing cleanly."""

import csv
import json

import numpy as np
import pytest

from asvsim.errors import WorldError
from asvsim.errors import ConfigError
from asvsim.core.config import load_toml
from asvsim.core.geo import LocalFrame
from asvsim.mission.config import TrialConfig
from asvsim.mission.loop import build_planner
from asvsim.mission.run import load_trial_world, run_trial
from asvsim.mission.trial import (FIGURE_FILES, METRICS_COLUMNS, SAMPLES_COLUMNS, SUMMARY_VARYING, TRIAL_FILES,
                                  Recorder, SampleMetrics)
from asvsim.sensors.sounder import Ping
from asvsim.world.catalogue import load_world
from asvsim.world.geofence import Geofence

# The list of outputs, checked against the module's.
FILES = ("config.toml", "summary.json", "metrics.csv", "samples.csv", "waypoints.csv", "model.npz",
         "figures/truth.png", "figures/prediction.png", "figures/variance.png", "figures/path.png",
         "figures/mse.png")
SUMMARY_KEYS = ("world", "planner", "platform", "seed", "samples", "final_mse", "final_nmse", "distance_m",
                "sim_time_s", "wall_time_s", "real_time_factor", "hyperparameters", "reestimations")


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


@pytest.fixture(scope="module")
def kinematic_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "k"
    cfg = TrialConfig(platform="kinematic", planner="random", samples=250, duration_s=0.0, seed=4,
                      capacity=40)
    return cfg, out, run_trial(cfg, out, progress=False, figures=True)


def test_every_file_is_written(kinematic_run):
    _, out, summary = kinematic_run
    assert set(TRIAL_FILES + FIGURE_FILES) == set(FILES)
    for name in FILES:
        assert (out / name).is_file(), name
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]   # no partial folder left
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    for key in SUMMARY_KEYS:
        assert key in on_disk


def test_config_toml_is_the_resolved_config(kinematic_run):
    cfg, out, _ = kinematic_run
    assert load_toml(TrialConfig, out / "config.toml") == cfg


def test_metrics_and_samples_are_consistent(kinematic_run):
    cfg, out, summary = kinematic_run
    metrics = _rows(out / "metrics.csv")
    assert tuple(metrics[0]) == METRICS_COLUMNS
    m = np.array(metrics[1:], dtype=float)
    assert len(m) == summary["samples"] == cfg.samples
    np.testing.assert_array_equal(m[:, 0], np.arange(1, len(m) + 1))
    assert np.all(np.diff(m[:, 1]) > 0) and np.all(np.diff(m[:, 2]) > 0)
    np.testing.assert_allclose(m[:, 1], m[:, 2] / cfg.speed_mps)          # kinematic: t = s / v
    assert summary["final_mse"] == m[-1, 3] and summary["final_nmse"] == m[-1, 4]
    assert int(m[:, 7].sum()) == summary["reestimations"]
    samples = _rows(out / "samples.csv")
    assert tuple(samples[0]) == SAMPLES_COLUMNS
    s = np.array(samples[1:], dtype=float)
    assert len(s) == summary["pings"]
    # True depth of each ping is the world's depth at its true position.
    world = load_world(cfg.world)
    np.testing.assert_allclose(s[:, 8], world.bathymetry.depth_at(s[:, 3], s[:, 4]))
    np.testing.assert_array_equal(s[:, 7], s[:, 8])                        # ideal sounder


def test_recorder_rows_put_each_named_field_under_its_column():
    # Every field a distinct value, so a row in the wrong order cannot pass.
    world = load_world("lake")
    rec = Recorder(world)
    drop = Ping(time=1.5, x_true=2.0, y_true=3.0, x_est=4.0, y_est=5.0, depth_measured=float("nan"),
                depth_true=7.0, status="dropout")
    hit = Ping(time=2.5, x_true=12.0, y_true=13.0, x_est=14.0, y_est=15.0, depth_measured=16.0,
               depth_true=17.0, status="ok")
    rec.ping(drop, None)
    rec.ping(hit, 0)
    lat, lon, _ = LocalFrame(world.datum).to_geodetic(14.0, 15.0, 0.0)   # the estimated position's
    by_column = {"ping": 2, "sample": 1, "time_s": 2.5, "x_true": 12.0, "y_true": 13.0, "x_est": 14.0,
                 "y_est": 15.0, "depth_measured": 16.0, "depth_true": 17.0, "lat_deg": lat, "lon_deg": lon}
    assert rec.sample_rows()[1] == tuple(by_column[c] for c in SAMPLES_COLUMNS)
    assert rec.pings[0].row()[:2] == (1, 0)                       # a dropout is ping 1, no sample
    assert rec.pings[1].ping is hit                               # the platform's ping, unchanged
    np.testing.assert_array_equal(rec.path("true"), [[2.0, 3.0], [12.0, 13.0]])
    np.testing.assert_array_equal(rec.path("est"), [[4.0, 5.0], [14.0, 15.0]])
    with pytest.raises(ValueError, match="which"):
        rec.path("truth")
    m = SampleMetrics(sample=3, sim_time_s=4.0, distance_m=5.0, mse=6.0, nmse=7.0, mean_var=8.0, n_bv=9,
                      reestimated=True, replacements=10, rejected_newcomers=11, removed_redundant=12,
                      nlpd=13.0, coverage95=0.14, nlpd_nugget=15.0, coverage95_nugget=0.16)
    by_column = {"sample": 3, "sim_time_s": 4.0, "distance_m": 5.0, "mse": 6.0, "nmse": 7.0, "mean_var": 8.0,
                 "n_bv": 9, "reestimated": 1, "replacements": 10, "rejected_newcomers": 11,
                 "removed_redundant": 12, "nlpd": 13.0, "coverage95": 0.14, "nlpd_nugget": 15.0,
                 "coverage95_nugget": 0.16}
    assert m.row() == tuple(by_column[c] for c in METRICS_COLUMNS)
    assert type(m.row()[METRICS_COLUMNS.index("reestimated")]) is int  # written as 0 / 1, not True / False


def test_model_npz_reproduces_the_final_scores(kinematic_run):
    _, out, summary = kinematic_run
    with np.load(out / "model.npz") as z:
        mean, var, truth = z["mean"], z["var"], z["truth"]
        wet = np.isfinite(truth)
        mse = np.mean((mean[wet] - truth[wet]) ** 2)
        assert mse == pytest.approx(summary["final_mse"], rel=1e-9)
        assert mse / np.var(truth[wet]) == pytest.approx(summary["final_nmse"], rel=1e-9)
        assert np.mean(var[wet]) == pytest.approx(summary["final_mean_var"], rel=1e-6)
        assert z["bv_inputs"].shape == (summary["n_bv"], 2)
        np.testing.assert_allclose(z["lengthscales"], summary["hyperparameters"]["lengthscales_m"])
        assert z["path_true"].shape == (summary["pings"], 2)


def test_same_seed_gives_identical_files(kinematic_run, tmp_path):
    cfg, out, summary = kinematic_run
    again = tmp_path / "again"
    summary2 = run_trial(cfg, again, progress=False, figures=True)
    for name in FILES:
        if name != "summary.json":
            assert (out / name).read_bytes() == (again / name).read_bytes(), name
    strip = lambda d: {k: v for k, v in d.items() if k not in SUMMARY_VARYING}
    assert strip(summary) == strip(summary2)
    # A different seed changes the run (the random planner draws other waypoints).
    other = run_trial(TrialConfig(**{**cfg.__dict__, "seed": 5}), tmp_path / "other", progress=False,
                      figures=False)
    assert other["final_mse"] != summary["final_mse"]


def _no_trace(parent, name):
    return not (parent / name).exists() and not [p for p in parent.iterdir() if name in p.name]


def test_start_on_land_fails_before_any_folder(tmp_path):
    x = np.linspace(0, 100, 51)
    y = np.linspace(0, 80, 41)
    depth = np.full((41, 51), 6.0)
    depth[:, :10] = np.nan
    world = tmp_path / "w.npz"
    np.savez(world, depth=depth, x=x, y=y)
    cfg = TrialConfig(world=str(world), platform="kinematic", samples=20, start_xy=(5.0, 40.0))
    with pytest.raises(WorldError, match="on land"):
        run_trial(cfg, tmp_path / "run", progress=False)
    assert _no_trace(tmp_path, "run")


def test_unknown_world_planner_and_typos_fail_clearly(tmp_path):
    with pytest.raises(WorldError, match="unknown world"):
        run_trial(TrialConfig(world="atlantis", platform="kinematic", samples=5), tmp_path / "r")
    assert _no_trace(tmp_path, "r")
    with pytest.raises(ConfigError, match="planner"):
        TrialConfig(planner="greedy")
    with pytest.raises(ConfigError, match="platform"):
        TrialConfig(platform="boat")
    with pytest.raises(ConfigError, match="samples / duration_s"):
        TrialConfig(duration_s=0.0)
    bad = tmp_path / "bad.toml"
    bad.write_text('planner = "random"\n[gp]\nsignal_varr = 2.0\n')
    with pytest.raises(ConfigError, match=r"gp\.signal_varr"):
        load_toml(TrialConfig, bad)


def test_dynamic_world_is_refused_on_the_boat(tmp_path):
    with pytest.raises(WorldError, match="kinematic platform only"):
        run_trial(TrialConfig(world="dynamic", platform="mujoco", duration_s=5.0), tmp_path / "d",
                  progress=False)
    assert _no_trace(tmp_path, "d")


def test_failure_mid_run_leaves_no_folder(tmp_path):
    class Exploding:
        exhausted = False

        def __init__(self, inner):
            self.inner, self.calls = inner, 0

        def plan(self, model, start):
            self.calls += 1
            if self.calls > 1:
                raise RuntimeError("planner blew up")
            return self.inner.plan(model, start)

    cfg = TrialConfig(platform="kinematic", samples=2000)
    world = load_trial_world(cfg)
    planner = Exploding(build_planner(cfg, world, Geofence(world.bathymetry, world.default_start)))
    with pytest.raises(RuntimeError, match="blew up"):
        run_trial(cfg, tmp_path / "boom", progress=False, planner=planner)
    assert planner.calls == 2                                         # it did blow up mid-run
    assert _no_trace(tmp_path, "boom")


def test_existing_output_is_not_overwritten(tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="not empty"):
        run_trial(TrialConfig(platform="kinematic", samples=5), out, progress=False)
    assert (out / "keep.txt").read_text() == "mine"
    empty = tmp_path / "empty"
    empty.mkdir()
    run_trial(TrialConfig(platform="kinematic", samples=5), empty, progress=False, figures=False)
    assert (empty / "summary.json").is_file()


def test_dynamic_world_runs_kinematic(tmp_path):
    s = run_trial(TrialConfig(world="dynamic:3", platform="kinematic", samples=120,
                              dynamic_period_samples=40), tmp_path / "dyn", progress=False, figures=False)
    assert s["samples"] == 120 and np.isfinite(s["final_mse"])


def test_default_config_round_trips_through_toml(tmp_path):
    from asvsim.core.config import dumps_toml, to_mapping

    cfg = TrialConfig(start_xy=(3.0, -4.0), samples=7)
    path = tmp_path / "c.toml"
    path.write_text(dumps_toml(to_mapping(cfg)))
    assert load_toml(TrialConfig, path) == cfg       # every nested sub-config, the boat's included
