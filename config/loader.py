"""YAML -> frozen dataclasses, with one error type that names the file, the key path and the rule."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from config.schema import AppConfig

DEFAULTS_PATH = Path(__file__).with_name("defaults.yaml")


class ConfigError(ValueError):
    """A configuration file broke a rule; the message says which file, which key, what was expected."""

    def __init__(self, source: str, key_path: str, expected: str, got: Any = dataclasses.MISSING):
        self.source, self.key_path, self.expected = source, key_path, expected
        found = "" if got is dataclasses.MISSING else f", got {got!r}"
        super().__init__(f"{source}: {key_path}: expected {expected}{found}")


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> AppConfig:
    """Defaults, then the user file (if any), then in-code overrides (nested dicts), validated once."""
    merged = _read_yaml(DEFAULTS_PATH)
    sources = {key: str(DEFAULTS_PATH) for key in leaf_paths(merged)}
    if path is not None:
        _merge(merged, _read_yaml(Path(path)), sources, str(path), prefix="")
    if overrides:
        _merge(merged, overrides, sources, "overrides", prefix="")
    return _build(AppConfig, merged, sources, prefix="")


def load_section(section: str, path: str | Path | None = None, overrides: Mapping[str, Any] | None = None):
    """One section (e.g. "cable") of `load_config`, for parts that need only that."""
    return getattr(load_config(path, {section: overrides} if overrides else None), section)


def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise ConfigError(str(path), "<file>", "an existing YAML file")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except UnicodeDecodeError:
        raise ConfigError(str(path), "<file>", "a UTF-8 text file") from None
    except yaml.YAMLError as error:
        raise ConfigError(str(path), "<file>", f"valid YAML ({error})") from None
    if not isinstance(data, dict):
        raise ConfigError(str(path), "<root>", "a mapping of sections", type(data).__name__)
    return data


def leaf_paths(tree: Mapping, prefix: str = ""):
    """The dotted key path of every value in a nested mapping ("robot.speed_m_per_s")."""
    for key, value in tree.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from leaf_paths(value, path + ".")
        else:
            yield path


def _merge(base: dict, layer: Mapping, sources: dict, source: str, prefix: str) -> None:
    for key, value in layer.items():
        path = f"{prefix}{key}"
        if key not in base:
            raise ConfigError(source, path, f"a known key (unknown here; known: {', '.join(sorted(base))})")
        if isinstance(base[key], dict):
            if not isinstance(value, Mapping):
                raise ConfigError(source, path, "a mapping", value)
            _merge(base[key], value, sources, source, path + ".")
        else:
            base[key] = value
            sources[path] = source


def _build(cls, data: Mapping, sources: dict, prefix: str):
    hints = typing.get_type_hints(cls)
    values = {}
    for spec in dataclasses.fields(cls):
        path = f"{prefix}{spec.name}"
        if spec.name not in data:
            raise ConfigError(str(DEFAULTS_PATH), path, "a default value (missing from defaults.yaml)")
        kind = hints[spec.name]
        if dataclasses.is_dataclass(kind):
            values[spec.name] = _build(kind, data[spec.name], sources, path + ".")
        else:
            values[spec.name] = _check(data[spec.name], kind, spec.metadata, sources.get(path, "?"), path)
    return cls(**values)


KIND_NAMES = {int: "an integer", float: "a number", str: "a string", bool: "true or false"}  # a type as an error message says it


def _check(value: Any, kind, rules: Mapping, source: str, path: str):
    if typing.get_origin(kind) is tuple:
        members = typing.get_args(kind)
        if len(members) == 2 and members[1] is Ellipsis:  # tuple[X, ...]: a list of any length
            if not isinstance(value, (list, tuple)):
                raise ConfigError(source, path, "a list", value)
            return tuple(_check(v, members[0], {}, source, f"{path}[{i}]") for i, v in enumerate(value))
        if not isinstance(value, (list, tuple)) or len(value) != len(members):
            raise ConfigError(source, path, f"a list of {len(members)} numbers", value)
        return tuple(_check(v, t, {}, source, f"{path}[{i}]") for i, (v, t) in enumerate(zip(value, members)))
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if type(value) is not kind:
        raise ConfigError(source, path, KIND_NAMES.get(kind, kind.__name__), value)
    if kind is float and not math.isfinite(value):  # YAML's .nan and .inf, or `--max-minutes nan`: no setting means either
        raise ConfigError(source, path, "a finite number", value)
    if rules.get("choices") and value not in rules["choices"]:
        raise ConfigError(source, path, f"one of {list(rules['choices'])}", value)
    lo, hi = rules.get("min"), rules.get("max")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(source, path, f"a value in [{lo}, {hi}]", value)
    return value
