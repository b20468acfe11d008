"""The agents' tests run single-threaded (see tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def _single_threaded(single_threaded: None) -> None:
    """Bit-exact comparisons and a fair speed on a shared 2-core machine."""
