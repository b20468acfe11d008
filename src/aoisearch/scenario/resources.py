"""Data files shipped in the package (``src/aoisearch/data``), so nothing needs ``../shared``."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from aoisearch.errors import ConfigError


def data_dir() -> Path:
    """The folder of the packaged data files."""
    return Path(str(resources.files("aoisearch").joinpath("data")))


def data_path(name: str) -> Path:
    """The path of the packaged data file ``name`` (e.g. ``"haiti_2010_camp_a.jpg"``).

    Raises:
        ConfigError: no packaged file has that name; the message lists the files there are.
    """
    path = data_dir() / name
    if not path.is_file():
        available = sorted(p.name for p in data_dir().iterdir() if p.is_file())
        raise ConfigError(
            f"no packaged data file named {name!r}; available: {', '.join(available)}"
        )
    return path
