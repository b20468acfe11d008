"""One unit of evaluation work: a method flying a chunk of missions in one batched world.

Kept apart from the runner so that a worker process or a Ray task imports only what it runs; a
unit carries its maps as plain arrays, so it pickles small and runs anywhere.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from aoisearch.experiments.metrics import CURVE_NAMES
from aoisearch.policies import make_policy
from aoisearch.sim import World, WorldConfig


@dataclass(frozen=True)
class Grid:
    """A map reduced to the grids the world needs."""

    truth: np.ndarray  # (H, W) float32
    detector: np.ndarray  # (H, W) float32
    nofly: np.ndarray | None = None  # (H, W) bool no-fly cells, or None
    home: tuple[int, int] | None = None  # the map's home cell, or None (the start)


@dataclass(frozen=True)
class WorkUnit:
    """One method over a chunk of missions."""

    method: str
    options: dict[str, Any]
    maps: tuple[Grid, ...]  # the maps this chunk flies over
    local_map: np.ndarray  # (n,) index into ``maps`` of each mission
    mission_ids: np.ndarray  # (n,) global mission numbers
    seeds: np.ndarray  # (n,) mission seeds
    world: WorldConfig
    keep_visits: int | None  # local mission whose visit counts are kept (the sample path)
    single_thread: bool  # limit Numba to one thread (when units run side by side)


@dataclass(frozen=True)
class UnitResult:
    """What a unit measured."""

    method: str
    uses_ground_truth: bool
    mission_ids: np.ndarray  # (n,)
    curves: dict[str, np.ndarray]  # curve name -> (n, T+1) float32
    visits: np.ndarray | None  # (H, W) uint16 visit counts of the kept mission
    wall_s: float
    landed: np.ndarray | None = None  # (n,) bool landed home (WorldConfig.return_home)
    steps_flown: np.ndarray | None = None  # (n,) int64 steps each mission took


def quiet_worker() -> None:
    """Initializer of a worker process: Ctrl-C is the parent's to handle, not a traceback here."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_unit(unit: WorkUnit) -> UnitResult:
    """Fly every mission of the unit to the end of its budget (or its landing)."""
    if unit.single_thread:
        import numba

        numba.set_num_threads(1)
    t0 = time.perf_counter()
    world = World(list(unit.maps), len(unit.mission_ids), unit.world)
    world.reset(unit.seeds, unit.local_map)
    policy = make_policy(unit.method, **unit.options)
    if "torch" in sys.modules:  # a learned method: its batches are small, threads cost more
        sys.modules["torch"].set_num_threads(1)
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    curves = {
        "aoi_coverage": world.hist_aoi.copy(),
        "flown_coverage": world.hist_flown.copy(),
        "imaged_area": world.hist_imaged.copy(),
    }
    assert set(curves) == set(CURVE_NAMES)
    visits = None if unit.keep_visits is None else world.visits[unit.keep_visits].copy()
    return UnitResult(
        unit.method,
        bool(policy.uses_ground_truth),
        unit.mission_ids,
        curves,
        visits,
        time.perf_counter() - t0,
        world.landed.copy(),
        world.steps.copy(),
    )
