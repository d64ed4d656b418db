"""The layering of DESIGN.md holds: import-linter's contracts in pyproject.toml, with no ignored imports.

The second test runs the very same contracts on a small fixture copy of the package tree
(every layer an empty subpackage, names prefixed) with one upward import, and asserts that
the checker fails there, so a contract that can never break is caught too.
"""

from __future__ import annotations

import logging
import re
import tomllib
from pathlib import Path

import pytest

importlinter_cli = pytest.importorskip("importlinter.cli")

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"


def contracts_config() -> dict:
    return tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]


def lint(config_path: Path) -> int:
    # import-linter's CLI configures logging with dictConfig, whose default disables every logger
    # that already exists (ours too) for the rest of the process: later tests would see no log
    # records. Put each logger's state back.
    loggers = [lg for lg in logging.root.manager.loggerDict.values() if isinstance(lg, logging.Logger)]
    disabled = [lg.disabled for lg in loggers]
    try:
        return importlinter_cli.lint_imports(config_filename=str(config_path), no_cache=True)
    finally:
        for lg, was in zip(loggers, disabled):
            lg.disabled = was


def test_the_package_keeps_its_layers(capsys):
    config = contracts_config()
    assert all("ignore_imports" not in c for c in config["contracts"]), "no ignored imports allowed"
    assert lint(PYPROJECT) == 0, capsys.readouterr().out


def _rename(text: str, suffix: str) -> str:
    return re.sub(r"\b(asvsim|learning|planning)\b", rf"\1{suffix}", text)


def test_the_same_contracts_fail_on_an_upward_import(tmp_path, monkeypatch, capsys):
    suffix = "_layerfixture"
    config_text = _rename(PYPROJECT.read_text().split("[tool.importlinter]", 1)[1], suffix)
    (tmp_path / "fixture.toml").write_text("[tool.importlinter]" + config_text)
    config = tomllib.loads((tmp_path / "fixture.toml").read_text())["tool"]["importlinter"]
    modules = set(config["root_packages"])
    for contract in config["contracts"]:
        for layer in contract.get("layers", []):
            modules |= {m.strip() for m in layer.split("|")}
        modules |= set(contract.get("source_modules", [])) | set(contract.get("forbidden_modules", []))
    for module in sorted(modules):
        folder = tmp_path.joinpath(*module.split("."))
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(tmp_path))

    assert lint(tmp_path / "fixture.toml") == 0, capsys.readouterr().out  # empty layers: all kept
    capsys.readouterr()
    core = f"asvsim{suffix}.core"
    (tmp_path / f"asvsim{suffix}" / "core" / "__init__.py").write_text(
        f"import asvsim{suffix}.mission  # climbs four layers\n")
    assert lint(tmp_path / "fixture.toml") == 1
    report = capsys.readouterr().out
    assert "BROKEN" in report and f"{core} -> asvsim{suffix}.mission" in report
