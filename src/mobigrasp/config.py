"""Typed, frozen configuration loaded from TOML.

Config classes are frozen dataclasses with defaults. Fields may declare an allowed range or set
of choices in their metadata (``field(default=..., metadata=bounds(0, 1))``); :func:`from_mapping`
refuses unknown keys and out-of-range values with an error that names the key.
"""

from __future__ import annotations

import dataclasses
import tomllib
import typing
from pathlib import Path
from typing import Any, TypeVar

from mobigrasp.errors import ConfigError

__all__ = ["bounds", "choices", "from_mapping", "load_toml", "to_mapping"]

C = TypeVar("C")


def bounds(lo: float | None = None, hi: float | None = None) -> dict[str, Any]:
    """Field metadata: the value must lie in ``[lo, hi]`` (either end open when None)."""
    return {"bounds": (lo, hi)}


def choices(*options: str) -> dict[str, Any]:
    """Field metadata: the value must be one of ``options``."""
    return {"choices": options}


def _check(cls_name: str, key: str, f: dataclasses.Field[Any], value: Any) -> None:
    lo, hi = f.metadata.get("bounds", (None, None))
    if lo is not None or hi is not None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{cls_name}.{key} must be a number, got {value!r}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            rng = f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
            raise ConfigError(f"{cls_name}.{key} = {value!r} is outside the allowed range {rng}")
    opts = f.metadata.get("choices")
    if opts is not None and value not in opts:
        raise ConfigError(f"{cls_name}.{key} = {value!r}; allowed: {', '.join(map(str, opts))}")


def from_mapping(cls: type[C], data: dict[str, Any] | None = None, **overrides: Any) -> C:
    """Build config ``cls`` from a mapping (TOML table) plus keyword overrides, checked.

    Nested config dataclasses are built from nested tables. Unknown keys raise ConfigError
    naming the key and the known ones.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    merged = {**(data or {}), **overrides}
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(merged) - set(fields))
    if unknown:
        raise ConfigError(
            f"unknown key(s) {', '.join(unknown)} for {cls.__name__}; known keys: "
            f"{', '.join(sorted(fields))}"
        )
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for key, value in merged.items():
        f = fields[key]
        typ = hints.get(key)
        if isinstance(value, dict) and isinstance(typ, type) and dataclasses.is_dataclass(typ):
            value = from_mapping(typ, value)
        elif isinstance(value, list):
            value = tuple(value)
        if typ is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        _check(cls.__name__, key, f, value)
        kwargs[key] = value
    obj = cls(**kwargs)
    for key, f in fields.items():  # defaults are checked too
        if key not in kwargs:
            _check(cls.__name__, key, f, getattr(obj, key))
    return obj


def load_toml(cls: type[C], path: str | Path, table: str | None = None) -> C:
    """Load config ``cls`` from a TOML file, optionally from one of its tables."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError as e:
        raise ConfigError(f"config file {path} does not exist") from e
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config file {path} is not valid TOML: {e}") from e
    if table is not None:
        data = data.get(table, {})
    return from_mapping(cls, data)


def to_mapping(cfg: Any) -> dict[str, Any]:
    """A config dataclass as a plain dict (for recording experiment configs)."""
    return dataclasses.asdict(cfg)
