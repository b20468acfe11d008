"""Hand-built maps and small configurations for the environment tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

import aoisearch  # noqa: F401  (registers the environment ids)
from aoisearch.envs.config import ExploitEnvConfig, MissionEnvConfig, NavigateEnvConfig
from aoisearch.sim import HandoverConfig, WorldConfig


@dataclass(frozen=True)
class Grid:
    """A map as the world takes it: ground truth and detector grids."""

    truth: np.ndarray
    detector: np.ndarray


def grid(size: int = 40, cells: dict[tuple[int, int], float] | None = None, **kw) -> Grid:
    """A size x size map, zero except ``cells`` (same values in truth and detector)."""
    truth = np.zeros((size, size), dtype=np.float32)
    for (r, c), v in (cells or {}).items():
        truth[r, c] = v
    detector = kw.get("detector", truth.copy())
    return Grid(truth, np.asarray(detector, dtype=np.float32))


def blob_maps(count: int = 3, size: int = 40, seed: int = 0) -> list[Grid]:
    """Random maps with a few AoI squares and a noisy detector (for rollouts, not exact values)."""
    rng = np.random.default_rng(seed)
    maps = []
    for _ in range(count):
        truth = np.zeros((size, size), dtype=np.float32)
        for _ in range(4):
            r, c = rng.integers(0, size - 6, size=2)
            truth[r : r + 6, c : c + 6] = rng.uniform(0.6, 1.0)
        noise = rng.uniform(-0.2, 0.2, size=truth.shape).astype(np.float32)
        maps.append(Grid(truth, np.clip(truth + noise, 0.0, 1.0)))
    return maps


SMALL_WORLD = WorldConfig(budget_steps=400, start_low=2, start_high=20)


def small_configs() -> dict[str, object]:
    """A small configuration of every environment id (short limits so episodes end often)."""
    handover = HandoverConfig(navigate_max_steps=40, check_every=10, exploit_max_steps=60)
    return {
        "aoisearch/Navigate-v1": NavigateEnvConfig(world=SMALL_WORLD, handover=handover),
        "aoisearch/Exploit-v1": ExploitEnvConfig(world=SMALL_WORLD, handover=handover),
        "aoisearch/Mission-v1": MissionEnvConfig(
            world=WorldConfig(budget_steps=120, start_low=2, start_high=20)
        ),
    }


ENV_IDS = tuple(small_configs())


@pytest.fixture(params=ENV_IDS)
def env_id(request: pytest.FixtureRequest) -> str:
    """Every registered environment id."""
    return request.param
