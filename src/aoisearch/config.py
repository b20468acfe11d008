"""Helpers for the typed, validated configuration dataclasses.

Every concern (world, camera, rewards, selector, DQN, A2C, evaluation, generator) has one
frozen, keyword-only dataclass; its ``__post_init__`` calls the checkers below so that a bad value
is refused at construction with a message naming the field, the value and the allowed range.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from aoisearch.errors import ConfigError

T = TypeVar("T")


def check_range(
    owner: str,
    name: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Refuse ``value`` unless it is a finite number inside the given (closed by default) range."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"{owner}.{name} must be a number, got {value!r} ({type(value).__name__})"
        )
    if not math.isfinite(value):
        raise ConfigError(f"{owner}.{name} must be finite, got {value!r}")
    bad_low = low is not None and (value <= low if low_open else value < low)
    bad_high = high is not None and (value >= high if high_open else value > high)
    if bad_low or bad_high:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        lo = "-inf" if low is None else f"{low:g}"
        hi = "+inf" if high is None else f"{high:g}"
        raise ConfigError(
            f"{owner}.{name} = {value!r} is out of range; allowed {left}{lo}, {hi}{right}"
        )


def check_int(
    owner: str, name: str, value: int, low: int | None = None, high: int | None = None
) -> None:
    """Refuse ``value`` unless it is an integer inside ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(
            f"{owner}.{name} must be an integer, got {value!r} ({type(value).__name__})"
        )
    check_range(owner, name, value, low, high)


def check_choice(owner: str, name: str, value: str, allowed: tuple[str, ...]) -> None:
    """Refuse ``value`` unless it is one of ``allowed``."""
    if value not in allowed:
        raise ConfigError(
            f"{owner}.{name} = {value!r} is not allowed; choose one of {', '.join(allowed)}"
        )


def from_mapping(cls: type[T], data: Mapping[str, Any]) -> T:
    """Build the dataclass ``cls`` from a mapping, refusing unknown keys by name.

    Nested dataclass fields are built recursively from nested mappings (TOML tables).
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"unknown field(s) {', '.join(unknown)} for {cls.__name__}; "
            f"allowed: {', '.join(sorted(fields))}"
        )
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        ftype = fields[key].type
        target = _resolve_dataclass(cls, ftype)
        if target is not None and isinstance(value, Mapping):
            kwargs[key] = from_mapping(target, value)
        elif isinstance(value, list):
            kwargs[key] = tuple(value)
        else:
            kwargs[key] = value
    return cls(**kwargs)


def _resolve_dataclass(owner: type, ftype: Any) -> type | None:
    if isinstance(ftype, str):
        import sys

        module = sys.modules[owner.__module__]
        ftype = getattr(module, ftype, None)
    if isinstance(ftype, type) and dataclasses.is_dataclass(ftype):
        return ftype
    return None


def load_toml(cls: type[T], path: str | Path, table: str | None = None) -> T:
    """Load the dataclass ``cls`` from a TOML file (optionally from one of its tables)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {exc}") from exc
    if table is not None:
        if table not in data:
            raise ConfigError(
                f"config file {str(path)!r} has no table [{table}]; tables: {', '.join(data)}"
            )
        data = data[table]
    return from_mapping(cls, data)


def to_dict(obj: Any) -> dict[str, Any]:
    """A JSON-ready dict of a (nested) config dataclass."""
    return dataclasses.asdict(obj)
