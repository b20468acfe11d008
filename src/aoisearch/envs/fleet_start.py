"""What a task needs to run over K drones per mission: the world, the fleet's starts, its view.

A task (:mod:`aoisearch.envs.task`) built with ``drones=K`` flies a
:class:`~aoisearch.sim.fleet.FleetWorld`, whose rows are drones (K per mission, mission knowledge
shared), so the task's per-row rules (legs, rewards, observations) apply per drone unchanged.
Three things differ, and live here:

- :func:`build_world` makes the FleetWorld (or the single-drone World without ``drones``);
- :class:`FleetStarter` starts whole missions: a mission starts anew with all its drones, from
  the generator of its first listed row (the single-drone
  :class:`~aoisearch.envs.task.MissionStarter` starts one row at a time);
- :func:`select_regions`: the drones of a mission starting navigation legs together choose their
  target regions in drone order, each skipping the regions the drones before it chose;
- :func:`update_fleet_view` keeps Mission-v1's global view the mission's: a cell one drone
  images is imaged for every drone of its mission.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numba as nb
import numpy as np

from aoisearch.envs.config import ExploitEnvConfig, NavigateEnvConfig, StartConfig
from aoisearch.envs.kernels import FLOWN, IMAGED, KNOWN
from aoisearch.envs.rewards import LegReward, Shaping
from aoisearch.envs.task import MapsArg, MissionStarter, resolve_maps
from aoisearch.errors import ConfigError
from aoisearch.sim import SelectorConfig, World, WorldConfig
from aoisearch.sim.fleet import FleetWorld
from aoisearch.sim.handover import LegTracker
from aoisearch.sim.selector import best_regions
from aoisearch.sim.world import MapLike
from aoisearch.types import BoolArray, IntArray


def build_world(
    maps: Sequence[MapLike],
    num_missions: int,
    config: WorldConfig,
    drones: int | None,
    share_cells: bool,
) -> World:
    """A FleetWorld of ``num_missions`` x ``drones`` rows, or a World without ``drones``."""
    if drones is None:
        if not share_cells:
            raise ConfigError("share_cells=False needs several drones per mission (drones=K)")
        return World(maps, num_missions, config)
    return FleetWorld(maps, num_missions, config, drones=drones, share_cells=share_cells)


def build_starter(world: World, config: StartConfig) -> MissionStarter:
    """The starter of ``world``: a :class:`FleetStarter` over a FleetWorld."""
    if isinstance(world, FleetWorld):
        return FleetStarter(world, config)
    return MissionStarter(world, config)


def build_leg_task(
    config: NavigateEnvConfig | ExploitEnvConfig,
    maps: MapsArg,
    num_missions: int,
    shaping: Shaping | None,
    drones: int | None,
    share_cells: bool,
) -> tuple[LegReward, World, MissionStarter, LegTracker]:
    """What a leg task (Navigate, Exploit) is built of: its reward, world, starter and legs
    (one leg an episode, one per drone row)."""
    reward = LegReward(config.reward, config.reward_source, shaping=shaping)
    maps_ = resolve_maps(maps, config.maps)
    world = build_world(maps_, num_missions, config.resolved_world, drones, share_cells)
    starter = build_starter(world, config.start)
    legs = LegTracker(world.num_missions, config.handover, config.selector)
    return reward, world, starter, legs


def fleet_rows(world: World) -> IntArray | None:
    """(missions + 1,) the first drone row of each mission of a FleetWorld; None for a World."""
    if not isinstance(world, FleetWorld):
        return None
    return np.arange(world.missions + 1, dtype=np.int64) * world.drones


def select_regions(
    world: World, rows: IntArray, selector: SelectorConfig, exclude_current: bool
) -> IntArray:
    """(len(rows),) the selector's target region (paper Eq. 5) for each listed drone row.

    Over a fleet the listed drones of a mission choose in drone order, each skipping the
    regions the drones before it chose (the selector's ``held``; all regions again once every
    one is taken), so K drones starting legs together fly to K regions; a World (or K = 1)
    is :func:`~aoisearch.sim.selector.best_regions` itself.
    """
    if not isinstance(world, FleetWorld) or world.drones == 1:
        return best_regions(world, rows, selector, exclude_current)
    out = np.empty(rows.size, dtype=np.int64)
    chosen = np.zeros((world.missions, world.segmentation.num_regions), dtype=np.bool_)
    order, mission = world.drone_index[rows], world.mission_of[rows]
    for k in range(world.drones):
        pick = np.flatnonzero(order == k)
        if pick.size:
            held = chosen[mission[pick]]
            out[pick] = best_regions(world, rows[pick], selector, exclude_current, held=held)
            chosen[mission[pick], out[pick]] = True
    return out


class FleetStarter(MissionStarter):
    """Starts the missions of a :class:`~aoisearch.sim.fleet.FleetWorld`, all drones at once.

    :meth:`begin` takes drone rows, as a task passes them, and every listed mission must list all
    of its rows. A mission starts anew when the reset of its first listed row is seeded, the
    options ask for it, knowledge is not carried, it never ran or *any* of its drones has spent
    its budget (so an episode always begins with every drone). Its map, seed and start cells are
    drawn from the generator of its first listed row, as the single-drone starter draws them:
    with K = 1 both give the same mission, bit for bit.

    Start cells: ``start_mode='default'`` the world's seeded fleet starts
    (:meth:`FleetWorld.fleet_start_cells`); ``'aoi'`` K distinct AoI cells drawn one after the
    other (the seeded starts where a map has fewer than K); the reset option ``start`` gives one
    (row, col) per drone, shape (K, 2) ((2,) also for K = 1). A warm-up flies each drone its own
    random walk.

    Raises:
        ConfigError: a map whose start box holds fewer flyable cells than drones (at
            construction: every default start needs them).
    """

    world: FleetWorld

    def __init__(self, world: FleetWorld, config: StartConfig) -> None:
        super().__init__(world, config)
        world.check_start_box()

    def begin(
        self,
        missions: IntArray,
        rngs: Sequence[np.random.Generator],
        seeded: BoolArray,
        options: Mapping[str, Any],
    ) -> IntArray:
        """Start new missions where needed; return the rows of those that were started.

        Args:
            missions: (n,) the drone rows to begin, whole missions (the name is the protocol's:
                a task's missions are the world's rows).
            rngs: one generator per listed row.
            seeded: (n,) the reset of each listed row was seeded.
            options: the reset options (checked by the task).
        """
        w, K = self.world, self.world.drones
        rows = np.asarray(missions, dtype=np.int64)
        fleet, first = np.unique(w.mission_of[rows], return_index=True)
        if rows.size != fleet.size * K or not np.isin(w.rows_of(fleet), rows).all():
            raise ConfigError(
                f"a fleet mission starts with all its {K} drones: list every row of each "
                f"mission; got rows {rows.tolist()}"
            )
        every = w.rows_of(fleet).reshape(fleet.size, K)
        ran = np.asarray(self.started[every].all(axis=1))  # every drone of the mission ran
        spent = np.asarray(w.done[every].any(axis=1))  # a drone of it is spent
        picked = self._new_ones(seeded[first], ran, spent, options)
        if picked.size == 0:
            return picked
        fresh = fleet[picked]
        first_rngs = [rngs[int(first[i])] for i in picked]
        maps, seeds, starts = self._draw(first_rngs, options, self._fleet_starts)
        w.reset(seeds, maps, missions=fresh, starts=starts)
        started = w.rows_of(fresh)
        self.started[started] = True
        if self.config.warmup_max_steps > 0:
            self._warm_up(started, [rng for rng in first_rngs for _ in range(K)])
        return started

    def _fleet_starts(
        self, options: Mapping[str, Any], rng: np.random.Generator, map_index: int, seed: int
    ) -> IntArray:
        """(K, 2) the start cells of one mission's drones."""
        w, K = self.world, self.world.drones
        if "start" in options:
            cells = np.asarray(options["start"])
            if cells.size != 2 * K or cells.dtype.kind not in "iu":
                raise ConfigError(
                    f"reset option start must hold one integer (row, col) per drone, shape "
                    f"({K}, 2); got {options['start']!r}"
                )
            return cells.astype(np.int64).reshape(K, 2)  # the world validates the cells
        if self.config.start_mode == "aoi":
            cells = self._aoi_candidates()[map_index]
            if cells.size >= K:
                picked: list[int] = []
                while len(picked) < K:  # the single starter's draw for drone 0, then distinct
                    cell = int(cells[rng.integers(cells.size)])
                    if cell not in picked:
                        picked.append(cell)
                return np.stack(np.divmod(np.array(picked), w.width), axis=1).astype(np.int64)
        return w.fleet_start_cells(np.array([seed]), np.array([map_index]))


@nb.njit(cache=True, nogil=True)
def update_fleet_view(
    first, s, block, pos_before, pos, active, prev_visits, known, edges, inv_cells, view
):  # fmt: skip  # pragma: no cover - jitted
    """:func:`aoisearch.envs.kernels.update_view` over fleets: drone rows ``first[i] ..
    first[i+1]-1`` of mission i share what any of them images.

    A cell a step images for the first time lies on the leading edge of a drone that moved and
    was not imaged before the step (``edges``, snapshot before the step); the union of those
    edges over the mission's drones, each cell once, is added to the known and imaged channels
    of every drone row of the mission (held ones too). The flown channel stays per drone.
    """
    side = 2 * s + 1
    for i in range(first.shape[0] - 1):
        b0 = first[i]
        b1 = first[i + 1]
        cells = np.empty((b1 - b0) * side, dtype=np.int64)
        n = 0
        for b in range(b0, b1):
            if not active[b]:
                continue
            r = pos[b, 0]
            c = pos[b, 1]
            if prev_visits[b] == 0:
                view[b, FLOWN, r // block, c // block] += inv_cells[r // block, c // block]
            dr = r - pos_before[b, 0]
            dc = c - pos_before[b, 1]
            if dr == 0 and dc == 0:
                continue  # a hover or a blocked move images nothing new
            for j in range(side):
                if edges[b, j]:
                    continue
                rr = r + dr * s + (j - s) * (dr == 0)
                cc = c + dc * s + (j - s) * (dc == 0)
                flat = rr * known.shape[2] + cc
                fresh = True
                for q in range(n):
                    if cells[q] == flat:
                        fresh = False
                        break
                if fresh:
                    cells[n] = flat
                    n += 1
        for q in range(n):
            rr = cells[q] // known.shape[2]
            cc = cells[q] % known.shape[2]
            br = rr // block
            bc = cc // block
            w = inv_cells[br, bc]
            for b in range(b0, b1):
                view[b, KNOWN, br, bc] += known[b, rr, cc] * w
                view[b, IMAGED, br, bc] += w
