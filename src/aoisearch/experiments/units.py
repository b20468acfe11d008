"""One unit of evaluation work: a method flying a chunk of missions in one batched world.

Kept apart from the runner so that a worker process or a Ray task imports only what it runs; a
unit carries its maps as plain arrays, so it pickles small and runs anywhere.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aoisearch.experiments.metrics import CURVE_NAMES, steps_to_level
from aoisearch.policies import make_policy
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.fleet import FleetWorld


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
    drones: int = 1  # K drones per mission (a FleetWorld when K > 1)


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
    fleet: dict[str, np.ndarray] = field(default_factory=dict)  # FLEET_NAMES -> (n,) (K > 1)


FLEET_NAMES: tuple[str, ...] = ("overlap", "overlap_at_90")
"""Per-mission measures of a unit of K > 1 drones: the cells imaged by more than one drone, as a
fraction of the imaged cells (:attr:`aoisearch.sim.fleet.FleetWorld.overlap_fraction`), at the
end of the budget and at the step the mission reached 90 % AoI (the end if it never did)."""


def fleet_measures(
    curves: dict[str, np.ndarray], overlap: np.ndarray, num_cells: int
) -> dict[str, np.ndarray]:
    """:data:`FLEET_NAMES` of each mission from its curves and its (n, T+1) overlap counts."""
    imaged = curves["imaged_area"].astype(np.float64) * num_cells
    at, _ = steps_to_level(curves["aoi_coverage"], 0.9)
    rows = np.arange(len(at))
    return {
        "overlap": overlap[:, -1] / np.maximum(imaged[:, -1], 1.0),
        "overlap_at_90": overlap[rows, at] / np.maximum(imaged[rows, at], 1.0),
    }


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
    n, K = len(unit.mission_ids), unit.drones
    world = (
        World(list(unit.maps), n, unit.world)
        if K == 1
        else FleetWorld(list(unit.maps), n, unit.world, drones=K)
    )
    world.reset(unit.seeds, unit.local_map)
    policy = make_policy(unit.method, **unit.options)
    if "torch" in sys.modules:  # a learned method: its batches are small, threads cost more
        sys.modules["torch"].set_num_threads(1)
    policy.reset(world)
    overlap = np.zeros((n, unit.world.budget_steps + 1), dtype=np.int64)  # (n, T+1), K > 1
    missions = np.arange(n)
    while not world.done.all():
        world.step(policy.act(world))
        if isinstance(world, FleetWorld):  # at each mission's wall-clock step
            overlap[missions, world.mission_steps] = world.overlap
    # a mission that landed before the budget holds its overlap (a count that never falls)
    np.maximum.accumulate(overlap, axis=1, out=overlap)
    # a fleet's curves are its missions' (all drones at once, wall-clock steps), read from the
    # drone that stopped last (FleetWorld.curve_rows); its flown coverage sums the drones' (a
    # cell flown by two drones counts twice)
    rows = world.curve_rows if isinstance(world, FleetWorld) else missions
    curves = {
        "aoi_coverage": world.hist_aoi[rows].copy(),
        "flown_coverage": world.hist_flown.reshape(n, K, -1).sum(axis=1, dtype=np.float32),
        "imaged_area": world.hist_imaged[rows].copy(),
    }
    assert set(curves) == set(CURVE_NAMES)
    visits = (
        None
        if unit.keep_visits is None
        else world.visits[unit.keep_visits * K : (unit.keep_visits + 1) * K].sum(axis=0)
    )
    fleet = {} if K == 1 else fleet_measures(curves, overlap, world.height * world.width)
    return UnitResult(
        unit.method,
        bool(policy.uses_ground_truth),
        unit.mission_ids,
        curves,
        visits,
        time.perf_counter() - t0,
        np.asarray(world.landed.reshape(n, K).all(axis=1)),  # a fleet's: every drone landed
        world.steps.reshape(n, K).max(axis=1),
        fleet,
    )
