"""Helpers for the typed, validated configuration dataclasses.

Every concern (world, camera, rewards, selector, DQN, A2C, evaluation, generator) has one
frozen, keyword-only dataclass; its ``__post_init__`` calls the checkers below so that a bad value
is refused at construction with a message naming the field, the value and the allowed range.

:func:`from_mapping` is the one loader from outside data (TOML presets, a checkpoint's JSON,
policy options, ``reset(options=...)``) into those dataclasses. It checks every value against the
field's annotation before the dataclass sees it: a ``bool`` field takes only ``true``/``false``
(never ``"no"``, ``0`` or ``1``), an ``int`` field only integers, a ``float`` field only numbers
(integers are widened), a ``str`` field only strings, tuples element by element, ``X | None``
also ``None``, ``Literal`` only its values, enums their values or names, nested dataclasses
from nested tables.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import os
import sys
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

import numpy as np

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


def from_mapping(cls: type[T], data: Mapping[str, Any], owner: str | None = None) -> T:
    """Build the dataclass ``cls`` from a mapping, checking every value's type by its field.

    Unknown keys are refused by name; nested dataclass fields are built recursively from nested
    mappings (TOML tables); lists become tuples where the field is a tuple.

    Args:
        cls: the config dataclass.
        data: field name -> value (e.g. a parsed TOML table or a checkpoint's JSON).
        owner: the dotted name used in messages (default: the class name).

    Raises:
        ConfigError: an unknown field, or a value of the wrong type (the message names the
            field, the value, its type and the type expected), or a value the dataclass refuses.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    owner = owner or cls.__name__
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{owner} must be a table of fields, got {data!r} ({type(data).__name__})"
        )
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(str(k) for k in set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"unknown field(s) {', '.join(unknown)} for {cls.__name__}; "
            f"allowed: {', '.join(sorted(fields))}"
        )
    hints = _type_hints(cls)
    kwargs = {
        key: _typed(f"{owner}.{key}", hints.get(key, Any), value) for key, value in data.items()
    }
    return cls(**kwargs)


def _type_hints(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # an annotation that names a TYPE_CHECKING-only import
        module = vars(sys.modules[cls.__module__])
        out: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            try:
                out[f.name] = eval(f.type, module) if isinstance(f.type, str) else f.type
            except Exception:
                out[f.name] = Any
        return out


def _describe(ftype: Any) -> str:
    if ftype is type(None):
        return "none"
    if isinstance(ftype, type):
        if issubclass(ftype, enum.Enum):
            return f"one of {', '.join(repr(m.value) for m in ftype)}"
        name = {"bool": "a boolean (true or false)", "int": "an integer", "float": "a number",
                "str": "a string"}.get(ftype.__name__)  # fmt: skip
        return name or ("a table of " + ftype.__name__ if dataclasses.is_dataclass(ftype)
                        else f"a {ftype.__name__}")  # fmt: skip
    origin, args = typing.get_origin(ftype), typing.get_args(ftype)
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in args)
    if origin is Literal:
        return f"one of {', '.join(repr(a) for a in args)}"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_describe(args[0])}"
        return f"a list of {len(args)} ({', '.join(_describe(a) for a in args)})"
    if origin is list:
        return f"a list of {_describe(args[0])}" if args else "a list"
    return str(ftype)


def _wrong(name: str, ftype: Any, value: Any) -> ConfigError:
    shown = repr(value)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    return ConfigError(f"{name} must be {_describe(ftype)}, got {shown} ({type(value).__name__})")


def _typed(name: str, ftype: Any, value: Any) -> Any:
    """``value`` checked (and, for lists, tuples and nested tables, built) as type ``ftype``."""
    if ftype is Any or isinstance(ftype, TypeVar):
        return value
    origin, args = typing.get_origin(ftype), typing.get_args(ftype)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for option in (a for a in args if a is not type(None)):
            try:
                return _typed(name, option, value)
            except ConfigError:
                continue
        raise _wrong(name, ftype, value)
    if origin is Literal:
        if (value in args and not isinstance(value, bool)) or (
            isinstance(value, bool) and any(a is value for a in args)
        ):
            return value
        raise ConfigError(
            f"{name} = {value!r} is not allowed; choose one of {', '.join(map(repr, args))}"
        )
    if ftype is bool:
        if isinstance(value, bool | np.bool_):
            return bool(value)
        raise _wrong(name, ftype, value)
    if ftype is int:  # NumPy integers too; never a bool (an int subclass in Python)
        if isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_):
            return int(value)
        raise _wrong(name, ftype, value)
    if ftype is float:
        if isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_):
            return float(value)
        raise _wrong(name, ftype, value)
    if ftype is str:
        if isinstance(value, str | os.PathLike):
            return os.fspath(value)
        raise _wrong(name, ftype, value)
    if origin is tuple or origin is list:
        if not isinstance(value, list | tuple):
            raise _wrong(name, ftype, value)
        if origin is tuple and args and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise _wrong(name, ftype, value)
            pairs = enumerate(zip(args, value, strict=True))
            items = [_typed(f"{name}[{i}]", a, v) for i, (a, v) in pairs]
        else:
            item = args[0] if args else Any
            items = [_typed(f"{name}[{i}]", item, v) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping) or ftype in (dict, Mapping):
        if not isinstance(value, Mapping):
            raise _wrong(name, ftype, value)
        return value
    if isinstance(ftype, type) and dataclasses.is_dataclass(ftype):
        if isinstance(value, ftype):
            return value
        if isinstance(value, Mapping):
            return from_mapping(ftype, value, owner=name)
        raise _wrong(name, ftype, value)
    if isinstance(ftype, type) and issubclass(ftype, enum.Enum):
        if isinstance(value, ftype):
            return value
        if not isinstance(value, bool):
            try:
                return ftype(value)
            except ValueError:
                if isinstance(value, str) and value in ftype.__members__:
                    return ftype[value]
        raise _wrong(name, ftype, value)
    if isinstance(ftype, type):
        if isinstance(value, ftype):
            return value
        raise _wrong(name, ftype, value)
    return value  # a typing construct we do not check (Callable, Protocol, ...)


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
