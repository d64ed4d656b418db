"""The ``asvsim`` command: ``trial`` options, config files, exit codes and messages."""

import json
import subprocess
import sys

import pytest

from asvsim.cli import build_parser, default_out_dir, main, resolve_config
from asvsim.core.config import load_toml
from asvsim.mission.config import TrialConfig


def _args(*argv):
    return build_parser().parse_args(["trial", *argv])


def test_defaults_are_the_papers_lake_trial_on_the_boat():
    cfg = resolve_config(_args())
    assert cfg == TrialConfig()
    assert (cfg.world, cfg.planner, cfg.platform, cfg.duration_s) == ("lake", "informative", "mujoco", 1200.0)
    assert (cfg.capacity, cfg.rho0, cfg.speed_mps, cfg.ping_hz) == (100, 0.6, 1.5, 1.0)


def test_flags_override_the_config_file(tmp_path):
    conf = tmp_path / "c.toml"
    conf.write_text('planner = "random"\nseed = 3\nrho0 = 0.4\n[planning]\nn_waypoints = 6\n')
    cfg = resolve_config(_args("--config", str(conf), "--seed", "9", "--capacity", "50"))
    assert (cfg.planner, cfg.seed, cfg.rho0, cfg.capacity, cfg.planning.n_waypoints) == ("random", 9, 0.4, 50, 6)
    # --samples alone lifts the time limit; with --duration both apply.
    assert resolve_config(_args("--samples", "10")).duration_s == 0.0
    assert resolve_config(_args("--samples", "10", "--duration", "30")).duration_s == 30.0


def test_trial_command_writes_a_run(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["trial", "--platform", "kinematic", "--planner", "lawnmower-low", "--samples", "60",
                 "--seed", "2", "--out", str(out), "--no-figures", "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "lawnmower-low" in printed and "final MSE" in printed and str(out) in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["samples"] == 60 and summary["seed"] == 2
    assert not (out / "figures").exists()
    assert load_toml(TrialConfig, out / "config.toml") == resolve_config(
        _args("--platform", "kinematic", "--planner", "lawnmower-low", "--samples", "60", "--seed", "2"))


@pytest.mark.parametrize("argv, message", [
    (["--world", "atlantis"], "unknown world"),
    (["--world", "lake:x"], "seed"),
    (["--rho0", "1.5"], "rho0"),
    (["--capacity", "1"], "capacity"),
    (["--samples", "0"], "samples"),
    (["--duration", "-5"], "duration_s"),
])
def test_bad_input_exits_2_with_a_message(tmp_path, capsys, argv, message):
    out = tmp_path / "never"
    code = main(["trial", "--platform", "kinematic", "--out", str(out), "--quiet", *argv])
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "error" in err
    assert not out.exists()


def test_config_typo_names_file_and_key(tmp_path, capsys):
    conf = tmp_path / "typo.toml"
    conf.write_text("[planning]\nn_waypoint = 4\n")
    assert main(["trial", "--config", str(conf), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "typo.toml" in err and "planning.n_waypoint" in err


def test_argparse_rejects_unknown_planner_choice(capsys):
    with pytest.raises(SystemExit) as info:
        main(["trial", "--planner", "greedy"])
    assert info.value.code == 2
    assert "greedy" in capsys.readouterr().err


def test_default_out_dir_is_timestamped_and_fresh(tmp_path):
    first = default_out_dir(tmp_path)
    first.mkdir()
    second = default_out_dir(tmp_path)
    assert second != first and second.name.startswith(first.name[:8])


def test_console_script_help_lists_the_subcommands():
    res = subprocess.run([sys.executable, "-m", "asvsim.cli", "--help"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0
    assert "trial" in res.stdout
