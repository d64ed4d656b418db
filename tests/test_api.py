"""The public Python API: lazy, complete, and three lines run a trial."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import asvsim


def _python(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                          text=True).stdout.strip()


def test_import_asvsim_imports_no_layer_until_asked():
    loaded = json.loads(_python(
        "import sys, json, asvsim; print(json.dumps(sorted(m for m in sys.modules "
        "if m.startswith(('asvsim.', 'numpy', 'mujoco', 'learning', 'planning')))))"))
    assert loaded == ["asvsim._version", "asvsim.errors"]
    after = json.loads(_python(
        "import sys, json, asvsim; asvsim.TrialConfig; print(json.dumps(sorted(sys.modules)))"))
    assert "asvsim.mission.config" in after and "asvsim.mission.loop" not in after
    heavy = {"numpy", "mujoco", "scipy", "filterpy", "casadi", "pyproj", "matplotlib", "gymnasium"}
    assert not heavy & {m.split(".")[0] for m in after}  # a config is built without the simulator


def test_every_public_name_resolves_and_dir_lists_it():
    from asvsim.experiments.config import SweepConfig
    from asvsim.mission.config import TrialConfig, load_config
    from asvsim.mission.run import run_trial
    from asvsim.world.catalogue import load_world

    assert asvsim.TrialConfig is TrialConfig and asvsim.run_trial is run_trial
    assert asvsim.load_config is load_config and asvsim.load_world is load_world
    assert asvsim.SweepConfig is SweepConfig
    assert set(asvsim.__all__) <= set(dir(asvsim))
    for name in asvsim.__all__:
        assert getattr(asvsim, name) is not None
    assert issubclass(asvsim.ConfigError, (asvsim.AsvsimError, ValueError))
    with pytest.raises(AttributeError, match="no attribute 'TrialConfg'"):
        asvsim.TrialConfg  # noqa: B018


def test_version_is_one_figure_everywhere():
    from importlib.metadata import version

    assert asvsim.__version__ == version("asvsim")
    out = subprocess.run([sys.executable, "-m", "asvsim.cli", "--version"], capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == f"asvsim {asvsim.__version__}"


def test_three_lines_run_a_trial(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = asvsim.TrialConfig(platform="kinematic", samples=500)
    summary = asvsim.run_trial(cfg, "runs/x")
    assert summary["samples"] == 500
    assert (tmp_path / "runs" / "x" / "summary.json").is_file()
    loaded = asvsim.load_config(tmp_path / "runs" / "x" / "config.toml")
    assert loaded == cfg and loaded.duration_s == 0.0
