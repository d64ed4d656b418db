"""Issue 14, item 4: every user-facing failure of ``asvsim`` is one line on stderr with exit
status 2 (bad input), 1 (run failure) or 130 (interrupted), nothing half-written, and no
traceback unless --verbose. (Ctrl-C and SIGTERM in a sweep: tests/experiments/test_sweep_faults.py.)"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.experiments.faults import interruptible

from asvsim.cli import failure, main
from asvsim.errors import ConfigError


def _run(argv, capsys):
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


def _trial(tmp_path, *argv):
    return ["trial", "--platform", "kinematic", "--samples", "5", "--quiet", "--no-figures", *argv]


def _one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def files(tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    text_npz = tmp_path / "text.npz"
    text_npz.write_text("depth,x,y\n1,2,3\n")
    bad_shape = tmp_path / "shape.npz"
    np.savez(bad_shape, x=np.arange(4.0), y=np.arange(3.0), depth=np.ones((4, 4)))
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder\n")
    return {"binary": binary, "text_npz": text_npz, "bad_shape": bad_shape, "file": a_file}


@pytest.mark.parametrize("case, expected", [
    ("binary", "not a text file"),
    ("directory", "is a directory, not a TOML config file"),
    ("text_npz", "not a readable .npz file (not a zip archive"),
    ("bad_shape", "depth must have shape"),
    ("out_file", "is a file, not a directory"),
    ("out_under_file", "cannot create the output directory"),
])
def test_bad_input_is_one_line_exit_2_naming_the_file_once(tmp_path, capsys, files, case, expected):
    out = tmp_path / "run"
    named, argv = {
        "binary": (files["binary"], ["--config", str(files["binary"]), "--out", str(out)]),
        "directory": (tmp_path, ["--config", str(tmp_path), "--out", str(out)]),
        "text_npz": (files["text_npz"], ["--world", str(files["text_npz"]), "--out", str(out)]),
        "bad_shape": (files["bad_shape"], ["--world", str(files["bad_shape"]), "--out", str(out)]),
        "out_file": (files["file"], ["--out", str(files["file"])]),
        "out_under_file": (files["file"] / "run", ["--out", str(files["file"] / "run")]),
    }[case]
    code, err = _run(_trial(tmp_path, *argv), capsys)
    line = _one_line(err)
    assert code == 2 and line.startswith("asvsim trial: error: ") and expected in line
    assert "pickled" not in line
    assert line.count(Path(named).name) == 1  # the file is named once, not repeated
    assert not out.exists() and not list(tmp_path.glob(".run.partial-*"))
    assert files["file"].read_text() == "not a folder\n"


def test_verbose_adds_the_traceback(tmp_path, capsys):
    code, err = _run(["--verbose", *_trial(tmp_path, "--config", str(tmp_path))], capsys)
    assert code == 2 and "Traceback" in err
    assert err.strip().splitlines()[-1].startswith("asvsim trial: error: ")


@pytest.mark.parametrize("exc, status, start", [
    (ConfigError("planning.n_waypoints: bad"), 2, "asvsim trial: error: planning.n_waypoints"),
    (KeyboardInterrupt(), 130, "asvsim trial: interrupted"),
    (OSError(28, "No space left on device"), 1, "asvsim trial: error: [Errno 28]"),
    (RuntimeError("a bug\nsecond line"), 1, "asvsim trial: internal error: RuntimeError: a bug "),
])
def test_every_failure_maps_to_one_line_and_its_status(exc, status, start):
    code, line = failure("trial", exc)
    assert code == status and line.startswith(start) and "\n" not in line
    assert failure("trial", SystemExit(3))[0] is None  # argparse's exits pass through


@pytest.mark.slow
def test_ctrl_c_in_a_trial_exits_130_in_one_line_and_leaves_nothing(tmp_path):
    """A real ``asvsim trial`` on the boat, interrupted once its partial folder exists."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "asvsim.cli", "trial", "--duration", "600",
                             "--quiet", "--no-figures", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "OPENBLAS_NUM_THREADS": "1"}, preexec_fn=interruptible)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".run.partial-*")):
            assert proc.poll() is None and time.monotonic() < deadline, "the trial did not start"
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
        err = proc.stderr.read()
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()
    assert err.splitlines() == [f"asvsim trial: interrupted; nothing was written to {out}"]
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into any folder")
def test_an_unwritable_out_is_one_line_exit_2(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code, err = _run(_trial(tmp_path, "--out", str(locked / "run")), capsys)
    finally:
        locked.chmod(0o700)
    assert code == 2 and "cannot create the output directory" in _one_line(err)
    assert not list(locked.iterdir())


def test_a_bad_config_value_is_refused_even_where_a_flag_overrides_it(tmp_path, capsys):
    config = tmp_path / "g.toml"
    config.write_text('samples = "many"\n')
    out = tmp_path / "run"
    argv = _trial(tmp_path, "--config", str(config), "--samples", "50", "--out", str(out))
    code, err = _run(argv, capsys)
    assert code == 2 and not out.exists()
    assert _one_line(err) == f"asvsim trial: error: {config}: samples: expected an integer, got 'many'"


@pytest.mark.parametrize("setting, argv, start", [
    ("capacity", ["--capacity", "1000000000"], "capacity = 1000000000: the SOGP of 1000000000 basis vectors"),
    ("grid", ["--config", "{config}"], "planning.grid_shape = [2000, 2000]: the plan's dynamic programme"),
])
def test_a_setting_whose_memory_cannot_fit_is_one_line_exit_2_naming_it(tmp_path, capsys, setting, argv,
                                                                       start):
    config = tmp_path / "g.toml"
    config.write_text("[planning]\ngrid_shape = [2000, 2000]\n")
    out = tmp_path / "run"
    argv = [a.format(config=config) for a in argv]
    code, err = _run(_trial(tmp_path, *argv, "--out", str(out)), capsys)
    assert code == 2 and not out.exists()
    assert _one_line(err).startswith(f"asvsim trial: error: {start}")
    assert "GiB of memory here" in err


@pytest.mark.parametrize("argv, named", [
    (["trial", "--planner", "greedy"], "argument --planner: invalid choice: 'greedy'"),
    (["trial", "--samples", "many"], "argument --samples"),
    (["sweep", "--seeds"], "argument --seeds"),
    (["no-such-command"], "argument COMMAND: invalid choice"),
])
def test_argument_errors_are_one_line_naming_the_argument(argv, named, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert len(err.strip().splitlines()) == 1 and named in err and "--help" in err, err
