"""The task protocol and what every task shares: maps, starting missions, holding missions still.

A *task* (navigation, exploitation, the whole mission) is the batched logic of one environment
over a :class:`~aoisearch.sim.World` of B missions; the single environment runs it with B = 1 and
the vector environment with B = ``num_envs`` (:mod:`aoisearch.envs.task_env`), so both share one
copy of every rule.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
from gymnasium import spaces

from aoisearch.config import from_mapping
from aoisearch.envs.config import MapSourceConfig, StartConfig
from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.sim import Action, StepInfo, World
from aoisearch.sim.handover import LegTracker
from aoisearch.sim.world import MapLike
from aoisearch.types import BoolArray, Float64Array, IntArray

MapsArg = Sequence[MapLike] | MapLike | str | Path | None
"""Maps given to an environment: map objects, a preset name or directory, or None (the config's)."""

T = TypeVar("T")

START_OPTIONS = ("map_index", "start", "new_mission")


class Task(Protocol):
    """The batched logic of one environment (see the module docstring)."""

    world: World
    observation_space: spaces.Dict  # of ONE mission

    def reset_missions(
        self,
        missions: IntArray,
        rngs: Sequence[np.random.Generator],
        seeded: BoolArray,
        options: Mapping[str, Any] | None,
    ) -> None:
        """Begin an episode for each listed mission (one generator per listed mission)."""
        ...

    def step(
        self, actions: np.ndarray, hold: IntArray
    ) -> tuple[Float64Array, BoolArray, BoolArray]:
        """Step all missions but those in ``hold``; return (B,) reward, terminated, truncated."""
        ...

    def observe(self, copy: bool = True) -> dict[str, np.ndarray]:
        """Fresh (B, ...) observation arrays of every mission (``copy=False``: the task's own
        buffers where nothing changes them, read-only, overwritten by the next step)."""
        ...

    def info(self) -> dict[str, np.ndarray]:
        """Fresh (B,) arrays of the metrics and episode counters."""
        ...


def resolve_maps(maps: MapsArg, source: MapSourceConfig) -> list[MapLike]:
    """The list of maps an environment flies over (preset/directory loaded lazily)."""
    loaded: list[MapLike]
    if maps is None or isinstance(maps, str | Path):
        name = source.source if maps is None else str(maps)
        from aoisearch.scenario import load_maps  # lazily: only for presets and directories

        loaded = list(load_maps(name, count=source.count, seed=source.seed))
    elif hasattr(maps, "truth") and hasattr(maps, "detector"):
        loaded = [maps]  # type: ignore[list-item]
    else:
        loaded = list(maps)  # type: ignore[arg-type]
    if not loaded:
        raise MapFormatError("the environment needs at least one map; got none")
    for i, m in enumerate(loaded):
        if not (hasattr(m, "truth") and hasattr(m, "detector")):
            raise MapFormatError(
                f"map {i} is a {type(m).__name__}; expected an object with 'truth' and "
                "'detector' H x W arrays (e.g. aoisearch.scenario.AoiMap)"
            )
    return loaded


def as_config(cls: type[T], config: T | Mapping[str, Any] | None) -> T:
    """``config`` itself, the defaults for None, or ``cls`` built from a mapping (e.g. TOML)."""
    if config is None:
        return cls()
    if isinstance(config, Mapping):
        return from_mapping(cls, config)
    if not isinstance(config, cls):
        raise ConfigError(
            f"config must be a {cls.__name__} (or a dict of its fields); "
            f"got {type(config).__name__}"
        )
    return config


def check_options(options: Mapping[str, Any] | None, allowed: tuple[str, ...]) -> dict[str, Any]:
    """Validate ``reset(options=...)``: a mapping with known keys only."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ConfigError(f"reset options must be a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ConfigError(
            f"unknown reset option(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}"
        )
    return dict(options)


@contextmanager
def held(world: World, hold: IntArray) -> Iterator[None]:
    """Within the block the world's step leaves the missions in ``hold`` exactly as they are.

    The world skips missions that are done, so held missions are marked done for the block.
    """
    if hold.size == 0:
        yield
        return
    saved = world.done[hold].copy()
    world.done[hold] = True
    try:
        yield
    finally:
        world.done[hold] = saved


def step_world(world: World, actions: np.ndarray, hold: IntArray) -> StepInfo:
    """Step the world while the missions in ``hold`` stay exactly as they are (:func:`held`)."""
    with held(world, hold):
        return world.step(actions)


def metrics_info(
    world: World, *, coverage: np.ndarray | None = None, action_mask: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """(B,) fresh arrays of the world's metrics (BRIEF §4), the mission step, and the (B, 5)
    action mask (the moves onto flyable cells; hover always), read by e.g. MaskablePPO.
    ``coverage`` / ``action_mask``: the step's own values of these (a fused step computed them
    already), copied instead of computed again."""
    return {
        "aoi_coverage": world.aoi_coverage if coverage is None else coverage.copy(),
        "flown_coverage": world.flown_coverage,
        "imaged_area": world.imaged_area,
        "step": world.steps.copy(),
        "action_mask": world.action_mask() if action_mask is None else action_mask.copy(),
    }


def leg_info(
    world: World,
    legs: LegTracker,
    *,
    exploit: bool,
    coverage: np.ndarray | None = None,
    action_mask: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """A leg task's info: :func:`metrics_info`, the episode (leg) step and the target region,
    and for Exploit-v1 (``exploit``) the last kappa_2 check's gain; fresh (B,) arrays."""
    info = metrics_info(world, coverage=coverage, action_mask=action_mask)
    info["episode_step"] = legs.steps.copy()
    info["target_region"] = world.target_region.copy()
    if exploit:
        info["gain"] = legs.gain.copy()
    return info


class MissionStarter:
    """Starts new missions (map, seed, start cell, warm-up) or lets carried ones go on.

    Args:
        world: the batched world.
        config: how episodes begin.
    """

    def __init__(self, world: World, config: StartConfig) -> None:
        self.world = world
        self.config = config
        self.started = np.zeros(world.num_missions, dtype=np.bool_)  # (B,) a mission is running
        self._aoi_cells: list[IntArray] | None = None

    def begin(
        self,
        missions: IntArray,
        rngs: Sequence[np.random.Generator],
        seeded: BoolArray,
        options: Mapping[str, Any],
    ) -> IntArray:
        """Start new missions where needed; return the indices of those that were started.

        A mission is new when its reset was seeded, the options ask for it (``new_mission``,
        ``map_index``, ``start``), knowledge is not carried, it never ran or its budget is spent.
        """
        w = self.world
        picked = self._new_ones(seeded, self.started[missions], w.done[missions], options)
        if picked.size == 0:
            return picked
        fresh = missions[picked]
        maps, seeds, starts = self._draw([rngs[int(i)] for i in picked], options, self._start_cell)
        w.reset(seeds, maps, missions=fresh, starts=starts)
        self.started[fresh] = True
        if self.config.warmup_max_steps > 0:
            self._warm_up(fresh, [rngs[int(i)] for i in picked])
        return fresh

    def _new_ones(
        self, seeded: BoolArray, started: np.ndarray, done: np.ndarray, options: Mapping[str, Any]
    ) -> IntArray:
        """Indices of the listed missions that start anew (the rule of :meth:`begin`)."""
        forced = bool(options.get("new_mission", False)) or any(
            key in options for key in ("map_index", "start")
        )
        new = seeded | ~started | done
        if forced or not self.config.carry_knowledge:
            new[:] = True
        return np.flatnonzero(new)

    def _draw(
        self,
        rngs: Sequence[np.random.Generator],
        options: Mapping[str, Any],
        start_cells: Callable[[Mapping[str, Any], np.random.Generator, int, int], IntArray],
    ) -> tuple[IntArray, IntArray, IntArray]:
        """Map index, seed and start cell(s) of each new mission, drawn from its generator in
        that order."""
        n = len(rngs)
        maps = np.empty(n, dtype=np.int64)
        seeds = np.empty(n, dtype=np.int64)
        starts: list[IntArray] = []
        for j, rng in enumerate(rngs):
            maps[j] = self._map_index(options, rng)
            seeds[j] = rng.integers(2**62)
            starts.append(np.asarray(start_cells(options, rng, int(maps[j]), int(seeds[j]))))
        return maps, seeds, np.stack(starts).astype(np.int64)

    def _map_index(self, options: Mapping[str, Any], rng: np.random.Generator) -> int:
        num = self.world.num_maps
        if "map_index" not in options:
            return int(rng.integers(num))
        value = options["map_index"]
        if (
            isinstance(value, bool)
            or not isinstance(value, int | np.integer)
            or not (0 <= value < num)
        ):
            raise ConfigError(f"reset option map_index must be an int in [0, {num}); got {value!r}")
        return int(value)

    def _start_cell(
        self, options: Mapping[str, Any], rng: np.random.Generator, map_index: int, seed: int
    ) -> IntArray:
        w = self.world
        if "start" in options:
            return np.asarray(options["start"], dtype=np.int64).reshape(2)  # world validates
        if self.config.start_mode == "aoi":
            cells = self._aoi_candidates()[map_index]
            if cells.size:
                row, col = divmod(int(cells[rng.integers(cells.size)]), w.width)
                return np.array([row, col], dtype=np.int64)
        return w.start_cells(np.array([seed]))[0]

    def _aoi_candidates(self) -> list[IntArray]:
        """Per map, the flat indices of flyable cells whose detector value is AoI."""
        if self._aoi_cells is None:
            w = self.world
            thr = w.config.aoi_threshold
            self._aoi_cells = [
                np.flatnonzero(fly & (d > thr))
                for fly, d in zip(w.flyable, w.detector, strict=True)
            ]
        return self._aoi_cells

    def _warm_up(self, missions: IntArray, rngs: Sequence[np.random.Generator]) -> None:
        """Fly each listed mission a persistent random walk; the others hold still."""
        w, c = self.world, self.config
        lengths = np.array([rng.integers(c.warmup_max_steps + 1) for rng in rngs])
        horizon = int(lengths.max())
        plans = np.full((missions.size, horizon), int(Action.HOVER), dtype=np.int64)
        for j, rng in enumerate(rngs):
            n = int(lengths[j])
            moves = rng.integers(4, size=n)
            keep = rng.random(n) < c.warmup_persistence
            keep[:1] = False
            last = np.maximum.accumulate(np.where(keep, 0, np.arange(n)))
            plans[j, :n] = moves[last]
        actions = np.full(w.num_missions, int(Action.HOVER), dtype=np.int64)
        for t in range(horizon):
            flying = lengths > t
            hold = np.setdiff1d(np.arange(w.num_missions), missions[flying])
            actions[missions] = plans[:, t]
            step_world(w, actions, hold)
