"""Tuning: the cost, the scenario draws, the search and its held-out fallback on costs with a
known optimum, and a tiny tuning end to end through the script."""

import dataclasses
import importlib.util
import math
import re
from pathlib import Path

import pytest

from asvsim.errors import ConfigError
from asvsim.core.config import load_toml
from asvsim.control.config import ControllerConfig, HeadingGains
from asvsim.mission.config import TrialConfig
from asvsim.platforms.controller_model import shipped_model
from asvsim.platforms.tuning import (TUNABLE, Tuner, TuningCost, draw_scenarios, get_gain,
                                    trial_gains_toml, with_gains)

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "tune_controller.py"


def test_cost_adds_its_documented_terms():
    figures = {"xte_mean": 0.4, "speed_dev_mean": 0.05, "effort": 0.5, "time_ratio": 1.1, "missed": 1}
    cost = TuningCost(w_xte=1.0, w_speed=2.0, w_effort=0.2, w_time=2.0, w_missed=10.0)
    assert cost.of(figures) == pytest.approx(0.4 + 0.1 + 0.1 + 0.2 + 10.0)


def test_scenario_sets_are_seeded_and_disjoint():
    a = draw_scenarios(4, 3, "train")
    assert a == draw_scenarios(4, 3, "train")
    assert a != draw_scenarios(4, 3, "held_out")
    assert a != draw_scenarios(5, 3, "train")
    assert all(0.0 <= s.current_speed <= 0.4 and 2.0 <= s.wind_speed <= 7.0 for s in a)
    with pytest.raises(ValueError, match="count"):
        draw_scenarios(0, 0, "train")


def test_with_gains_replaces_and_validates():
    cfg = with_gains(ControllerConfig(), {"heading.omega_n": 0.9, "los.lookahead": 11.0})
    assert get_gain(cfg, "heading.omega_n") == 0.9 and cfg.los.lookahead == 11.0
    assert cfg.heading.zeta == HeadingGains().zeta
    with pytest.raises(ConfigError, match=r"los\.lookahead"):
        with_gains(cfg, {"los.lookahead": -1.0})


class _QuadraticTuner(Tuner):
    """A Tuner whose run cost is known in closed form: (log(omega_n / best))^2 + 1, with the
    best omega_n [rad/s] per scenario set; no simulation."""

    def __init__(self, train, best_train: float, best_held_out: float) -> None:
        super().__init__(make_loop=None, course=[[0.0, 0.0]], max_time=1.0, progress=False)
        self.train, self.best = list(train), (best_train, best_held_out)

    def run_cost(self, config, scenario):
        best = self.best[0] if scenario in self.train else self.best[1]
        return math.log(config.heading.omega_n / best) ** 2 + 1.0


def test_tuning_moves_poor_gains_towards_the_optimum_and_rounds_them():
    train, held = draw_scenarios(0, 2, "train"), draw_scenarios(0, 2, "held_out")
    start = ControllerConfig(guidance="pursuit", heading=HeadingGains(omega_n=0.7))
    result = _QuadraticTuner(train, 2.0, 2.0).tune(start, train, held, max_evals=40)
    assert not result.fell_back and result.config == result.candidate
    # Held-out excess cost (log(0.7/2)^2 = 1.10 at the start) cut by at least 90 %.
    assert result.held_out_before == pytest.approx(math.log(0.7 / 2.0) ** 2 + 1.0)
    assert result.held_out_after - 1.0 < 0.1 * (result.held_out_before - 1.0)
    for key, _, _ in TUNABLE["pursuit"]:
        value = get_gain(result.config, key)
        assert value == float(f"{value:.3g}")  # three significant digits, no 2.5999999999999996


def test_tuning_falls_back_to_the_start_when_the_held_out_cost_does_not_improve():
    """Training prefers omega_n = 2.5, the held-out set the start's 1.0: every move the search
    makes costs more on the held-out set, so the start must come back."""
    train, held = draw_scenarios(0, 2, "train"), draw_scenarios(0, 2, "held_out")
    start = ControllerConfig(guidance="pursuit", heading=HeadingGains(omega_n=1.0))
    result = _QuadraticTuner(train, 2.5, 1.0).tune(start, train, held, max_evals=20)
    assert result.fell_back and result.config == start
    assert result.candidate.heading.omega_n > 1.5  # the search did move, on training
    assert result.candidate_held_out > result.held_out_before == result.held_out_after == pytest.approx(1.0)


@pytest.mark.slow
def test_a_tiny_tuning_improves_the_held_out_cost(tmp_path, capsys):
    """From sluggish gains (slow heading loop, long lookahead), six evaluations over two
    training runs must lower the held-out cost by at least 10 %, and the file written must
    load as a trial config carrying the tuned gains (the README's ``--out`` example)."""
    start = tmp_path / "start.toml"
    start.write_text("[mujoco.controller.heading]\nomega_n = 0.6\nrate_limit_deg_s = 10.0\n"
                     "reference_omega = 0.5\n[mujoco.controller.los]\nlookahead = 15.0\n")
    out = tmp_path / "tuned.toml"
    spec = importlib.util.spec_from_file_location("tune_controller", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--start", str(start), "--train", "2", "--held-out", "2", "--evals", "6",
                        "--length", "40", "--rows", "2", "--max-time", "150", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    held = [float(v) for v in re.search(r"held-out cost: (\S+) -> (\S+)", printed).groups()]
    assert held[1] < 0.9 * held[0]
    assert "held-out cost improved" in printed
    tuned = load_toml(TrialConfig, out).mujoco.controller
    # Gains are rounded and a fall-back returns the start itself, so "changed" now means "tuned".
    assert tuned.guidance == "los" and tuned != load_toml(TrialConfig, start).mujoco.controller


def test_the_gains_file_is_a_trial_config_that_trials_and_the_tuner_accept(tmp_path):
    """The README's ``tune_controller.py --out gains.toml`` file: ``asvsim trial --config`` takes
    it as it is (it used to hold the gains at the top level, which trials refuse), with these
    gains and every other setting at its default; ``--start`` reads the gains back."""
    from asvsim.cli import build_parser, resolve_config

    gains = ControllerConfig(guidance="pursuit", heading=HeadingGains(omega_n=1.7))
    path = tmp_path / "gains.toml"
    path.write_text(trial_gains_toml(gains, "# a header\n"))
    cfg = resolve_config(build_parser().parse_args(["trial", "--config", str(path)]))
    # The trial holds the controllers' model resolved for its boat (asvsim.platforms.controller_model).
    resolved = dataclasses.replace(gains, model=shipped_model("asv"))
    assert cfg.mujoco.controller == resolved and cfg == TrialConfig(mujoco=cfg.mujoco)
    readme = (SCRIPT.parents[1] / "README.md").read_text()
    assert re.search(r"tune_controller\.py --guidance los --evals 20\s+--out gains\.toml", readme)
    assert "asvsim trial --config gains.toml" in readme
