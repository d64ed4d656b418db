"""Configs built in Python are checked like TOML, at every depth, with the full dotted key.

The cases are found by walking the dataclass tree below TrialConfig and SweepConfig, so a
new config class (or field) is covered without touching this file.
"""

from __future__ import annotations

import dataclasses
import math
import typing

import pytest

import asvsim
from asvsim.core.config import check_values, dotted_key, from_mapping, load_toml
from asvsim.experiments.config import SweepConfig
from asvsim.mission.config import GPConfig, TrialConfig

ROOTS = (TrialConfig, SweepConfig)


def reachable(root: type) -> dict[type, str]:
    """{config class: its dotted prefix below root} for every dataclass field type reachable from root."""
    found: dict[type, str] = {}

    def walk(cls: type, prefix: str) -> None:
        found.setdefault(cls, prefix)
        for name, hint in typing.get_type_hints(cls).items():
            for arg in (hint, *typing.get_args(hint)):
                if dataclasses.is_dataclass(arg) and arg not in found:
                    walk(arg, f"{prefix}{name}.")

    walk(root, "")
    return found


CLASSES = {cls: prefix for root in ROOTS for cls, prefix in reachable(root).items()}


def numeric_fields(cls: type) -> list[tuple[str, typing.Any]]:
    """(name, annotation) of the fields holding a number or a tuple of numbers."""
    out = []
    for name, hint in typing.get_type_hints(cls).items():
        text = repr(hint)
        if any(t in text for t in ("float", "int")) or hint in (float, int):
            out.append((name, hint))
    return out


def bad_value(cls: type, name: str, value: float):
    """A replacement for field ``name`` that puts ``value`` where its (first) number sits."""
    default = getattr(cls(), name)
    if isinstance(default, tuple):
        if default and isinstance(default[0], tuple):
            return ((value,) + tuple(default[0][1:]),) + tuple(default[1:])
        if default:
            return (value,) + tuple(default[1:])
        return (value,)
    return value


NAN_CASES = [(cls, name) for cls in CLASSES for name, _ in numeric_fields(cls)]
RANGE_CASES = []
for _cls in CLASSES:
    for _f in dataclasses.fields(_cls):
        _spec = _f.metadata.get("bounds") or {}
        for _op, _delta in (("gt", 0.0), ("ge", -1.0), ("lt", 0.0), ("le", 1.0)):
            if _spec.get(_op) is not None:
                RANGE_CASES.append((_cls, _f.name, _op, _spec[_op] + _delta))


def test_the_walk_reaches_the_deep_classes():
    names = {cls.__name__ for cls in CLASSES}
    assert {"GPConfig", "SounderConfig", "EkfConfig", "VesselConfig", "WindConfig",
            "HeadingGains", "NmpcGains", "SweepConfig"} <= names
    assert len(NAN_CASES) > 100 and len(RANGE_CASES) > 60


@pytest.mark.parametrize("cls,name", NAN_CASES, ids=lambda v: getattr(v, "__name__", v))
def test_nan_built_in_python_names_the_full_dotted_key(cls, name):
    value = bad_value(cls, name, math.nan)
    with pytest.raises(asvsim.ConfigError) as err:
        dataclasses.replace(cls(), **{name: value})
    assert str(err.value).startswith(CLASSES[cls] + name), str(err.value)


@pytest.mark.parametrize("cls,name,op,value", RANGE_CASES, ids=lambda v: getattr(v, "__name__", str(v)))
def test_out_of_range_built_in_python_names_the_full_dotted_key(cls, name, op, value):
    default = getattr(cls(), name)
    if isinstance(default, int) and not isinstance(default, bool) and not float(value).is_integer():
        value = math.floor(value) if op in ("gt", "ge") else math.ceil(value)
    if isinstance(default, int) and not isinstance(default, bool):
        value = int(value)
    with pytest.raises(asvsim.ConfigError) as err:
        dataclasses.replace(cls(), **{name: bad_value(cls, name, value)})
    assert str(err.value).startswith(CLASSES[cls] + name), str(err.value)


def test_issue_examples_are_refused_in_python():
    from asvsim.navigation.config import EkfConfig
    from asvsim.sensors.config import SounderConfig

    with pytest.raises(asvsim.ConfigError, match=r"^gp\.signal_var: -1 must be > 0"):
        TrialConfig(gp=GPConfig(signal_var=-1))
    with pytest.raises(asvsim.ConfigError, match=r"^mujoco\.loop\.ekf\.noise_inflation"):
        EkfConfig(noise_inflation=0.1)
    with pytest.raises(asvsim.ConfigError, match=r"^mujoco\.loop\.sensors\.sounder\.rate_hz"):
        SounderConfig(rate_hz=-1)


def test_the_same_value_from_toml_names_the_same_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[mujoco.loop.sensors.sounder]\nrate_hz = -1\n")
    with pytest.raises(asvsim.ConfigError, match=r"bad\.toml: mujoco\.loop\.sensors\.sounder\.rate_hz: -1(\.0)? must be > 0"):
        load_toml(TrialConfig, path)


def test_a_table_of_the_wrong_type_is_an_error_not_stored():
    with pytest.raises(asvsim.ConfigError, match=r"^gp: expected a GPConfig, got dict"):
        TrialConfig(gp={"signal_var": 1.0})


def test_dotted_key_is_derived_from_the_tree():
    from asvsim.control.config import HeadingGains

    assert dotted_key(GPConfig, "signal_var") == "gp.signal_var"
    assert dotted_key(HeadingGains, "omega_n") == "mujoco.controller.heading.omega_n"
    assert dotted_key(TrialConfig, "seed") == "seed"


@pytest.mark.parametrize("data,key,top", [
    ({"mujoco": {"controller": {"speed": 1.0}}}, "mujoco.controller.speed", "speed_mps"),
    ({"mujoco": {"loop": {"sensors": {"sounder": {"rate_hz": 2.0}}}}},
     "mujoco.loop.sensors.sounder.rate_hz", "ping_hz"),
    ({"mujoco": {"loop": {"vessel": {"initial_xy": [5.0, 5.0]}}}}, "mujoco.loop.vessel.initial_xy", "start_xy"),
])
def test_nested_keys_the_trial_overwrites_are_refused_naming_the_top_level_key(data, key, top):
    with pytest.raises(asvsim.ConfigError, match=rf"^{key}: .* top-level key {top} sets it"):
        from_mapping(TrialConfig, data)


def test_nested_keys_equal_to_the_top_level_value_are_accepted():
    cfg = from_mapping(TrialConfig, {"speed_mps": 1.0, "ping_hz": 2.0, "mujoco": {
        "controller": {"speed": 1.0}, "loop": {"sensors": {"sounder": {"rate_hz": 2.0}}}}})
    assert cfg.mujoco.controller.speed == cfg.speed_mps == 1.0
    assert cfg.mujoco.loop.sensors.sounder.rate_hz == cfg.ping_hz == 2.0


def test_the_budget_means_the_same_in_python_toml_and_the_command_line(tmp_path):
    from asvsim.cli import build_parser, resolve_config

    assert TrialConfig(samples=500).duration_s == 0.0  # samples alone: no time limit
    assert TrialConfig().duration_s == 1200.0  # neither: the paper's 1200 s
    assert TrialConfig(samples=500, duration_s=60.0).duration_s == 60.0
    path = tmp_path / "t.toml"
    path.write_text("samples = 500\n")
    assert load_toml(TrialConfig, path) == TrialConfig(samples=500)
    args = build_parser().parse_args(["trial", "--samples", "500"])
    assert resolve_config(args) == TrialConfig(samples=500)
    args = build_parser().parse_args(["trial", "--config", str(path), "--duration", "30"])
    assert resolve_config(args) == TrialConfig(samples=500, duration_s=30.0)


@pytest.mark.parametrize("text, overrides, message", [
    ('samples = "many"\n', {"samples": 50}, "samples: expected an integer, got 'many'"),
    ('rho0 = "x"\n', {"rho0": 0.5}, "rho0: expected a number, got 'x'"),
    ("world = 5\n", {"world": "lake"}, "world: expected a string, got 5"),
    ('planner = "greedy"\n', {"planner": "random"}, "planner: 'greedy' is not one of"),
    ("[gp]\nnoise_var = -1.0\n", {"samples": 5}, "gp.noise_var: -1.0 must be"),
])
def test_a_bad_value_in_the_file_is_refused_even_where_an_override_replaces_it(
        tmp_path, text, overrides, message):
    path = tmp_path / "t.toml"
    path.write_text(text)
    with pytest.raises(asvsim.ConfigError, match=f"^{path}: ") as info:
        load_toml(TrialConfig, path, overrides)
    assert message in str(info.value)


def test_the_file_alone_may_rely_on_overrides_for_rules_across_keys(tmp_path):
    # duration_s = 0 needs a sample count; the command line's --samples gives it.
    path = tmp_path / "t.toml"
    path.write_text("duration_s = 0.0\n")
    assert load_toml(TrialConfig, path, {"samples": 7}) == TrialConfig(samples=7, duration_s=0.0)
    with pytest.raises(asvsim.ConfigError, match="give a sample count"):
        load_toml(TrialConfig, path)


def test_check_values_checks_keys_and_values_but_not_rules_across_keys():
    check_values(TrialConfig, {"duration_s": 0.0})  # valid once samples is given
    with pytest.raises(asvsim.ConfigError, match="^unknown key trial.sampels "):
        check_values(TrialConfig, {"sampels": 3}, prefix="trial")
    with pytest.raises(asvsim.ConfigError, match=r"^trial\.gp: expected a table, got int"):
        check_values(TrialConfig, {"gp": 3}, prefix="trial")
    with pytest.raises(asvsim.ConfigError, match="^trial: expected a table, got list"):
        check_values(TrialConfig, [], prefix="trial")
