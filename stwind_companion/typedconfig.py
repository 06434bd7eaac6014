"""Generic typed YAML configuration: layered files -> frozen dataclasses, validated.

One loader for every configuration of the project (the companion's ``config/default.yaml``
and the simulator's ``sitl/defaults.yaml``): it knows nothing of either schema. A schema
is a tree of frozen dataclasses whose fields carry no defaults; the defaults file of its
owner supplies every key, user files and a dict of overrides replace any subset on top.
Every error names the file that supplied the offending value and its dotted key, and is
a :class:`ConfigError` (the CLIs print it without a traceback).

Numeric bounds are declared next to each field with :func:`num`; an ``X | None`` field
accepts ``null`` (meaning: derived, see the schema's docstring). Declaring the classes
with :func:`schema` rather than ``@dataclass(frozen=True)`` tells a type checker that a
:func:`num` field has no default, as at run time.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import types
import typing
from collections.abc import Sequence
from dataclasses import field
from pathlib import Path
from typing import Any, ClassVar, Literal, Protocol, TypeVar, dataclass_transform

import yaml


class DataclassInstance(Protocol):
    """Any dataclass (the protocol typeshed gives ``dataclasses.fields`` and ``replace``)."""

    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]


T = TypeVar("T", bound=DataclassInstance)
C = TypeVar("C")


class ConfigError(ValueError):
    """A configuration file is invalid; the message names the file and the key."""


def num(*, gt: float | None = None, ge: float | None = None, le: float | None = None, lt: float | None = None) -> Any:
    """A required numeric dataclass field with bounds checked by the loader (typed
    ``Any`` like ``dataclasses.field`` without a default)."""
    return field(metadata={"gt": gt, "ge": ge, "le": le, "lt": lt})


@dataclass_transform(frozen_default=True, field_specifiers=(field, num))
def schema(cls: type[C]) -> type[C]:
    """A config section: a frozen dataclass whose :func:`num` fields are required."""
    return dataclasses.dataclass(frozen=True)(cls)


class Origins:
    """Which file supplied each dotted key: for error messages after the merge."""

    def __init__(self, default_source: str):
        self._by_key: dict[str, str] = {"": default_source}

    def mark(self, path: str, value: Any, source: str) -> None:
        self._by_key[path] = source
        if isinstance(value, dict):
            for key, sub in value.items():
                self.mark(f"{path}.{key}", sub, source)

    def source(self, path: str) -> str:
        while path:
            if path in self._by_key:
                return self._by_key[path]
            path = path.rpartition(".")[0]
        return self._by_key[""]

    def where(self, path: str) -> str:
        return f"{self.source(path)}: {path}"

    def error(self, path: str, message: str) -> ConfigError:
        """A :class:`ConfigError` for ``path`` naming the file its value came from."""
        return ConfigError(f"{self.where(path)}: {message}")


def load_yaml(path: Path, what: str, error: type[Exception] = ConfigError) -> Any:
    """The YAML content of ``path``; an unreadable file or invalid YAML raises ``error``
    naming the file and ``what`` it is ("config file", "mission file", ...)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from None


def read_yaml(path: Path) -> dict[str, Any]:
    """A YAML file's top-level mapping ({} for an empty file)."""
    data = load_yaml(path, "config file")
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of sections, got {type(data).__name__}")
    return data


def merge(base: dict, override: dict, origins: Origins, source: str, prefix: str = "") -> dict:
    """``override`` on top of ``base`` (nested mappings merged key by key)."""
    out = dict(base)
    for key, value in override.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value, origins, source, path + ".")
        else:
            out[key] = copy.deepcopy(value)
            origins.mark(path, value, source)
    return out


def as_paths(paths: str | Path | Sequence[str | Path] | None) -> list[Path]:
    """None, one file or several, as a list of paths."""
    if paths is None:
        return []
    if isinstance(paths, (str, Path)):
        return [Path(paths)]
    return [Path(p) for p in paths]


def load_layers(
    schema: type[T],
    default_path: Path,
    paths: str | Path | Sequence[str | Path] | None = None,
    overrides: dict | None = None,
) -> tuple[T, Origins]:
    """Build ``schema`` from its defaults file, user files (in order) and overrides on top.

    Returns the config (its ``source_files`` set, if the schema has that field) and the
    origins of its keys, for the caller's cross-field checks.
    """
    default_path = Path(default_path)
    origins = Origins(str(default_path))
    data = merge({}, read_yaml(default_path), origins, str(default_path))
    sources = [str(default_path)]
    for path in as_paths(paths):
        data = merge(data, read_yaml(path), origins, str(path))
        sources.append(str(path))
    if overrides:
        data = merge(data, overrides, origins, "<overrides>")
    cfg = build(schema, data, "", origins)
    if any(f.name == "source_files" for f in dataclasses.fields(schema)):
        cfg = dataclasses.replace(cfg, source_files=tuple(sources))
    return cfg, origins


def _field_key(f: dataclasses.Field[Any]) -> str:
    # Python keywords (lambda) get a trailing underscore in code, none in YAML.
    return f.name[:-1] if f.name.endswith("_") else f.name


def build(cls: type[T], data: Any, path: str, origins: Origins) -> T:
    """The dataclass ``cls`` from a mapping: every field required, no unknown key."""
    if not isinstance(data, dict):
        raise origins.error(path, f"expected a mapping (section), got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {_field_key(f): f for f in dataclasses.fields(cls) if f.init and f.name != "source_files"}
    for key in data:
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise origins.error(f"{path}.{key}" if path else str(key), f"unknown key (known here: {known})")
    values = {}
    for key, f in fields.items():
        sub = f"{path}.{key}" if path else key
        optional = _optional_inner(hints[f.name]) is not None
        if key not in data or (data[key] is None and not optional):
            raise origins.error(sub, "missing value")
        values[f.name] = _convert(hints[f.name], data[key], sub, f.metadata, origins)
    return cls(**values)


def _optional_inner(tp: Any) -> Any:
    if typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in typing.get_args(tp):
        return [a for a in typing.get_args(tp) if a is not type(None)][0]
    return None


def _check_bounds(value: float, meta: typing.Mapping, where: str) -> None:
    if not math.isfinite(value):
        raise ConfigError(f"{where}: must be a finite number, got {value}")
    for name, op, text in (
        ("gt", float.__gt__, ">"),
        ("ge", float.__ge__, ">="),
        ("lt", float.__lt__, "<"),
        ("le", float.__le__, "<="),
    ):
        bound = meta.get(name)
        if bound is not None and not op(float(value), float(bound)):
            raise ConfigError(f"{where}: must be {text} {bound}, got {value}")


def _convert(tp: Any, value: Any, path: str, meta: typing.Mapping, origins: Origins) -> Any:
    where = origins.where(path)
    origin = typing.get_origin(tp)
    inner = _optional_inner(tp)
    if inner is not None:
        return None if value is None else _convert(inner, value, path, meta, origins)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return build(tp, value, path, origins)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(f"{where}: must be one of {', '.join(map(str, choices))}; got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise ConfigError(f"{where}: expected a list of {len(args)} numbers, got {value!r}")
        return tuple(_convert(a, v, f"{path}[{i}]", meta, origins) for i, (a, v) in enumerate(zip(args, value)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        _check_bounds(float(value), meta, where)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        _check_bounds(float(value), meta, where)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    raise TypeError(f"config schema: unsupported field type {tp!r} at {path}")  # a bug in the schema


def replace_in(cfg: T, dotted: str, value: Any) -> T:
    """Copy of a frozen config with one nested field replaced (``"controller.name"``).

    Values derived at load time (the companion's thrust limits in N) are not recomputed:
    load again with ``overrides`` to change what they derive from.
    """
    head, _, rest = dotted.partition(".")
    attr = head + "_" if not hasattr(cfg, head) and hasattr(cfg, head + "_") else head
    if not rest:
        return dataclasses.replace(cfg, **{attr: value})
    return dataclasses.replace(cfg, **{attr: replace_in(getattr(cfg, attr), rest, value)})
