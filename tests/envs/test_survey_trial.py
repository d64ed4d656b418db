"""Survey-v0 is the trial's mission: the informative reference policy reproduces ``asvsim trial``."""

from __future__ import annotations

import numpy as np
import pytest

from asvsim.core.io import atomic_write_csv
from asvsim.mission.config import KinematicConfig, PlanningConfig, TrialConfig
from asvsim.mission.run import run_trial
from asvsim.mission.trial import METRICS_COLUMNS

pytest.importorskip("gymnasium")
from asvsim.envs.policies import InformativePolicy, run_episode
from asvsim.envs.survey import SurveyEnv

# Short, but with plans cut by accepted re-estimations and plans run to their end (measured:
# 4 accepted re-estimations, 6 plans), so both ways rho restarts are exercised.
TRIAL = TrialConfig(platform="kinematic", samples=120, capacity=15, eval_max_nodes=2048,
                    kinematic=KinematicConfig(step_m=8.0), planning=PlanningConfig(n_waypoints=5))


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    out = tmp_path_factory.mktemp("survey") / "trial"
    summary = run_trial(TRIAL, out, progress=False, figures=False)
    assert summary["reestimations"] >= 2 and summary["replans"] > summary["reestimations"] + 1
    return out / "metrics.csv", summary


def test_informative_policy_reproduces_the_trial_metrics_csv_exactly(tmp_path, trial):
    metrics_csv, summary = trial
    env = SurveyEnv(TRIAL, action="discrete", random_start=False)
    episode = run_episode(env, InformativePolicy(env), seed=TRIAL.seed)
    assert episode["terminated"] and env.mission.samples == TRIAL.samples
    atomic_write_csv(tmp_path / "env.csv", METRICS_COLUMNS, (m.row() for m in env.recorder.metrics))
    assert (tmp_path / "env.csv").read_bytes() == metrics_csv.read_bytes()
    # The NMSE reward telescopes from 1 (a flat map at the truth's mean) to the final NMSE.
    assert episode["return"] == pytest.approx(1.0 - summary["final_nmse"], abs=1e-12)


def test_box_variant_runs_the_same_mission_to_round_off(trial):
    """The box's [-1, 1] coordinates move the waypoints by ~1e-14 m: the same samples and
    re-estimations, the metrics within 1e-4 (measured: 3e-5)."""
    metrics_csv, _ = trial
    env = SurveyEnv(TRIAL, action="box", random_start=False)
    run_episode(env, InformativePolicy(env), seed=TRIAL.seed)
    expected = np.genfromtxt(metrics_csv, delimiter=",", skip_header=1)
    got = env.recorder.metrics_table()
    assert got.shape == expected.shape
    assert np.allclose(got, expected, rtol=1e-4, atol=1e-9, equal_nan=True)
