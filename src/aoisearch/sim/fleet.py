"""Several drones per mission: a :class:`FleetWorld` of M missions x K drones over shared maps.

The drone is the batch axis. Every per-row array of :class:`~aoisearch.sim.World` (position,
steps and budget, visits, ego window, target region, ...) holds one row per drone, the K drones of
mission i in rows ``i*K .. i*K + K-1`` (:attr:`FleetWorld.mission_of`). So every World method, the
observations and every single-drone policy work per drone unchanged.

Map knowledge is the mission's, shared by its drones (centralised knowledge): the imaged mask
``seen``, the allocentric map ``known`` (M), the per-region imaged/AoI counts, ``aoi_mass`` and
``imaged_count`` (and their history) are the same in the K rows of a mission. The world's own
kernels keep them equal: a drone's footprint is written into every row of its mission, and a cell
is new for the first drone (in row order) that images it. Storing the shared knowledge once per
drone row costs K times the memory of one row per mission, and saves a gather in every per-row
reader (observations, planners); with K = 1 a FleetWorld is a World, bit for bit.

All drones of a mission move at once, one action each per step (wall-clock steps: a mission's
step t is every drone's step t); each drone has the world's budget of ``budget_steps`` actions.
Drones may share a cell by default; with ``share_cells=False`` a move onto a cell another drone of
the mission holds is a hover (drones move in row order: a drone that already moved holds its new
cell). :attr:`FleetWorld.overlap` counts the cells imaged by more than one drone of a mission.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.errors import ConfigError
from aoisearch.sim import flight
from aoisearch.sim.config import WorldConfig
from aoisearch.sim.world import MapLike, World
from aoisearch.types import BoolArray, Float64Array, FloatArray, IntArray

MAX_DRONES = 127
"""The most drones per mission (the per-cell first imager is an int8)."""


def check_drones(drones: object) -> int:
    """K, the drones per mission, as an int; refuse anything but an integer in [1, 127]."""
    if (
        isinstance(drones, bool)
        or not isinstance(drones, int | np.integer)
        or not 1 <= drones <= MAX_DRONES
    ):
        raise ConfigError(
            f"drones per mission must be an integer in [1, {MAX_DRONES}]; got {drones!r}"
        )
    return int(drones)


class FleetWorld(World):
    """M missions of K drones each over a shared stack of maps, stepped at once.

    Args:
        maps: the maps the missions fly over.
        num_missions: M, the number of missions.
        config: the world's parameters (each drone's budget is ``budget_steps``).
        drones: K, the drones per mission (1: the single-drone world).
        share_cells: whether drones of a mission may stand on one cell (else a blocked move).

    The inherited ``num_missions`` counts rows (drones, M x K): every per-row array and method
    of :class:`World` is per drone. :attr:`missions` is M; :attr:`drones` is K.
    """

    def __init__(
        self,
        maps: Sequence[MapLike],
        num_missions: int,
        config: WorldConfig | None = None,
        *,
        drones: int = 1,
        share_cells: bool = True,
    ) -> None:
        self.drones = check_drones(drones)
        if not isinstance(num_missions, int | np.integer) or num_missions < 1:
            raise ConfigError(f"num_missions must be a positive integer, got {num_missions!r}")
        self.missions = int(num_missions)
        super().__init__(maps, self.missions * self.drones, config)
        K, M = self.drones, self.missions
        self._first = np.arange(M + 1, dtype=np.int64) * K
        self._every_mission = np.arange(M, dtype=np.int64)
        self.share_cells = bool(share_cells)
        self._owner = np.zeros((M, self.height, self.width), dtype=np.int8)
        self._overlap = np.zeros(M, dtype=np.int64)
        self.mission_of = np.repeat(np.arange(M, dtype=np.int64), K)
        """(M*K,) the mission of each drone row."""
        self.drone_index = np.tile(np.arange(K, dtype=np.int64), M)
        """(M*K,) each row's drone number within its mission (0..K-1)."""
        self.lead = self._first[:-1].copy()
        """(M,) the first row of each mission (where mission-level values are read)."""

    # ------------------------------------------------------------------ reset
    def rows_of(self, missions: ArrayLike) -> IntArray:
        """(len(missions) * K,) the drone rows of the listed missions, mission by mission."""
        idx = np.asarray(missions, dtype=np.int64).reshape(-1)
        return (idx[:, None] * self.drones + np.arange(self.drones)).reshape(-1)

    def fleet_start_cells(self, seeds: IntArray, maps: IntArray) -> IntArray:
        """(len(seeds) * K, 2) distinct start cells, K per mission, drawn from its seed.

        Drone 0 starts where the single-drone world's mission would (the seeded draw of
        :meth:`World.start_cells`, moved to the nearest flyable cell); drones 1..K-1 at distinct
        flyable cells of the start box, drawn from a second stream of the same seed.

        Raises:
            ConfigError: a map has fewer flyable cells in the start box than drones.
        """
        first = flight.nearest_flyable(self.flyable, maps, self.start_cells(seeds))
        K = self.drones
        out = np.empty((len(seeds), K, 2), dtype=np.int64)
        out[:, 0] = first
        if K == 1:
            return out.reshape(-1, 2)
        r0, r1, c0, c1 = self.start_box
        for n, (seed, m) in enumerate(zip(seeds, maps, strict=True)):
            box = np.argwhere(self.flyable[m, r0 : r1 + 1, c0 : c1 + 1]) + np.array([r0, c0])
            pool = box[np.any(box != first[n], axis=1)]
            if len(pool) < K - 1:
                self._too_few_start_cells(int(m), len(pool) + 1)
            rng = np.random.default_rng([int(seed), 1])
            out[n, 1:] = pool[rng.choice(len(pool), K - 1, replace=False)]
        return out.reshape(-1, 2)

    def start_box_cells(self) -> IntArray:
        """(num_maps,) flyable cells of the start box on each map (the default starts' pool)."""
        r0, r1, c0, c1 = self.start_box
        return self.flyable[:, r0 : r1 + 1, c0 : c1 + 1].sum(axis=(1, 2)).astype(np.int64)

    def check_start_box(self) -> None:
        """Refuse maps whose start box cannot hold K distinct default starts.

        Raises:
            ConfigError: a map with fewer flyable start-box cells than drones.
        """
        counts = self.start_box_cells()
        short = np.flatnonzero(counts < self.drones)
        if short.size:
            self._too_few_start_cells(int(short[0]), int(counts[short[0]]))

    def _too_few_start_cells(self, map_index: int, cells: int) -> None:
        r0, r1, c0, c1 = self.start_box
        K = self.drones
        raise ConfigError(
            f"{K} drones need {K} distinct start cells, but map {map_index} has only {cells} "
            f"flyable cells in the start box rows [{r0}, {r1}] x cols [{c0}, {c1}]; fly fewer "
            "drones or widen WorldConfig.start_low / start_high"
        )

    def reset(
        self,
        seeds: ArrayLike,
        map_indices: ArrayLike | None = None,
        *,
        missions: ArrayLike | None = None,
        starts: ArrayLike | None = None,
        homes: ArrayLike | None = None,
    ) -> None:
        """(Re)start missions (all their drones): all of them, or those listed in ``missions``.

        Args:
            seeds: one seed per (listed) mission; it fixes the start cells.
            map_indices: the map of each (listed) mission; default mission i -> map i % num_maps.
            missions: indices of the missions to reset; default all.
            starts: explicit start cells, (listed missions, K, 2); default
                :meth:`fleet_start_cells`.
            homes: explicit home cells, one per drone (listed missions, K, 2); default the
                map's home, else each drone's start (:mod:`aoisearch.sim.battery`).
        """
        M, K = self.missions, self.drones
        idx = (
            np.arange(M, dtype=np.int64)
            if missions is None
            else np.asarray(missions, dtype=np.int64).reshape(-1)
        )
        if idx.size and (idx.min() < 0 or idx.max() >= M):
            raise ConfigError(f"mission indices must lie in [0, {M}); got {idx}")
        seeds_arr = np.broadcast_to(np.asarray(seeds, dtype=np.int64), idx.shape).copy()
        if map_indices is None:
            maps = idx % self.num_maps
        else:
            maps = np.broadcast_to(np.asarray(map_indices, dtype=np.int64), idx.shape).copy()
        if maps.size and (maps.min() < 0 or maps.max() >= self.num_maps):
            raise ConfigError(f"map indices must lie in [0, {self.num_maps}); got {maps}")
        row_maps = np.repeat(maps, K)
        if starts is None:
            start_arr = self.fleet_start_cells(seeds_arr, maps)
        else:
            given = np.asarray(starts, dtype=np.int64)
            if given.shape != (idx.size, K, 2):
                raise ConfigError(
                    f"starts must hold one (row, col) per drone: shape ({idx.size}, {K}, 2) for "
                    f"{idx.size} missions of {K} drones; got {given.shape}"
                )
            start_arr = given.reshape(-1, 2)
            ok = flight.cells_flyable(self.flyable, row_maps, start_arr)
            if not ok.all():
                r0, r1, c0, c1 = self.allowed_box
                raise ConfigError(
                    f"start cells must be flyable: in [{r0}, {r1}] x [{c0}, {c1}] so the "
                    f"footprint stays on the map, and outside no-fly zones; "
                    f"got {start_arr[~ok].tolist()}"
                )
            if not self.share_cells:
                for n, cells in enumerate(given):
                    if len(np.unique(cells, axis=0)) < K:
                        raise ConfigError(
                            f"mission {int(idx[n])}: drones may not share a cell "
                            f"(share_cells=False), but two start on one; got {cells.tolist()}"
                        )
        rows = self.rows_of(idx)
        home_arr = None if homes is None else np.asarray(homes, dtype=np.int64).reshape(-1, 2)
        self._start(idx, rows, np.repeat(seeds_arr, K), row_maps, start_arr, home_arr)

    # ------------------------------------------------------------------ mission-level values
    @property
    def overlap(self) -> IntArray:
        """(M,) cells imaged by more than one drone of each mission."""
        return self._overlap

    @property
    def overlap_fraction(self) -> Float64Array:
        """(M,) cells imaged by more than one drone / cells imaged, per mission."""
        imaged = self.imaged_count[self.lead]
        return np.divide(
            self._overlap, imaged, out=np.zeros(self.missions), where=imaged > 0
        ).astype(np.float64)

    @property
    def mission_coverage(self) -> Float64Array:
        """(M,) AoI coverage of each mission (all its drones together)."""
        return self.aoi_coverage[self.lead]

    @property
    def mission_done(self) -> BoolArray:
        """(M,) every drone of the mission has spent its budget."""
        return np.asarray(self.done.reshape(self.missions, self.drones).all(axis=1))

    @property
    def mission_steps(self) -> IntArray:
        """(M,) wall-clock steps of each mission (all drones move at once)."""
        return self.steps.reshape(self.missions, self.drones).max(axis=1)

    @property
    def drone_steps(self) -> IntArray:
        """(M,) actions taken by all drones of each mission together."""
        return self.steps.reshape(self.missions, self.drones).sum(axis=1)

    @property
    def curve_rows(self) -> IntArray:
        """(M,) the row each mission's AoI and imaged-area curves are read from: the drone that
        flew the most steps (the first of them on a tie; the lead without return-to-home).

        Every step a drone of the mission flies writes the mission's values into all its rows,
        and a drone that lands holds its own row at its landing values to the end of the budget
        (``WorldConfig.return_home``). So the drone that stopped last carries the mission's
        whole curve, while an earlier lander's row ends at its own landing.
        """
        steps = self.steps.reshape(self.missions, self.drones)
        return self.lead + np.argmax(steps, axis=1)

    def mission_history(self, mission: int) -> dict[str, FloatArray]:
        """Per-step AoI coverage and imaged area of one mission (all drones), steps 0..t."""
        if not self.config.record_history:
            raise ConfigError("this world was built with WorldConfig.record_history = False")
        b = int(self.curve_rows[mission])
        t = int(self.mission_steps[mission]) + 1
        return {
            "aoi_coverage": self.hist_aoi[b, :t].copy(),
            "imaged_area": self.hist_imaged[b, :t].copy(),
        }
