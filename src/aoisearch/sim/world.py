"""The batched world: B search missions over H x W maps, stepped together from a (B,) action array.

One :class:`World` holds every mission's state as arrays whose first axis is the mission; the
Gymnasium environments are views over it, never a second copy of the dynamics (STYLE.md).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.sim import battery, flight, kernels, observe_kernels, paths
from aoisearch.sim.config import SelectorConfig, WorldConfig
from aoisearch.sim.constants import NUM_ACTIONS, EgoMode
from aoisearch.sim.regions import measured_features, region_features, region_scores, segment
from aoisearch.types import BoolArray, Float64Array, FloatArray, Int32Array, IntArray


class MapLike(Protocol):
    """Anything with a ground-truth and a detector grid (e.g. ``aoisearch.scenario.AoiMap``)."""

    @property
    def truth(self) -> np.ndarray:
        """(H, W) ground-truth AoI values in [0, 1]."""
        ...

    @property
    def detector(self) -> np.ndarray:
        """(H, W) what the drone's detector reports, in [0, 1]."""
        ...


@dataclass(frozen=True)
class StepInfo:
    """What happened in one step, per mission (arrays are the world's buffers: copy to keep)."""

    active: BoolArray  # (B,) the mission was not done before this step (it acted)
    moved: BoolArray  # (B,) the drone changed cell (False: hover or a blocked move)
    prev_visits: IntArray  # (B,) visits of the new cell before this step (0: a new cell)
    cell_value: FloatArray  # (B,) detector value p of the drone's new cell
    new_cells: IntArray  # (B,) cells imaged for the first time this step
    new_truth: Float64Array  # (B,) ground-truth AoI mass imaged for the first time
    new_detector: Float64Array  # (B,) detector mass imaged for the first time
    reached_target: BoolArray  # (B,) the local target T_L is inside the camera footprint
    in_target_region: BoolArray  # (B,) the drone stands in its target region
    done: BoolArray  # (B,) the budget is spent, or the drone landed home (return_home)


@dataclass(frozen=True)
class Observation:
    """Observations of both sub-policies for the whole batch (the world's buffers: copy to keep)."""

    state: FloatArray  # (B, (2s+1)^2 + 6): o_t, V(left, right, top, bottom), (d_row, d_col) to T_L
    ego: FloatArray  # (B, (2s+1)^2, (2s+1)^2) egocentric map m_t with T_L (and drone) marked


def _read_only_views(obs: Observation) -> Observation:
    views = [obs.state.view(), obs.ego.view()]
    for view in views:
        view.flags.writeable = False
    return Observation(state=views[0], ego=views[1])


def _as_stack(arrays: Sequence[np.ndarray], name: str) -> FloatArray:
    stack = np.ascontiguousarray(np.stack([np.asarray(a) for a in arrays]), dtype=np.float32)
    if stack.ndim != 3:
        raise MapFormatError(f"{name} maps must be 2-D grids; got a stack of shape {stack.shape}")
    if not np.isfinite(stack).all():
        raise MapFormatError(f"{name} maps hold NaN or infinite values; clean them first")
    if stack.min() < 0.0 or stack.max() > 1.0:
        raise MapFormatError(
            f"{name} maps hold values in [{stack.min():g}, {stack.max():g}]; expected [0, 1]"
        )
    return stack


PARALLEL_MIN_MISSIONS = 128
"""Smaller batches run the kernels' serial twins (:data:`aoisearch.sim.kernels.SERIAL`): a
parallel region costs more than it saves there, and far more when the cores are shared with other
processes. No thread count is changed either way."""


class World:
    """B missions over a shared stack of maps, stepped at once.

    Args:
        maps: the maps the missions fly over (objects with ``truth`` and ``detector`` H x W grids).
        num_missions: B.
        config: the world's parameters.

    Each mission flies over ``map_index[b]``; :meth:`reset` sets it, with the mission's seed.
    """

    def __init__(
        self, maps: Sequence[MapLike], num_missions: int, config: WorldConfig | None = None
    ) -> None:
        self.config = config if config is not None else WorldConfig()
        if len(maps) == 0:
            raise MapFormatError("the world needs at least one map; got an empty list")
        if not isinstance(num_missions, int | np.integer) or num_missions < 1:
            raise ConfigError(f"num_missions must be a positive integer, got {num_missions!r}")
        shapes = {np.shape(m.truth) for m in maps} | {np.shape(m.detector) for m in maps}
        if len(shapes) != 1:
            raise MapFormatError(f"all maps must share one shape; got {sorted(shapes)}")
        self.truth = _as_stack([m.truth for m in maps], "truth")
        self.detector = _as_stack([m.detector for m in maps], "detector")
        num_maps, height, width = self.truth.shape
        side = self.config.footprint_side
        if height < side or width < side:
            raise MapFormatError(
                f"maps of {height} x {width} cells are smaller than the {side} x {side} camera "
                "footprint; use larger maps or a smaller WorldConfig.camera_half_size"
            )
        self.num_missions = int(num_missions)
        self.height, self.width = height, width
        self.segmentation = segment(height, width, self.config.region_rows, self.config.region_cols)
        s = self.config.camera_half_size
        layers = [getattr(m, "nofly", None) for m in maps]
        nofly = (
            None
            if all(z is None for z in layers)
            else np.stack([np.zeros((height, width), bool) if z is None else z for z in layers])
        )
        flyable = flight.flyable_masks(height, width, s, nofly)
        self.flyable = np.ascontiguousarray(np.broadcast_to(flyable, self.truth.shape))
        """(M, H, W) cells a drone may stand on (:mod:`aoisearch.sim.flight`)."""
        flight.check_maps_flyable(self.flyable)
        self.zoned = flight.has_zones(self.flyable, s)
        """(M,) maps whose flyable area has no-fly zones (paths there are searched)."""
        self.imageable = np.stack([flight.imageable_cells(f, s) for f in self.flyable])
        """(M, H, W) cells some flyable cell's footprint covers (all of them without zones)."""
        self.nofly = self.flyable != flight.allowed_area(height, width, s)[None]
        """(M, H, W) no-fly cells of the allowed area (marked in m_t)."""
        self.aoi_total = self.truth.reshape(num_maps, -1).sum(axis=1, dtype=np.float64)
        self.map_homes = battery.map_homes(maps, self.flyable)
        """(M, 2) the home cell each map names, (-1, -1) where it names none (the start)."""
        self._allocate()

    # ------------------------------------------------------------------ state
    def _allocate(self) -> None:
        B, H, W = self.num_missions, self.height, self.width
        N = self.segmentation.num_regions
        self.map_index = np.zeros(B, dtype=np.int64)  # (B,) map each mission flies over
        self.seeds = np.zeros(B, dtype=np.int64)  # (B,) seed of each mission
        self.pos = np.zeros((B, 2), dtype=np.int64)  # (B, 2) drone cell (row, col)
        self.steps = np.zeros(B, dtype=np.int64)  # (B,) actions taken
        self.done = np.ones(B, dtype=np.bool_)  # (B,) budget spent or landed (True until reset)
        self.seen = np.zeros((B, H, W), dtype=np.bool_)  # (B, H, W) ever inside the footprint
        self.visits = np.zeros((B, H, W), dtype=np.uint16)  # (B, H, W) times stood on (saturating)
        self.known = np.zeros((B, H, W), dtype=np.float32)  # (B, H, W) allocentric map M
        self.region_flown = np.zeros((B, N), dtype=np.int64)  # (B, N) flown cells per region
        self.region_imaged = np.zeros((B, N), dtype=np.int64)  # (B, N) imaged cells per region
        self.region_aoi_seen = np.zeros((B, N), dtype=np.int64)  # (B, N) imaged AoI cells
        self.aoi_mass = np.zeros(B, dtype=np.float64)  # (B,) truth mass ever imaged
        self.imaged_count = np.zeros(B, dtype=np.int64)  # (B,) cells ever imaged
        self.flown_count = np.zeros(B, dtype=np.int64)  # (B,) cells ever stood on
        self.ego_center = np.zeros((B, 2), dtype=np.int64)  # (B, 2) centre of m_t
        self.local_target = np.zeros((B, 2), dtype=np.int64)  # (B, 2) T_L (row, col)
        self.target_region = np.zeros(B, dtype=np.int64)  # (B,) target region index
        self.ego_mode = np.full(B, int(EgoMode.FOLLOW), dtype=np.int64)  # (B,) EgoMode
        self._path_target = np.full((B, 2), -1, dtype=np.int64)  # (B, 2) target of a cached field
        self._path_fields: Int32Array | None = None  # (B, H, W) fields of those targets (lazy)
        self.unreachable = np.zeros(B, dtype=np.bool_)  # (B,) last step_towards had no path
        self._home = battery.HomeState(B)  # home (B, 2), landed (B,), returning (B,), fields
        self._warned: set[tuple[int, int, int]] = set()  # (map, row, col) starts warned about
        T = self.config.budget_steps + 1 if self.config.record_history else 1
        self.hist_aoi = np.zeros((B, T), dtype=np.float32)  # (B, T+1) AoI coverage per step
        self.hist_flown = np.zeros((B, T), dtype=np.float32)  # (B, T+1) flown coverage
        self.hist_imaged = np.zeros((B, T), dtype=np.float32)  # (B, T+1) imaged area
        self._out = StepInfo(
            active=np.zeros(B, dtype=np.bool_),
            moved=np.zeros(B, dtype=np.bool_),
            prev_visits=np.zeros(B, dtype=np.int64),
            cell_value=np.zeros(B, dtype=np.float32),
            new_cells=np.zeros(B, dtype=np.int64),
            new_truth=np.zeros(B, dtype=np.float64),
            new_detector=np.zeros(B, dtype=np.float64),
            reached_target=np.zeros(B, dtype=np.bool_),
            in_target_region=np.zeros(B, dtype=np.bool_),
            done=self.done,
        )
        self._all = np.arange(B, dtype=np.int64)  # (B,) every mission (observe's default)
        E = self.config.ego_side
        self._obs = Observation(
            state=np.zeros((B, self.config.state_size), dtype=np.float32),
            ego=np.zeros((B, E, E), dtype=np.float32),
        )
        # what row b of _obs shows (observe() brings it up to date instead of rewriting it)
        self._last_valid = np.zeros(B, dtype=np.bool_)  # (B,) row b holds mission b's last obs
        self._last_steps = np.zeros(B, dtype=np.int64)  # (B,) its step count then
        self._last_pos = np.zeros((B, 2), dtype=np.int64)  # (B, 2) the drone cell then
        self._last_center = np.zeros((B, 2), dtype=np.int64)  # (B, 2) the centre of m_t then
        self._last_target = np.zeros((B, 2), dtype=np.int64)  # (B, 2) T_L then
        self._obs_view = _read_only_views(self._obs)  # what observe() hands out
        # one drone per mission: row b is mission b (a FleetWorld groups K rows, sim/fleet.py)
        self._first = np.arange(B + 1, dtype=np.int64)  # (missions + 1,) first row of each
        self._every_mission = np.arange(B, dtype=np.int64)  # 0 .. missions - 1, made once
        self.share_cells = True  # drones of a mission may stand on one cell
        self._owner = np.zeros((0, 1, 1), dtype=np.int8)  # first drone to image a cell (fleet)
        self._overlap = np.zeros(0, dtype=np.int64)  # cells imaged by two drones (fleet)

    def __setattr__(self, name: str, value: Any) -> None:
        # the step kernel's arguments are gathered once (45 lookups cost 2 us at B = 1): any
        # attribute bound anew (a new config, region grid, array) drops them
        object.__setattr__(self, name, value)
        self.__dict__.pop("_step_args", None)

    def __getstate__(self) -> dict[str, Any]:
        # views do not survive pickling as views: the unpickled world makes its own again
        state = self.__dict__.copy()
        del state["_obs_view"]
        state.pop("_step_args", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._obs_view = _read_only_views(self._obs)

    def _run(self, kernel: Any, *args: Any, work: int | None = None) -> None:
        """Call a kernel, or its serial twin for small batches (see PARALLEL_MIN_MISSIONS).

        ``work`` is the number of missions the call touches when it is not the whole batch.
        """
        if (self.num_missions if work is None else work) < PARALLEL_MIN_MISSIONS:
            kernel = kernels.SERIAL[kernel]
        kernel(*args)

    @property
    def num_maps(self) -> int:
        """Number of maps in the stack."""
        return int(self.truth.shape[0])

    @property
    def aoi_coverage(self) -> Float64Array:
        """(B,) truth mass ever inside the footprint / truth mass of the map (BRIEF §4)."""
        out = np.empty(self.num_missions)
        kernels.aoi_coverage(self.aoi_mass, self.aoi_total, self.map_index, out)
        return out

    @property
    def flown_coverage(self) -> Float64Array:
        """(B,) fraction of cells the drone has stood on."""
        return self.flown_count / float(self.height * self.width)

    @property
    def imaged_area(self) -> Float64Array:
        """(B,) fraction of cells ever inside the footprint."""
        return self.imaged_count / float(self.height * self.width)

    @property
    def current_region(self) -> IntArray:
        """(B,) the region each drone stands in."""
        return self.segmentation.region_id[self.pos[:, 0], self.pos[:, 1]].astype(np.int64)

    # ------------------------------------------------------------------ flight rules
    @property
    def allowed_box(self) -> tuple[int, int, int, int]:
        """(first row, last row, first col, last col) of the cells whose footprint fits."""
        return flight.allowed_box(self.height, self.width, self.config.camera_half_size)

    def _missions(self, missions: ArrayLike | None) -> IntArray:
        if missions is None:
            return np.arange(self.num_missions, dtype=np.int64)
        return np.asarray(missions, dtype=np.int64).reshape(-1)

    def action_mask(
        self, *, zoned_only: bool = False, missions: ArrayLike | None = None
    ) -> BoolArray:
        """(B, 5) the actions that move each drone onto a flyable cell; hover is always allowed.

        Args:
            zoned_only: allow every action on maps without no-fly zones (a move off the edge is
                a hover there, as ever), so policies trained before zones act as trained.
            missions: (K,) the missions to mask (row k is mission ``missions[k]``); default all.
        """
        idx = None if missions is None else self._missions(missions)
        maps = self.map_index if idx is None else self.map_index[idx]
        pos = self.pos if idx is None else self.pos[idx]
        if zoned_only:
            zoned = self.zoned[maps]
            mask = np.ones((maps.size, NUM_ACTIONS), dtype=np.bool_)
            if zoned.any():
                mask[zoned] = flight.action_mask(self.flyable, maps[zoned], pos[zoned])
            return mask
        return flight.action_mask(self.flyable, maps, pos)

    def is_flyable(self, cells: ArrayLike, missions: ArrayLike | None = None) -> BoolArray:
        """(K, ...) whether cells (K, ..., 2) are flyable on the maps of the listed missions."""
        idx = self._missions(missions)
        cells = np.asarray(cells, dtype=np.int64)
        lead = (idx.size,) + (1,) * (cells.ndim - 2)
        return flight.cells_flyable(self.flyable, self.map_index[idx].reshape(lead), cells)

    def nearest_flyable(self, cells: ArrayLike, missions: ArrayLike | None = None) -> IntArray:
        """(K, 2) each cell (K, 2), or the nearest flyable cell of its mission's map."""
        idx = self._missions(missions)
        return flight.nearest_flyable(self.flyable, self.map_index[idx], np.asarray(cells))

    def travel(self, cells: ArrayLike, missions: ArrayLike | None = None) -> IntArray:
        """(K, ...) shortest flyable path steps from each listed drone to ``cells`` (K, ..., 2)."""
        idx = self._missions(missions)
        slot, fields = self.travel_fields(idx)
        return flight.lookup_travel(slot, fields, self.pos[idx], np.asarray(cells))

    def distance_fields(self, sources: ArrayLike, missions: ArrayLike | None = None) -> Int32Array:
        """(K, H, W) flyable-path distance to each source (K, 2) on the listed missions' maps."""
        idx = self._missions(missions)
        return flight.distance_fields(self.flyable, self.map_index[idx], np.asarray(sources))

    def travel_fields(self, missions: ArrayLike) -> tuple[IntArray, Int32Array]:
        """Distance fields from the listed drones, searched only on maps with zones.

        Returns ``(slot, fields)``: ``fields[slot[k]]`` (H, W) is mission k's field when
        ``slot[k] >= 0``; ``slot[k] == -1`` means the map has no zones and the travel is the
        Manhattan distance (:func:`aoisearch.sim.paths.travel_at` reads either in a kernel,
        :func:`aoisearch.sim.flight.lookup_travel` in NumPy).
        """
        idx = self._missions(missions)
        zoned = self.zoned[self.map_index[idx]]
        slot = np.where(zoned, np.cumsum(zoned) - 1, -1).astype(np.int64)
        pick = idx[zoned]
        return slot, self.distance_fields(self.pos[pick], pick)

    def step_towards(self, targets: ArrayLike, *, rows_first: bool = True) -> IntArray:
        """(B,) one step of each drone along a shortest flyable path to its target (B, 2).

        On a map without zones this is the monotone staircase that closes the rows first (or the
        columns); a drone on its target, or with no path to it, hovers, and
        :attr:`unreachable` marks the latter (a planner should pick another target).
        """
        goal = np.asarray(targets, dtype=np.int64).reshape(self.num_missions, 2)
        actions = paths.staircase(self.pos, goal, rows_first)
        self.unreachable[:] = False
        zoned = np.flatnonzero(self.zoned[self.map_index] & ~self.done)
        if zoned.size:
            if self._path_fields is None:
                shape = (self.num_missions, self.height, self.width)
                self._path_fields = np.empty(shape, dtype=np.int32)
            at = (zoned, self.pos[zoned, 0], self.pos[zoned, 1])
            stale = np.any(self._path_target[zoned] != goal[zoned], axis=1)
            # a field searched up to the drone holds the path from every cell of it, not others
            stale |= self._path_fields[at] == paths.UNREACHABLE
            redo = zoned[stale]
            if redo.size:
                fields = np.empty((redo.size, self.height, self.width), dtype=np.int32)
                paths.path_fields(
                    self.flyable, self.map_index[redo], goal[redo], self.pos[redo], fields
                )
                self._path_fields[redo] = fields
                self._path_target[redo] = goal[redo]
            paths.steps_along(zoned, self._path_fields, self.pos, goal, rows_first, actions)
            self.unreachable[zoned] = self._path_fields[at] == paths.UNREACHABLE
        return actions

    # ------------------------------------------------------------------ home and battery
    @property
    def home(self) -> IntArray:
        """(B, 2) each drone's launch and landing cell (:mod:`aoisearch.sim.battery`)."""
        return self._home.home

    @property
    def landed(self) -> BoolArray:
        """(B,) drones that flew home and landed (``WorldConfig.return_home``): done there."""
        return self._home.landed

    @property
    def returning(self) -> BoolArray:
        """(B,) drones the last step (or :meth:`resolve_actions`) flew home by the rule."""
        return self._home.returning

    @property
    def remaining(self) -> IntArray:
        """(B,) budget steps each drone may still take."""
        return self.config.budget_steps - self.steps

    def steps_home(self, missions: ArrayLike | None = None) -> IntArray:
        """(K,) shortest flyable path from each listed drone to its home.

        On maps with zones it is read from the home fields searched at reset, which exist
        only with ``WorldConfig.return_home`` or an explicit home; else it is searched here.
        """
        idx = self._missions(missions)
        if self.config.return_home or not self.zoned.any():
            return self._home.steps_home(idx, self.pos, self.map_index, self.zoned)
        field = self.distance_fields(self.home[idx], idx)
        return field[np.arange(idx.size), self.pos[idx, 0], self.pos[idx, 1]].astype(np.int64)

    def resolve_actions(self, actions: ArrayLike) -> IntArray:
        """(B,) the actions :meth:`step` will fly for ``actions``: one step home where
        :func:`aoisearch.sim.battery.must_return` says so (with ``return_home``), else theirs.

        A caller that must know the move before it is made (a live mission's next waypoint)
        asks this; :attr:`returning` then marks the drones flown home.
        """
        return self._resolve(self.check_actions(actions)).copy()

    def _resolve(self, acts: IntArray) -> IntArray:
        if not self.config.return_home:
            return acts
        c = self.config
        return self._home.resolve(
            acts, self.done, self.steps, self.pos, self.map_index, self.zoned,
            c.budget_steps, c.reserve_steps,
        )  # fmt: skip

    # ------------------------------------------------------------------ reset
    @property
    def start_box(self) -> tuple[int, int, int, int]:
        """(first row, last row, first col, last col), inclusive, of the seeded start draw."""
        lo_r, hi_r, lo_c, hi_c = self.allowed_box
        low_r = min(max(self.config.start_low, lo_r), hi_r)
        high_r = min(max(self.config.start_high, low_r), hi_r)
        low_c = min(max(self.config.start_low, lo_c), hi_c)
        high_c = min(max(self.config.start_high, low_c), hi_c)
        return low_r, high_r, low_c, high_c

    def start_cells(self, seeds: IntArray) -> IntArray:
        """(len(seeds), 2) start cells drawn from each mission's own seed (BRIEF §2)."""
        low_r, high_r, low_c, high_c = self.start_box
        starts = np.empty((len(seeds), 2), dtype=np.int64)
        for i, seed in enumerate(seeds):
            rng = np.random.default_rng(int(seed))
            starts[i] = rng.integers([low_r, low_c], [high_r + 1, high_c + 1])
        return starts

    def reset(
        self,
        seeds: ArrayLike,
        map_indices: ArrayLike | None = None,
        *,
        missions: ArrayLike | None = None,
        starts: ArrayLike | None = None,
        homes: ArrayLike | None = None,
    ) -> None:
        """(Re)start missions: all of them, or those listed in ``missions``.

        Args:
            seeds: one seed per (listed) mission; it fixes the start cell.
            map_indices: the map of each (listed) mission; default mission i -> map i % num_maps.
            missions: indices of the missions to reset; default all.
            starts: explicit (row, col) start cells, overriding the seeded draw.
            homes: explicit (row, col) home cells; default the map's home, else the start.

        Raises:
            ConfigError: a start or home cell that is not flyable; a home that no flyable path
                joins to the start, or farther from it than the budget less the reserve.
        """
        idx = (
            np.arange(self.num_missions, dtype=np.int64)
            if missions is None
            else np.asarray(missions, dtype=np.int64).reshape(-1)
        )
        if idx.size and (idx.min() < 0 or idx.max() >= self.num_missions):
            raise ConfigError(f"mission indices must lie in [0, {self.num_missions}); got {idx}")
        seeds_arr = np.broadcast_to(np.asarray(seeds, dtype=np.int64), idx.shape).copy()
        if map_indices is None:
            maps = idx % self.num_maps
        else:
            maps = np.broadcast_to(np.asarray(map_indices, dtype=np.int64), idx.shape).copy()
        if maps.size and (maps.min() < 0 or maps.max() >= self.num_maps):
            raise ConfigError(f"map indices must lie in [0, {self.num_maps}); got {maps}")
        if starts is None:
            start_arr = flight.nearest_flyable(self.flyable, maps, self.start_cells(seeds_arr))
        else:
            start_arr = np.asarray(starts, dtype=np.int64).reshape(idx.size, 2)
            ok = flight.cells_flyable(self.flyable, maps, start_arr)
            if not ok.all():
                r0, r1, c0, c1 = self.allowed_box
                raise ConfigError(
                    f"start cells must be flyable: in [{r0}, {r1}] x [{c0}, {c1}] so the "
                    f"footprint stays on the map, and outside no-fly zones; "
                    f"got {start_arr[~ok].tolist()}"
                )
        self._start(idx, idx, seeds_arr, maps, start_arr, homes)

    def _start(
        self,
        missions: IntArray,
        rows: IntArray,
        seeds: IntArray,
        maps: IntArray,
        starts: IntArray,
        homes: ArrayLike | None = None,
    ) -> None:
        """Start the listed missions; ``rows`` are their drones' rows, with a seed, map, start
        (and home: default the map's, else the start)."""
        if homes is None:
            home_arr = np.where(self.map_homes[maps] >= 0, self.map_homes[maps], starts)
        else:
            home_arr = np.asarray(homes, dtype=np.int64).reshape(rows.size, 2)
        fields = None
        if self.config.return_home or homes is not None or (self.map_homes[maps] >= 0).any():
            c = self.config
            fields = self._home.check(
                self.flyable, self.zoned, maps, starts, home_arr, c.budget_steps, c.reserve_steps
            )
        self._path_target[rows] = -1
        self._last_valid[rows] = False
        self._check_reach(maps, starts)
        self._home.set(rows, maps, home_arr, self.zoned, (self.height, self.width), fields)
        self.seeds[rows] = seeds
        self.map_index[rows] = maps
        self.ego_mode[rows] = int(EgoMode.FOLLOW)
        self.target_region[rows] = self.segmentation.region_id[starts[:, 0], starts[:, 1]]
        c = self.config
        self._run(
            kernels.reset_kernel,
            missions, self._first, starts, self.map_index, self.flyable, c.camera_half_size,
            c.ego_half_size, self.truth, self.detector, self.segmentation.region_id,
            self.segmentation.centroids, c.aoi_threshold,
            self.pos, self.steps, self.done, self.seen, self.visits, self.known,
            self.region_flown, self.region_imaged, self.region_aoi_seen,
            self.aoi_mass, self.imaged_count, self.flown_count, self.aoi_total,
            self.ego_center, self.local_target, self.target_region,
            self.hist_aoi, self.hist_flown, self.hist_imaged, c.record_history,
            self._owner, self._overlap,
        )  # fmt: skip

    def _check_reach(self, maps: IntArray, starts: IntArray) -> None:
        """Warn when zones cut a start off from most of its map's AoI (legal, but dubious)."""
        zoned = np.flatnonzero(self.zoned[maps])
        if zoned.size == 0:
            return
        pairs = np.unique(np.column_stack([maps[zoned], starts[zoned]]), axis=0)
        shares = flight.imageable_share(
            self.flyable, self.truth, pairs[:, 0], pairs[:, 1:], self.config.camera_half_size
        )
        for (m, r, c), share in zip(pairs, shares, strict=True):
            if share < 0.5 and (m, r, c) not in self._warned:
                self._warned.add((m, r, c))
                warnings.warn(
                    f"map {m}: from the start ({r}, {c}) a drone can image only "
                    f"{100 * share:.0f} % of the AoI; no-fly zones cut the rest off",
                    UserWarning,
                    stacklevel=3,
                )

    # ------------------------------------------------------------------ step
    def step(self, actions: ArrayLike) -> StepInfo:
        """Apply one action per mission; missions already done ignore theirs.

        With ``WorldConfig.return_home`` a drone due home flies there instead
        (:meth:`resolve_actions`) and its mission is done when it lands.
        Returns the world's :class:`StepInfo` buffers (overwritten by the next step).
        """
        acts = self._resolve(self.check_actions(actions))
        self._run(kernels.step_kernel, acts, *self.step_arguments())
        c, o = self.config, self._out
        if c.return_home:
            battery.land_kernel(
                o.active, self.done, self.steps, c.budget_steps, c.reserve_steps, self.pos,
                self.home, self.landed, self.hist_aoi, self.hist_flown, self.hist_imaged,
                c.record_history,
            )  # fmt: skip
        return o

    @property
    def last_step(self) -> StepInfo:
        """The :class:`StepInfo` buffers :meth:`step` fills and returns (the same arrays every
        step: copy to keep)."""
        return self._out

    def step_arguments(self) -> tuple[Any, ...]:
        """The arguments of :func:`~aoisearch.sim.kernels.step_kernel` after the actions: the
        world's arrays and constants, gathered once and kept until an attribute of the world is
        bound anew (the same tuple object until then). A caller that runs the step kernel inside
        its own compiled call (the single environment) passes them on; without return-to-home
        that is all :meth:`step` does after checking the actions."""
        args = self.__dict__.get("_step_args")
        if args is not None:
            return args  # type: ignore[no-any-return]
        c, o = self.config, self._out
        args = (
            self._first, self.map_index, self.flyable, c.camera_half_size, c.ego_half_size,
            c.budget_steps,
            self.truth, self.detector, self.segmentation.region_id, self.segmentation.centroids,
            c.aoi_threshold,
            self.pos, self.steps, self.done, self.seen, self.visits, self.known,
            self.region_flown, self.region_imaged, self.region_aoi_seen,
            self.aoi_mass, self.imaged_count, self.flown_count, self.aoi_total,
            self.ego_center, self.local_target, self.target_region, self.ego_mode,
            self.hist_aoi, self.hist_flown, self.hist_imaged, c.record_history,
            self.share_cells, self._owner, self._overlap,
            o.active, o.moved, o.prev_visits, o.cell_value, o.new_cells, o.new_truth,
            o.new_detector, o.reached_target, o.in_target_region,
        )  # fmt: skip
        self.__dict__["_step_args"] = args
        return args

    def observe_update_arguments(
        self, show_target: bool = True, missions: IntArray | None = None
    ) -> tuple[Any, ...]:
        """The arguments of :func:`~aoisearch.sim.observe_kernels.observe_update_kernel` that
        :meth:`observe` (no ``out``, no ``missions``) brings the world's own buffers up to date
        with, for every mission or the listed ``missions`` (mission indices, each once): the
        world's arrays and constants (a caller that runs the kernel inside its own compiled
        call, the fused environment step, passes them on)."""
        c, o = self.config, self._obs
        return (
            self._every_mission if missions is None else missions, self._first, self.map_index,
            self.flyable, self.nofly, self.zoned, c.camera_half_size, c.ego_half_size,
            c.visit_encoding == "binary", show_target, c.mark_drone, self.detector, self.pos,
            self.steps, self.visits, self.known, self.ego_center, self.local_target,
            self._last_valid, self._last_steps, self._last_pos, self._last_center,
            self._last_target, o.state, o.ego,
        )  # fmt: skip

    def check_actions(self, actions: ArrayLike) -> IntArray:
        """``actions`` as a (B,) int64 array in [0, 5) (a clear error otherwise), what
        :meth:`step` flies; the array itself where it is one already."""
        acts = np.asarray(actions)
        if acts.shape != (self.num_missions,):
            raise ConfigError(f"actions must have shape ({self.num_missions},); got {acts.shape}")
        if acts.dtype == np.int64 and kernels.all_below(acts, NUM_ACTIONS):
            return acts  # the common case in one compiled pass (min and max cost 2 us at B = 1)
        if acts.dtype.kind not in "iu":
            if acts.dtype.kind == "f" and np.all(np.mod(acts, 1) == 0):
                acts = acts.astype(np.int64)
            else:
                raise ConfigError(
                    f"actions must be integers in [0, {NUM_ACTIONS}); got {acts.dtype}"
                )
        acts = acts.astype(np.int64, copy=False)
        if acts.size and (acts.min() < 0 or acts.max() >= NUM_ACTIONS):
            raise ConfigError(
                f"actions must lie in [0, {NUM_ACTIONS}) (see aoisearch.sim.Action); "
                f"got values in [{acts.min()}, {acts.max()}]"
            )
        return acts

    # ------------------------------------------------------------------ observations
    def observe(
        self,
        out: Observation | None = None,
        missions: ArrayLike | None = None,
        *,
        show_target: bool = True,
        update_only: ArrayLike | None = None,
    ) -> Observation:
        """Fill and return both sub-policies' observations (BRIEF §2-§3).

        Args:
            out: arrays to fill instead of the world's own buffers (shapes and dtypes of
                :class:`Observation`, one row per observed mission), e.g. fresh arrays an
                environment hands out without a copy.
            missions: indices of the missions to observe, row i of the result being mission
                ``missions[i]``; default all. Without ``out``, all missions fill the world's own
                buffers, a list of missions new arrays.
                A controller whose sub-policies act on a few missions each observes only those.
            show_target: mark T_L in m_t (``TARGET_VALUE``); False: the cell shows what the cell
                rule gives it (the exploiter's and the mission's m_t, which have no target).
            update_only: with neither ``out`` nor ``missions``: the rows whose missions the
                world's own buffers are brought up to date for (a controller whose sub-policies
                each read their own missions' rows); the other rows keep what they showed, and
                a later call brings them up to date all the same. None: every row.

        The world's own buffers (no ``out``, no ``missions``) are read-only views, overwritten by
        the next call: while a mission's m_t stays put, each call brings its last observation up
        to date (the footprints of its mission's drones and the mark cells) instead of writing
        every window cell again; a moved window is written again
        (:mod:`aoisearch.sim.observe_kernels`). Copy them to keep them.
        """
        c = self.config
        if out is None and missions is None:
            # a fleet's drones image into their mission's M: a row is brought up to date with
            # the footprints of all of them
            listed = None
            if update_only is not None:
                rows = np.ascontiguousarray(update_only, dtype=np.int64).reshape(-1)
                if not kernels.all_below(rows, self.num_missions):
                    raise ConfigError(
                        f"observe(update_only=...) rows must lie in [0, {self.num_missions}); "
                        f"got {rows}"
                    )
                listed = observe_kernels.missions_of_rows(self._first, rows)
            arguments = self.observe_update_arguments(show_target, listed)
            work = None if listed is None else listed.size
            self._run(observe_kernels.observe_update_kernel, *arguments, work=work)
            return self._obs_view
        if missions is None:
            idx = self._all
        else:
            idx = np.ascontiguousarray(missions, dtype=np.int64).reshape(-1)
            if idx.size and (idx.min() < 0 or idx.max() >= self.num_missions):
                raise ConfigError(
                    f"mission indices must lie in [0, {self.num_missions}); got {idx}"
                )
        n = idx.size
        if out is None:
            E = c.ego_side
            o = Observation(
                state=np.empty((n, c.state_size), dtype=np.float32),
                ego=np.empty((n, E, E), dtype=np.float32),
            )
        elif (
            out.state.shape != (n, c.state_size)
            or out.ego.shape != (n, c.ego_side, c.ego_side)
            or out.state.dtype != np.float32
            or out.ego.dtype != np.float32
            or not (out.state.flags.c_contiguous and out.ego.flags.c_contiguous)
            or not (out.state.flags.writeable and out.ego.flags.writeable)
        ):
            raise ConfigError(
                f"observe(out=...) needs writeable C-contiguous float32 arrays of shapes "
                f"{(n, c.state_size)} and {(n, c.ego_side, c.ego_side)} (one row per observed "
                f"mission); got {out.state.shape} {out.state.dtype} and {out.ego.shape} "
                f"{out.ego.dtype}"
            )
        else:
            o = out
        self._observe_into(o, idx, show_target)
        return o

    def _observe_into(self, o: Observation, idx: IntArray, show_target: bool) -> None:
        """Write the observations of missions ``idx`` from scratch into the rows of ``o``."""
        c = self.config
        self._run(
            observe_kernels.observe_kernel,
            idx, self.map_index, self.flyable, self.nofly, self.zoned, c.camera_half_size,
            c.ego_half_size, c.visit_encoding == "binary", show_target, c.mark_drone,
            self.detector, self.pos, self.visits, self.known, self.ego_center,
            self.local_target, o.state, o.ego, work=idx.size,
        )  # fmt: skip

    # ------------------------------------------------------------------ regions
    def resegment(self, region_rows: int, region_cols: int) -> None:
        """Cut the map into a new ``region_rows x region_cols`` grid, keeping every mission.

        The per-region counts (flown, imaged, AoI seen) are recounted from the per-cell state, so
        they equal what the missions would hold had they flown under the new grid from the start;
        each target region becomes the region the drone stands in (call :meth:`set_targets` next).
        Asking for the grid the world already has changes nothing.
        The region grid is a hyper-parameter of the region-based methods (BRIEF §2: the paper
        sizes regions as W*H/alpha), so a controller may choose its own over the shared world.
        """
        if (region_rows, region_cols) == (self.config.region_rows, self.config.region_cols):
            return
        config = replace(self.config, region_rows=region_rows, region_cols=region_cols)
        seg = segment(self.height, self.width, config.region_rows, config.region_cols)
        self.config, self.segmentation = config, seg
        B, N = self.num_missions, seg.num_regions
        aoi_seen = self.seen & (self.known > np.float32(config.aoi_threshold))
        counts = {"flown": self.visits > 0, "imaged": self.seen, "aoi": aoi_seen}
        out = {key: np.zeros((B, N), dtype=np.int64) for key in counts}
        for k in range(N):  # one slice per region (N is small), each summed over the whole batch
            r0, r1, c0, c1 = seg.bounds(k)
            for key, mask in counts.items():
                out[key][:, k] = mask[:, r0:r1, c0:c1].sum(axis=(1, 2))
        self.region_flown, self.region_imaged = out["flown"], out["imaged"]
        self.region_aoi_seen = out["aoi"]
        self.target_region = self.current_region.copy()

    def region_features(
        self, missions: ArrayLike | None = None
    ) -> tuple[Float64Array, Float64Array, Float64Array]:
        """alpha, beta, zeta (each (B, N)) of every region for every mission (or (K, N) for the
        listed ``missions``, row k mission ``missions[k]``)."""
        rows = slice(None) if missions is None else self._missions(missions)
        seg = self.segmentation
        return region_features(
            self.region_flown[rows], self.region_aoi_seen[rows], seg.num_cells, seg.centroids,
            self.pos[rows],
        )  # fmt: skip

    def selector_scores(
        self, config: SelectorConfig | None = None, missions: ArrayLike | None = None
    ) -> Float64Array:
        """(B, N) the selector's score of every region (paper Eq. 5, measures of ``config``).

        With ``missions`` (K,): only their rows (row k is mission ``missions[k]``), the same
        values as those rows of the whole batch's scores.
        """
        config = config if config is not None else SelectorConfig()
        rows = slice(None) if missions is None else self._missions(missions)
        alpha, beta, zeta = self.region_features(missions)
        if not config.is_paper:
            alpha, beta = measured_features(
                config, alpha, beta, self.region_imaged[rows], self.region_aoi_seen[rows],
                self.segmentation.num_cells,
            )  # fmt: skip
        return region_scores(alpha, beta, zeta, self.current_region[rows], config)

    def select_regions(self, config: SelectorConfig | None = None) -> IntArray:
        """(B,) the best region of each mission by the selector of paper Eq. 5."""
        return np.argmax(self.selector_scores(config), axis=1).astype(np.int64)

    def set_targets(
        self,
        regions: ArrayLike,
        mode: EgoMode | ArrayLike = EgoMode.NAVIGATE,
        missions: ArrayLike | None = None,
    ) -> None:
        """Give missions a target region and an ego mode; m_t is re-centred on the drone."""
        idx = (
            np.arange(self.num_missions, dtype=np.int64)
            if missions is None
            else np.asarray(missions, dtype=np.int64).reshape(-1)
        )
        regs = np.broadcast_to(np.asarray(regions, dtype=np.int64), idx.shape).copy()
        modes = np.broadcast_to(np.asarray(mode, dtype=np.int64), idx.shape).copy()
        N = self.segmentation.num_regions
        if regs.size and (regs.min() < 0 or regs.max() >= N):
            raise ConfigError(f"target regions must lie in [0, {N}); got {regs}")
        valid_modes = [int(m) for m in EgoMode]  # 0, 1, 2: a range check (np.isin costs 70 us)
        if modes.size and (modes.min() < valid_modes[0] or modes.max() > valid_modes[-1]):
            raise ConfigError(f"ego modes must be one of {valid_modes} (EgoMode); got {modes}")
        c = self.config
        self._run(
            kernels.retarget_kernel,
            idx, regs, modes, c.camera_half_size, c.ego_half_size, self.segmentation.centroids,
            self.flyable, self.map_index, self.pos, self.ego_center, self.local_target,
            self.target_region, self.ego_mode, work=idx.size,
        )  # fmt: skip

    # ------------------------------------------------------------------ history
    def history(self, mission: int) -> dict[str, FloatArray]:
        """Per-step AoI coverage, flown coverage and imaged area of one mission (steps 0..t)."""
        if not self.config.record_history:
            raise ConfigError("this world was built with WorldConfig.record_history = False")
        t = int(self.steps[mission]) + 1
        return {
            "aoi_coverage": self.hist_aoi[mission, :t].copy(),
            "flown_coverage": self.hist_flown[mission, :t].copy(),
            "imaged_area": self.hist_imaged[mission, :t].copy(),
        }
