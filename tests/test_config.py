"""Typed config: unknown keys and out-of-range values name the key."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from mobigrasp.config import bounds, choices, from_mapping, load_toml
from mobigrasp.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    radius: float = field(default=0.01, metadata=bounds(0.0, 1.0))


@dataclass(frozen=True)
class Outer:
    iterations: int = field(default=10, metadata=bounds(1, 1000))
    preset: str = field(default="default", metadata=choices("default", "thesis"))
    inner: Inner = field(default_factory=Inner)


def test_defaults_and_nested() -> None:
    cfg = from_mapping(Outer, {"inner": {"radius": 0.5}, "iterations": 3})
    assert cfg == Outer(iterations=3, inner=Inner(radius=0.5))


def test_unknown_key_is_named() -> None:
    with pytest.raises(ConfigError, match=r"iteratoins.*known keys: inner, iterations"):
        from_mapping(Outer, {"iteratoins": 3})


def test_out_of_range_and_bad_choice() -> None:
    with pytest.raises(ConfigError, match=r"Outer.iterations = 0 is outside .*\[1, 1000\]"):
        from_mapping(Outer, {"iterations": 0})
    with pytest.raises(ConfigError, match="allowed: default, thesis"):
        from_mapping(Outer, {"preset": "fast"})
    with pytest.raises(ConfigError, match=r"Inner\.radius"):
        from_mapping(Outer, {"inner": {"radius": 2.0}})


def test_load_toml(tmp_path: Path) -> None:
    p = tmp_path / "c.toml"
    p.write_text('[pose]\niterations = 5\npreset = "thesis"\n')
    assert load_toml(Outer, p, "pose") == Outer(iterations=5, preset="thesis")
    p.write_text("iterations = [")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_toml(Outer, p)
    with pytest.raises(ConfigError, match="does not exist"):
        load_toml(Outer, tmp_path / "missing.toml")
