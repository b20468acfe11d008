"""Helpers for the world tests: hand-built maps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class GridMap:
    """A minimal map object (what World accepts)."""

    truth: np.ndarray
    detector: np.ndarray


def random_map(height: int, width: int, seed: int) -> GridMap:
    """A map with graded truth and a noisy detector."""
    rng = np.random.default_rng(seed)
    truth = (rng.random((height, width)) * (rng.random((height, width)) > 0.7)).astype(np.float32)
    detector = np.clip(truth + 0.1 * rng.standard_normal(truth.shape), 0, 1).astype(np.float32)
    return GridMap(truth, detector)
