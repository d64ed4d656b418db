"""Tuning: the cost, the scenario draws, and a tiny tuning end to end through the script."""

import importlib.util
import re
from pathlib import Path

import pytest

from asvsim.config import ConfigError, load_toml
from asvsim.control_config import ControllerConfig, HeadingGains
from asvsim.tuning import TuningCost, draw_scenarios, get_gain, with_gains

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "tune_controller.py"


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


@pytest.mark.slow
def test_a_tiny_tuning_improves_the_held_out_cost(tmp_path, capsys):
    """From sluggish gains (slow heading loop, long lookahead), six evaluations over two
    training runs must lower the cost on two held-out runs, and the file written must
    load as the gains of a trial."""
    start = tmp_path / "start.toml"
    start.write_text("[heading]\nomega_n = 0.6\nrate_limit_deg_s = 10.0\nreference_omega = 0.5\n"
                     "[los]\nlookahead = 15.0\n")
    out = tmp_path / "tuned.toml"
    spec = importlib.util.spec_from_file_location("tune_controller", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--start", str(start), "--train", "2", "--held-out", "2", "--evals", "6",
                        "--length", "40", "--rows", "2", "--max-time", "150", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    train = [float(v) for v in re.search(r"training cost: (\S+) -> (\S+)", printed).groups()]
    held = [float(v) for v in re.search(r"held-out cost: (\S+) -> (\S+)", printed).groups()]
    assert train[1] <= train[0]
    assert held[1] < held[0]
    tuned = load_toml(ControllerConfig, out)
    assert tuned != load_toml(ControllerConfig, start)
    assert tuned.guidance == "los"
