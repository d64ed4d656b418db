"""Frozen-dataclass configuration loaded from TOML, with errors that name the key.

Every configurable part of asvsim declares a frozen dataclass whose fields carry
documented defaults. :func:`from_mapping` builds one from a (possibly nested)
mapping, as read from TOML, and rejects unknown keys, wrong types and
out-of-range values with a :class:`ConfigError` naming the dotted key.

Config classes are declared with :func:`config_class` (a frozen dataclass that checks
itself when built, also in Python), and range checks next to the field::

    @config_class
    class ThrusterConfig:
        time_constant_s: float = field(default=0.1, metadata=bounds(gt=0))

Error messages name the full dotted key from the root config class
(``mujoco.loop.sensors.sounder.rate_hz``), found by walking the config tree
(:func:`dotted_key`), so a class never hard-codes where it sits.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar
from asvsim.errors import ConfigError

T = TypeVar("T")


def bounds(*, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None,
           choices: tuple | None = None) -> dict:
    """Field metadata declaring the allowed range (or set) of a config value."""
    return {"bounds": {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices}}


def _check_bounds(key: str, value: Any, spec: Mapping[str, Any]) -> None:
    choices = spec.get("choices")
    if choices is not None and value not in choices:
        raise ConfigError(f"{key}: {value!r} is not one of {list(choices)}")
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            continue
        if isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f"{key}: {v!r} is not finite")
        for name, ok in (("gt", lambda a, b: a > b), ("ge", lambda a, b: a >= b),
                         ("lt", lambda a, b: a < b), ("le", lambda a, b: a <= b)):
            limit = spec.get(name)
            if limit is not None and not ok(v, limit):
                op = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}[name]
                raise ConfigError(f"{key}: {v!r} must be {op} {limit}")


#: Config classes whose instances are whole configuration files (TrialConfig, SweepConfig, ...):
#: the dotted key of any field is its path from one of these (:func:`dotted_key`).
_ROOTS: list[type] = []


def config_class(cls: type[T] | None = None, /, *, root: bool = False):
    """Decorator: ``cls`` becomes a frozen dataclass that checks itself like TOML when built in Python.

    Every instance, however it is made (``Cls(...)``, ``dataclasses.replace``, :func:`from_mapping`),
    runs :func:`check_bounds` (types, finiteness, declared :func:`bounds`) and then the class's
    own ``__post_init__`` (cross-field rules), so a NaN or an out-of-range value given in code
    is a ConfigError naming its full dotted key, as it would be in a TOML file. ``root=True``
    marks a class whose instances are whole configuration files: keys are named from it.
    """
    def wrap(klass: type[T]) -> type[T]:
        own = klass.__dict__.get("__post_init__")

        def __post_init__(self) -> None:
            check_bounds(self)
            if own is not None:
                own(self)

        klass.__post_init__ = __post_init__
        klass = dataclasses.dataclass(frozen=True)(klass)
        if root:
            _ROOTS.append(klass)
            _config_paths.cache_clear()
        return klass

    return wrap if cls is None else wrap(cls)


@functools.lru_cache(maxsize=None)
def _config_paths(cls: type) -> tuple[str, ...]:
    """Every dotted path (``"mujoco.loop.vessel"``) at which ``cls`` sits below a root config class."""
    found: list[str] = []

    def walk(node: type, path: str, seen: tuple[type, ...]) -> None:
        if node is cls:
            found.append(path)
        for name, annotation in _type_hints(node).items():
            for child in _dataclass_types(annotation):
                if child not in seen:
                    walk(child, f"{path}{name}.", seen + (child,))

    for root in _ROOTS:  # in registration order: the first root that holds cls names it
        walk(root, "", (root,))
        if found:
            break
    return tuple(dict.fromkeys(found))


def _dataclass_types(annotation: Any) -> list[type]:
    """The dataclass types an annotation admits (``X``, ``X | None``)."""
    if dataclasses.is_dataclass(annotation) and isinstance(annotation, type):
        return [annotation]
    return [a for arg in typing.get_args(annotation) for a in _dataclass_types(arg)]


def dotted_key(obj_or_cls: Any, name: str) -> str:
    """The full dotted key of field ``name`` of a config class, as a TOML file would spell it.

    The key is the field's path from the root config class (``gp.signal_var`` in a
    TrialConfig); a class reachable along several paths of that root names them all
    (``a.x | b.x``); a class under several roots is named by the first registered one that
    holds it (TrialConfig registers before the envs' HelmConfig, which imports it); a class
    under no root is named by itself (``SounderConfig.rate_hz``).
    """
    cls = obj_or_cls if isinstance(obj_or_cls, type) else type(obj_or_cls)
    paths = _config_paths(cls)
    if not paths:
        return name if cls in _ROOTS else f"{cls.__name__}.{name}"
    return " | ".join(f"{path}{name}" for path in paths)


def check_bounds(obj: Any) -> None:
    """Check a config built directly in Python: types, every number finite, each field within its :func:`bounds`.

    ``from_mapping`` checks values read from TOML; :func:`config_class` runs this on
    every instance so that a NaN or out-of-range value given in code is caught the
    same way. Raises ConfigError naming the field's :func:`dotted_key`.
    """
    hints = _type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = dotted_key(obj, f.name)
        if f.name in hints:
            expected = _dataclass_types(hints[f.name])
            if expected and not (isinstance(value, tuple(expected)) or
                                 (value is None and type(None) in typing.get_args(hints[f.name]))):
                raise ConfigError(f"{key}: expected a {expected[0].__name__}, got {type(value).__name__}")
            if not dataclasses.is_dataclass(value):
                _coerce(key, value, hints[f.name])  # a str or bool where a number belongs is an error
        _check_finite(key, value)
        spec = f.metadata.get("bounds")
        if spec:
            _check_bounds(key, value, spec)


@functools.lru_cache(maxsize=None)
def _type_hints(cls: type) -> dict:
    """The resolved field annotations of ``cls`` ({} if some cannot be resolved: then types go unchecked)."""
    try:
        return typing.get_type_hints(cls)
    except (NameError, TypeError):
        return {}


def _check_finite(key: str, value: Any) -> None:
    """No config number is meaningful as NaN or infinity: reject them wherever they appear."""
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if isinstance(v, numbers.Real) and not isinstance(v, bool) and not math.isfinite(v):
            raise ConfigError(f"{key}: {v!r} is not finite")


def _coerce(key: str, value: Any, annotation: Any) -> Any:
    """Convert a TOML value to the field's annotated type, or raise ConfigError."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if dataclasses.is_dataclass(annotation):
        if isinstance(value, annotation):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a table, got {type(value).__name__}")
        return _build(annotation, value, key + ".")
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(key, value, arg)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{key}: invalid value {value!r}")
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{key}: {value!r} is not one of {list(args)}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        _check_finite(key, float(value))
        return float(value)
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    return value


def _build(cls: type[T], data: Mapping[str, Any], prefix: str) -> T:
    kwargs = _field_values(cls, data, prefix)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(_as_read(str(exc), cls, prefix)) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{prefix.rstrip('.') or cls.__name__}: {exc}") from exc


def _field_values(cls: type, data: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """``data``'s values for the fields of ``cls``, each coerced and range-checked (nested tables
    built whole); ConfigError for an unknown key. ``cls``'s own cross-field rules are not run."""
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"unknown key {prefix}{unknown[0]!s} (allowed in [{prefix.rstrip('.') or 'top level'}]: "
            f"{', '.join(sorted(fields))})")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        key = prefix + name
        coerced = _coerce(key, value, hints[name])
        spec = fields[name].metadata.get("bounds")
        if spec:
            _check_bounds(key, coerced, spec)
        kwargs[name] = coerced
    return kwargs


def _as_read(message: str, cls: type, prefix: str) -> str:
    """``message`` with ``cls``'s tree-derived keys spelled as this mapping's keys (``prefix``)."""
    for path in (*_config_paths(cls), f"{cls.__name__}."):
        if path and path != prefix:
            message = message.replace(path, prefix)
    return message


def from_mapping(cls: type[T], data: Mapping[str, Any], prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from a nested mapping.

    Raises ConfigError naming the dotted key for unknown keys, wrong types and
    values outside the ranges declared with :func:`bounds`.
    """
    return _build(cls, _table(cls, data, prefix), _dotted(prefix))


def check_values(cls: type, data: Mapping[str, Any], prefix: str = "") -> None:
    """ConfigError naming the dotted key unless every key of ``data`` is a field of ``cls`` with a
    valid value (type, range; nested tables checked whole, with their own rules).

    For a partial mapping that other keys will complete (a file before command-line
    overrides): ``cls``'s own cross-field rules, which may depend on those keys, are not run.
    """
    _field_values(cls, _table(cls, data, prefix), _dotted(prefix))


def _table(cls: type, data: Any, prefix: str) -> Mapping[str, Any]:
    """``data``, or ConfigError naming ``prefix`` (or ``cls``) if it is not a mapping."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix or cls.__name__}: expected a table, got {type(data).__name__}")
    return data


def _dotted(prefix: str) -> str:
    """``prefix`` ready to have a key appended ("trial" -> "trial."; "" stays "")."""
    return prefix + "." if prefix and not prefix.endswith(".") else prefix


def load_toml(cls: type[T], path: str | Path, overrides: Mapping[str, Any] | None = None) -> T:
    """Read ``path`` (TOML) into ``cls``, top-level ``overrides`` replacing the file's keys.

    Every value of the file is checked first (:func:`check_values`), so a wrong one is an error
    even where an override replaces it; then the file and the overrides are merged before
    anything is built, so defaults and rules that depend on which keys are given
    (TrialConfig's time limit) see them together. Errors name the file and the key.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a TOML config file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text file (byte {exc.start} is not UTF-8): "
                          "expected a TOML config file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config file ({exc.strerror or exc})") from None
    try:
        if overrides:  # the file must be right on its own, whatever the overrides replace
            check_values(cls, data)
        return from_mapping(cls, {**data, **overrides} if overrides else data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def to_mapping(obj: Any) -> dict:
    """The nested plain-dict form of a config dataclass (tuples as lists, None dropped) for TOML."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            value = to_mapping(value)
        elif isinstance(value, tuple):
            value = [to_mapping(v) if dataclasses.is_dataclass(v) else v for v in value]
        out[f.name] = value
    return out


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def dumps_toml(data: Mapping[str, Any], _prefix: str = "") -> str:
    """Serialise a nested mapping of scalars, lists and tables as TOML (enough for our configs)."""
    scalars = [(k, v) for k, v in data.items() if not isinstance(v, Mapping)]
    tables = [(k, v) for k, v in data.items() if isinstance(v, Mapping)]
    lines = [f"{k} = {_toml_value(v)}" for k, v in scalars]
    for k, v in tables:
        name = f"{_prefix}{k}"
        body = dumps_toml(v, name + ".")
        lines.append("")
        lines.append(f"[{name}]")
        lines.append(body.strip("\n"))
    return "\n".join(lines).strip("\n") + "\n"
