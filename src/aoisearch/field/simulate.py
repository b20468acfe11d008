"""Fly one mission in the simulator and return its path: the input of flight plans and pictures."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.errors import FieldError
from aoisearch.field.live import PolicyLike, resolve_policy
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.world import MapLike
from aoisearch.types import IntArray


@dataclass(frozen=True)
class SimulatedMission:
    """The path and final metrics of one simulated mission."""

    path: IntArray  # (T+1, 2) cells flown, the start included
    aoi_coverage: float  # truth mass ever imaged / truth mass of the map
    imaged_area: float  # fraction of the cells ever imaged
    steps: int  # actions taken
    home: tuple[int, int]  # the launch and landing cell (the map's home, else the start)
    landed: bool  # flew home and landed (WorldConfig.return_home)


def simulate_mission(
    maps: Sequence[MapLike],
    policy: str | PolicyLike,
    config: WorldConfig | None = None,
    *,
    seed: int = 0,
    map_index: int = 0,
    steps: int | None = None,
    start: ArrayLike | None = None,
) -> SimulatedMission:
    """Fly one mission over ``maps[map_index]`` with ``policy``; the batched world with B = 1.

    Args:
        maps: the maps (``AoiMap`` or anything with ``truth`` and ``detector``).
        policy: a policy object, or a name for ``aoisearch.policies.make_policy``.
        config: the world's parameters.
        seed: the mission's seed (fixes the start cell unless ``start`` is given).
        map_index: which map to fly.
        steps: the budget, overriding ``config.budget_steps``.
        start: an explicit (row, col) start cell.
    """
    config = config if config is not None else WorldConfig()
    if steps is not None:
        config = dataclasses.replace(config, budget_steps=steps)
    world = World(list(maps), 1, config)
    agent = resolve_policy(policy)
    starts = None if start is None else np.asarray(start, dtype=np.int64).reshape(1, 2)
    world.reset([seed], [map_index], starts=starts)
    agent.reset(world)
    path = [world.pos[0].copy()]
    while not world.done[0]:
        world.step(np.asarray(agent.act(world), dtype=np.int64).reshape(1))
        path.append(world.pos[0].copy())
    return SimulatedMission(
        path=np.array(path, dtype=np.int64),
        aoi_coverage=float(world.aoi_coverage[0]),
        imaged_area=float(world.imaged_area[0]),
        steps=int(world.steps[0]),
        home=(int(world.home[0, 0]), int(world.home[0, 1])),
        landed=bool(world.landed[0]),
    )


def path_home(
    maps: Sequence[MapLike],
    cell: ArrayLike,
    home: ArrayLike,
    config: WorldConfig | None = None,
    *,
    map_index: int = 0,
) -> IntArray:
    """(K+1, 2) the shortest flyable path from ``cell`` to ``home`` (both included), as the world
    flies it (:meth:`~aoisearch.sim.World.step_towards`: around no-fly zones, the rows-first
    staircase on open maps).

    Raises:
        FieldError: there is no flyable path from ``cell`` to ``home``.
    """
    config = config if config is not None else WorldConfig()
    here = np.asarray(cell, dtype=np.int64).reshape(1, 2)
    goal = np.asarray(home, dtype=np.int64).reshape(1, 2)
    height, width = np.asarray(maps[map_index].truth).shape
    limit = height * width  # a shortest path visits each cell at most once
    world_config = dataclasses.replace(config, budget_steps=limit, record_history=False)
    world = World(list(maps), 1, world_config)
    with warnings.catch_warnings():  # a start cut off from the AoI: the mission warned already
        warnings.simplefilter("ignore", UserWarning)
        world.reset([0], [map_index], starts=here)
    path = [world.pos[0].copy()]
    while np.any(world.pos[0] != goal[0]):
        actions = world.step_towards(goal)
        if world.unreachable[0] or world.done[0]:
            raise FieldError(
                f"no flyable path from cell {tuple(here[0].tolist())} home to "
                f"{tuple(goal[0].tolist())}: no-fly zones cut them apart"
            )
        world.step(actions)
        path.append(world.pos[0].copy())
    return np.array(path, dtype=np.int64)
