"""Fixtures shared across the test packages: tiny generated maps and single-threaded runs."""

from __future__ import annotations

import dataclasses

import numba
import pytest
import torch

from aoisearch.scenario.generator import generate_maps
from aoisearch.scenario.presets import get_preset
from aoisearch.scenario.types import AoiMap

TINY = dataclasses.replace(get_preset("clean"), height=36, width=36, num_objects=4)


@pytest.fixture(scope="session")
def single_threaded() -> None:
    """One torch and one Numba thread for the rest of the session (the learning tests ask)."""
    # Bit-exact comparisons and a fair speed on a shared 2-core machine.
    torch.set_num_threads(1)
    numba.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_maps() -> list[AoiMap]:
    """Eight 36 x 36 maps with a few clean AoI features."""
    return generate_maps(TINY, 8, seed=7, prefix="tiny")


@pytest.fixture(scope="session")
def tiny_eval_maps() -> list[AoiMap]:
    """Four held-out 36 x 36 maps."""
    return generate_maps(TINY, 4, seed=8, prefix="tiny_eval")
