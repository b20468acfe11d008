"""A package's public names imported on first use (PEP 562), from one table.

Packages whose modules pull in torch, gymnasium or Numba compilation export their names through
:func:`lazy_exports`, so that importing the package stays cheap.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_exports(
    package: str, exports: dict[str, str]
) -> tuple[list[str], Callable[[str], Any], Callable[[], list[str]]]:
    """``__all__``, ``__getattr__`` and ``__dir__`` for a package whose names live in submodules.

    Args:
        package: the package's ``__name__`` (named in the error for an unknown attribute).
        exports: public name -> the module that defines it.

    Example:
        >>> __all__, __getattr__, __dir__ = lazy_exports(__name__, {"World": "aoisearch.sim"})
    """
    names = sorted(exports)

    def get(name: str) -> Any:
        if name in exports:
            return getattr(importlib.import_module(exports[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def listing() -> list[str]:
        return names

    return names, get, listing
