"""The one protocol every method that flies a mission implements, and the registry of methods.

A policy acts on the whole batched :class:`~aoisearch.sim.World` at once: :meth:`Policy.reset`
after ``world.reset(...)``, then one (B,) action array per step from :meth:`Policy.act`. The
runner, the metrics and the plots never special-case a method (BRIEF §6).

Methods are registered by name from a table (:data:`aoisearch.policies.BUILTIN_POLICIES`); a
factory may be a callable or a lazy ``"module:attribute"`` string so that methods with heavy
dependencies (torch) are imported only when used.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from collections.abc import Callable, Mapping
from typing import Any, Protocol, TypeVar, runtime_checkable

from aoisearch.config import from_mapping
from aoisearch.errors import ConfigError
from aoisearch.sim import World
from aoisearch.types import IntArray


@runtime_checkable
class Policy(Protocol):
    """Anything that flies B missions of a :class:`~aoisearch.sim.World` at once.

    Attributes:
        name: the registered method name (used in tables and file names).
        uses_ground_truth: True only for oracles; every other policy reads only what the drone
            knows (``world.seen``, ``world.known``, ``world.visits``, ``world.pos``, region stats).
    """

    name: str
    uses_ground_truth: bool

    def reset(self, world: World) -> None:
        """Start planning for the missions the world was just reset to."""
        ...

    def act(self, world: World) -> IntArray:
        """(B,) int64 actions (:class:`~aoisearch.sim.Action`) for every mission of the world."""
        ...


PolicyFactory = Callable[..., Policy]
"""Builds a policy from keyword options (``make_policy(name, **options)``)."""

_REGISTRY: dict[str, PolicyFactory | str] = {}
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")

C = TypeVar("C")


def register_policy(name: str, factory: PolicyFactory | str, *, replace: bool = False) -> None:
    """Register a method under ``name``.

    Args:
        name: the method name (snake_case), as used by ``aoisearch evaluate --methods``.
        factory: a callable ``(**options) -> Policy``, or ``"module:attribute"`` naming one, which
            is imported on first use.
        replace: allow overwriting an existing registration.

    Raises:
        ConfigError: the name is taken (and ``replace`` is False) or not a valid name.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(
            f"policy names are a letter then letters, digits, '_' or '-' (like 'lawnmower' or "
            f"'adaptive-no-V'); got {name!r}"
        )
    if name in _REGISTRY and not replace:
        raise ConfigError(f"policy {name!r} is already registered; pass replace=True to override")
    _REGISTRY[name] = factory


def policy_names() -> tuple[str, ...]:
    """Every registered method name, in registration order."""
    return tuple(_REGISTRY)


def check_policy_names(names: object) -> tuple[str, ...]:
    """Refuse a list of method names unless every one is registered (and none repeats)."""
    if isinstance(names, str):
        names = tuple(n.strip() for n in names.split(",") if n.strip())
    if not isinstance(names, tuple | list) or not names:
        raise ConfigError(f"methods must be a non-empty list of names; got {names!r}")
    unknown = [n for n in names if n not in _REGISTRY]
    if unknown:
        raise ConfigError(
            f"unknown method(s) {', '.join(map(repr, unknown))}; "
            f"choose from {', '.join(policy_names())}"
        )
    duplicates = sorted({n for n in names if list(names).count(n) > 1})
    if duplicates:
        raise ConfigError(f"methods are listed twice: {', '.join(duplicates)}")
    return tuple(names)


def _resolve(name: str) -> PolicyFactory:
    factory = _REGISTRY[name]
    if isinstance(factory, str):
        module_name, _, attribute = factory.partition(":")
        factory = getattr(importlib.import_module(module_name), attribute)
        _REGISTRY[name] = factory
    return factory


def make_policy(name: str, **options: Any) -> Policy:
    """Build the registered method ``name`` with its options.

    Raises:
        ConfigError: unknown name (the message lists the registered ones) or a bad option.
    """
    check_policy_names((name,))
    return _resolve(name)(**options)


def from_options(config_cls: type[C], options: Mapping[str, Any]) -> C:
    """Build a policy's config dataclass from keyword options, naming any unknown option."""
    if not dataclasses.is_dataclass(config_cls):  # pragma: no cover - programming error
        raise TypeError(f"{config_cls!r} is not a dataclass")
    return from_mapping(config_cls, dict(options))
