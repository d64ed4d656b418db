"""`asvsim sweep` / `asvsim plot` command lines: bad input fails clearly before any trial starts."""

import argparse
import gc
import re
import sys

import pytest

from asvsim.experiments.commands import main, parse_seeds


def _no_trials_started(out):
    return not out.exists() or not any(p.is_dir() for p in out.iterdir())


def test_parse_seeds_ranges_and_lists():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3,1,7-8") == [3, 1, 7, 8]
    with pytest.raises(argparse.ArgumentTypeError, match="--seeds: 'x'"):
        parse_seeds("1,x")


@pytest.mark.parametrize("toml, key", [
    ('planers = ["random"]\n', "unknown key planers"),
    ("seeds = []\n", "seeds: empty list"),
    ('[trial]\ncapacty = 10\n', r"unknown key trial\.capacty"),
    ('[trial]\nseed = 3\n', r"trial\.seed: set by the sweep"),
    ('planners = ["greedy"]\n', r"planners: 'greedy'"),
    ('[trial.gp]\nnoise_var = -1.0\n', r"trial\.gp\.noise_var"),
    ('worlds = ["lake", "lake:x"]\n', r"worlds: world 'lake:x': the seed after 'lake:'"),
    ('worlds = ["lak"]\n', r"worlds: unknown world 'lak'"),
    ('worlds = ["no/such/survey.npz"]\n', r"worlds: no/such/survey\.npz: .*not found"),
])
def test_bad_sweep_config_is_an_error_naming_the_key(tmp_path, capsys, toml, key):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(toml)
    out = tmp_path / "out"
    assert main(["sweep", "--config", str(cfg), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"asvsim sweep: error: {cfg}: "), err  # every error names the file
    assert re.search(key, err), err
    assert _no_trials_started(out) and not (out / "results.csv").exists()


@pytest.mark.parametrize("toml, flags, message", [
    # The file's own value is wrong, whatever the flag puts in its place.
    ('[trial]\nsamples = "many"\n', ["--samples", "5"], "{cfg}: trial.samples: expected an integer"),
    # The file is right; the flag's value is not: the message says the flags took part.
    ('[trial]\nsamples = 5\n', ["--samples", "-5"],
     "{cfg} (with the command-line flags): trial.samples: -5 must be >= 1"),
    ('planners = ["random"]\n', ["--world", "lake:x"],
     "{cfg} (with the command-line flags): worlds: world 'lake:x'"),
])
def test_sweep_file_errors_with_flags_name_the_file_and_the_flags(tmp_path, capsys, toml, flags, message):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(toml)
    out = tmp_path / "out"
    assert main(["sweep", "--config", str(cfg), "--out", str(out), "--no-progress", *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("asvsim sweep: error: " + message.format(cfg=cfg)), err
    assert len(err.strip().splitlines()) == 1 and _no_trials_started(out)


def test_resumed_sweep_errors_name_its_sweep_toml(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.toml").write_text('[trial]\nsamples = -3\n')
    assert main(["sweep", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"asvsim sweep: error: {out / 'sweep.toml'}: trial.samples: -3 must be >= 1"), err


def test_bad_flags_are_errors(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", "--rho0", "1.5", "--out", str(out)]) == 2
    assert "rho0" in capsys.readouterr().err
    assert main(["sweep", "--workers", "0", "--out", str(out)]) == 2
    assert "--workers" in capsys.readouterr().err
    assert _no_trials_started(out)


def test_unreachable_scheduler_fails_before_any_trial(tmp_path, capsys):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    code = main(["sweep", "--planner", "random", "--seeds", "0", "--samples", "5",
                 "--platform", "kinematic", "--scheduler", "tcp://127.0.0.1:9",
                 "--connect-timeout", "1", "--out", str(out)])
    assert code == 2
    assert "cannot reach the dask scheduler at 'tcp://127.0.0.1:9'" in capsys.readouterr().err
    assert _no_trials_started(out) and not (out / "results.csv").exists()


def test_plot_of_a_non_sweep_directory_is_an_error(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "no results.csv" in capsys.readouterr().err


def test_real_sweep_runs_resumes_and_plots(tmp_path, capsys):
    """End to end through the command line with the real trials (kinematic, short)."""
    out = tmp_path / "sweep"
    args = ["sweep", "--planner", "informative,random", "--platform", "kinematic",
            "--seeds", "0", "--samples", "40", "--duration", "0", "--workers", "1",
            "--out", str(out), "--no-progress"]
    assert main(args) == 0
    assert "2 ran, 0 already finished, 0 failed" in capsys.readouterr().out
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",done,40," in r for r in rows[1:])
    assert main(["sweep", "--out", str(out), "--no-progress"]) == 0  # resumes sweep.toml
    assert "0 ran, 2 already finished" in capsys.readouterr().out
    tid = "lake__informative__kinematic__rho0.6__seed0"
    assert main(["plot", str(out), "--maps", tid]) == 0
    printed = capsys.readouterr().out.split()
    assert [p.rsplit("/", 1)[-1] for p in printed] == ["curves_lake_kinematic_rho0.6.png",
                                                       f"map_{tid}.png"]


def test_a_sweep_with_a_trial_that_cannot_plan_is_refused_before_any_folder(tmp_path, capsys):
    """Issue 14: 10 x 10 m of water in a 100 x 100 m box; informative cannot place its 10
    waypoints. The sweep names the trial and the setting, in one line, and writes nothing."""
    import numpy as np

    depth = np.full((101, 101), np.nan)
    depth[45:56, 45:56] = 5.0
    world = tmp_path / "pond.npz"
    np.savez(world, x=np.arange(101.0), y=np.arange(101.0), depth=depth)
    out = tmp_path / "out"
    code = main(["sweep", "--world", str(world), "--planner", "random,informative", "--seeds", "0-1",
                 "--platform", "kinematic", "--samples", "5", "--duration", "0", "--out", str(out),
                 "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert re.match(r"asvsim sweep: error: trial pond-\w+__informative__kinematic__rho0\.6__seed0: "
                    r"planning\.n_waypoints = 10 exceeds the \d cells", err[0])
    assert not out.exists()


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0", "soon"])
def test_a_connect_timeout_that_is_not_positive_and_finite_is_refused_at_parse_time(capsys, value):
    with pytest.raises(SystemExit) as info:
        main(["sweep", "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", value])
    assert info.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last == (f"asvsim sweep: error: argument --connect-timeout: {value!r} is not a finite "
                    "number of seconds > 0")


@pytest.mark.parametrize("address, reason", [
    ("notaurl", "missing port number"),
    ("foo://x:1", "unknown address scheme 'foo'"),
    ("tcp://h:abc", "invalid literal for int()"),
])
def test_a_malformed_scheduler_address_is_refused_and_leaves_nothing_behind(monkeypatch, address, reason):
    pytest.importorskip("distributed")
    from asvsim.errors import ExecutorError
    from asvsim.experiments.executors import make_executor

    unraisable = []  # a half-made dask Client prints a traceback when collected
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    with pytest.raises(ExecutorError, match=rf"^--scheduler: '{re.escape(address)}' is not a scheduler "
                                            rf"address like tcp://host:port \(.*{re.escape(reason)}"):
        make_executor(scheduler=address, timeout_s=2.0)
    gc.collect()
    assert unraisable == []


def test_a_connect_timeout_given_in_python_is_checked_too():
    from asvsim.errors import ExecutorError
    from asvsim.experiments.executors import make_executor

    with pytest.raises(ExecutorError, match=r"^--connect-timeout: nan is not a finite number"):
        make_executor(scheduler="tcp://127.0.0.1:9", timeout_s=float("nan"))
