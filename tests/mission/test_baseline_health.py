"""The baselines' own learners are healthy, so a "win" against a broken baseline is caught.

Each lawnmower's NMSE at the end of its first pass (summary.json ``sweep_end_sample``) on lake
variants must stay below 0.05; measured on the 11 lake worlds with the issue-12 learner: 0.004-0.014
(lawnmower-high) and 0.006-0.027 (lawnmower-low). Before issue 12, LOO-CV on the line-shaped BV sets
returned lengthscales of 47-184 m and noise of 0.5-1.4 m^2, which broke these maps on bumpy lakes.
"""

from __future__ import annotations

import csv

import pytest

from asvsim.mission.config import TrialConfig
from asvsim.mission.run import run_trial
from tests.mission.coarse import COARSE

BOUND = 0.05


@pytest.mark.slow
@pytest.mark.parametrize("world", ["lake", "lake:3", "lake:5"])
@pytest.mark.parametrize("planner", ["lawnmower-low", "lawnmower-high"])
def test_each_lawnmower_maps_well_at_its_sweep_end(tmp_path, world, planner):
    samples = 1200 if planner == "lawnmower-low" else 2000
    cfg = TrialConfig(world=world, planner=planner, platform="kinematic", samples=samples, **COARSE)
    summary = run_trial(cfg, tmp_path / "t", progress=False, figures=False)
    end = summary["sweep_end_sample"]
    assert end is not None and end <= samples
    rows = list(csv.DictReader((tmp_path / "t" / "metrics.csv").open()))
    assert float(rows[end - 1]["nmse"]) < BOUND
