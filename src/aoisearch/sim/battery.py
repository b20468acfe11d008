"""A home and a battery: the return-to-home rule, written once, that every method obeys unknowingly.

Every row of the world's batch (a mission today, a drone of a mission with several) launches from
and lands on its *home* cell: the start, unless the map (``home`` attribute or ``meta["home"]``)
or :meth:`aoisearch.sim.World.reset` names another. Its energy budget is
:attr:`~aoisearch.sim.WorldConfig.budget_steps` steps (one per action). With
:attr:`~aoisearch.sim.WorldConfig.return_home` on, before each step the world checks
:func:`must_return` from the remaining budget, the shortest flyable path home and the reserve
:attr:`~aoisearch.sim.WorldConfig.reserve_steps`; a drone that must return is flown one step
along that path whatever its method chose, and the row is done once it stands home with the rule
still true (it has *landed*, with at least the reserve left). No method knows about it: the world
overrides the action, as it turns a move into a zone into a hover.

The path home is read from one distance field per row, searched once at reset for the row's map
and home (:func:`aoisearch.sim.flight.distance_fields`) on maps with no-fly zones; on an
obstacle-free map it is the Manhattan distance and the way home the rows-first staircase
(:func:`aoisearch.sim.paths.staircase`), with no search. Off by default: the world then runs none
of this, and every result is what it was before.

Per-row state (:class:`HomeState`): ``home`` (B, 2), ``landed`` (B,), ``returning`` (B,) and the
fields; the remaining budget is ``budget_steps - steps`` (:attr:`aoisearch.sim.World.remaining`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numba as nb
import numpy as np

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.sim import flight, paths
from aoisearch.types import BoolArray, Int32Array, IntArray

_JIT = {"cache": True, "nogil": True}


def must_return(remaining: Any, steps_home: Any, reserve: Any) -> Any:
    """Whether a drone must head home now; scalars or arrays (broadcast), the one rule.

    Args:
        remaining: steps the drone may still take (budget minus steps taken).
        steps_home: steps of the shortest flyable path from its cell to home
            (:meth:`aoisearch.sim.World.steps_home`).
        reserve: steps it must still hold when it lands.

    The coming step may take the drone one cell further from home, after which it would hold
    ``remaining - 1`` steps and need ``steps_home + 1`` of them: so it turns when
    ``remaining - 1 < steps_home + 1 + reserve``, i.e. ``remaining <= steps_home + reserve + 1``.
    Flown home from there it lands with ``reserve`` or ``reserve + 1`` steps left, and the rule
    stays true at every cell of the way (each step takes one off both sides).
    """
    return remaining <= steps_home + reserve + 1


_must_return = nb.njit(inline="always", **_JIT)(must_return)


@nb.njit(**_JIT)
def _home_distance(b, pos, home, zoned_row, fields):  # pragma: no cover - jitted
    if zoned_row:
        return fields[b, pos[b, 0], pos[b, 1]]
    return paths.manhattan(pos[b, 0], pos[b, 1], home[b, 0], home[b, 1])


@nb.njit(**_JIT)
def resolve_kernel(
    actions, done, steps, budget, reserve, pos, home, map_index, zoned, fields, out, returning
):  # pragma: no cover - jitted
    """out[b]: the action row b flies: its own, or one step home where :func:`must_return`.

    ``returning[b]`` marks the rows flown home. Rows on obstacle-free maps that return keep
    their own action here; the caller puts the staircase in (it needs no field).
    """
    for b in range(actions.shape[0]):
        out[b] = actions[b]
        returning[b] = False
        if done[b]:
            continue
        zoned_row = zoned[map_index[b]]
        d = _home_distance(b, pos, home, zoned_row, fields)
        if _must_return(budget - steps[b], d, reserve):
            returning[b] = True
            if zoned_row:
                out[b] = paths.step_along(
                    fields[b], pos[b, 0], pos[b, 1], home[b, 0], home[b, 1], True
                )


@nb.njit(**_JIT)
def land_kernel(
    active,
    done,
    steps,
    budget,
    reserve,
    pos,
    home,
    landed,
    hist_aoi,
    hist_flown,
    hist_imaged,
    record_history,
):  # pragma: no cover - jitted
    """Rows that stepped onto (or hovered on) home with the rule true land: done, history held."""
    for b in range(active.shape[0]):
        if not active[b] or landed[b]:
            continue
        if pos[b, 0] != home[b, 0] or pos[b, 1] != home[b, 1]:
            continue
        if not _must_return(budget - steps[b], 0, reserve):
            continue
        landed[b] = True
        done[b] = True
        if record_history:  # the metrics hold their landing value to the end of the budget
            t = steps[b]
            hist_aoi[b, t + 1 :] = hist_aoi[b, t]
            hist_flown[b, t + 1 :] = hist_flown[b, t]
            hist_imaged[b, t + 1 :] = hist_imaged[b, t]


def map_homes(maps: Sequence[Any], flyable: BoolArray) -> IntArray:
    """(M, 2) the home cell each map names, (-1, -1) where it names none (the start is home).

    Raises:
        MapFormatError: a home that is not a (row, col) pair, or not flyable on its map.
    """
    homes = np.full((len(maps), 2), -1, dtype=np.int64)
    for i, m in enumerate(maps):
        cell = map_home(m, i)
        if cell is None:
            continue
        if not flight.cells_flyable(flyable, np.array([i]), np.array([cell]))[0]:
            raise MapFormatError(
                f"map {i}: its home {list(cell)} is not flyable (off the area where the "
                "footprint stays on the map, or in a no-fly zone); move the home"
            )
        homes[i] = cell
    return homes


def map_home(aoi_map: Any, index: int) -> tuple[int, int] | None:
    """The home cell a map names (``home`` attribute, else ``meta["home"]``), or None."""
    home = getattr(aoi_map, "home", None)
    if home is None:
        meta = getattr(aoi_map, "meta", None)
        home = meta.get("home") if isinstance(meta, dict) else None
    if home is None:
        return None
    cell = np.asarray(home)
    if cell.shape != (2,) or cell.dtype.kind not in "iu":
        raise MapFormatError(
            f"map {index}: home must be a (row, col) pair of integers, got {home!r}"
        )
    return int(cell[0]), int(cell[1])


class HomeState:
    """Home, landing and path-home state of every row of a world's batch.

    Args:
        num_rows: B, the world's batch.
    """

    def __init__(self, num_rows: int) -> None:
        B = num_rows
        self.home = np.zeros((B, 2), dtype=np.int64)  # (B, 2) launch / landing cell
        self.landed = np.zeros(B, dtype=np.bool_)  # (B,) landed home (return_home on)
        self.returning = np.zeros(B, dtype=np.bool_)  # (B,) flown home by the last resolve
        self.fields: Int32Array = np.zeros((B, 1, 1), dtype=np.int32)  # (B, H, W) once zoned
        self._actions = np.zeros(B, dtype=np.int64)  # (B,) resolved actions

    def check(
        self,
        flyable: BoolArray,
        zoned: BoolArray,
        maps: IntArray,
        starts: IntArray,
        homes: IntArray,
        budget: int,
        reserve: int,
    ) -> Int32Array | None:
        """Refuse homes that are blocked, cut off from the start or too far for the budget.

        Returns the (K, H, W) home fields of the listed rows on zoned maps (None: no such row),
        so that :meth:`set` need not search them again.
        """
        ok = flight.cells_flyable(flyable, maps, homes)
        if not ok.all():
            raise ConfigError(
                "home cells must be flyable (inside the area where the camera footprint stays "
                f"on the map, outside no-fly zones); got {homes[~ok].tolist()}: move the home"
            )
        zoned_rows = zoned[maps]
        dist = np.abs(starts - homes).sum(axis=1)
        fields = None
        if zoned_rows.any():
            pick = np.flatnonzero(zoned_rows)
            # one search per (map, home): drones of one mission share their home
            keys, inverse = np.unique(
                np.column_stack([maps[pick], homes[pick]]), axis=0, return_inverse=True
            )
            fields = flight.distance_fields(flyable, keys[:, 0], keys[:, 1:])[inverse.ravel()]
            dist[pick] = fields[np.arange(pick.size), starts[pick, 0], starts[pick, 1]]
        cut = dist == paths.UNREACHABLE
        if cut.any():
            k = int(np.flatnonzero(cut)[0])
            raise ConfigError(
                f"home {homes[k].tolist()} cannot be reached from the start {starts[k].tolist()} "
                f"on map {int(maps[k])}: no-fly zones separate them ({int(cut.sum())} row(s)); "
                "put the home on the start's side of the zones"
            )
        far = dist + reserve > budget
        if far.any():
            k = int(np.flatnonzero(far)[0])
            raise ConfigError(
                f"home {homes[k].tolist()} is {int(dist[k])} steps from the start "
                f"{starts[k].tolist()}, more than budget_steps ({budget}) minus reserve_steps "
                f"({reserve}); raise the budget, lower the reserve or move the home"
            )
        return fields

    def set(
        self,
        rows: IntArray,
        maps: IntArray,
        homes: IntArray,
        zoned: BoolArray,
        shape: tuple[int, int],
        fields: Int32Array | None,
    ) -> None:
        """Give rows their homes; keep each zoned row's field (searched by :meth:`check`)."""
        self.home[rows] = homes
        self.landed[rows] = False
        self.returning[rows] = False
        pick = np.flatnonzero(zoned[maps])
        if fields is None or pick.size == 0:
            return
        if self.fields.shape[1:] != shape:  # the first zoned row: allocate every row's field
            self.fields = np.zeros((self.home.shape[0], *shape), dtype=np.int32)
        self.fields[rows[pick]] = fields

    def resolve(
        self,
        actions: IntArray,
        done: BoolArray,
        steps: IntArray,
        pos: IntArray,
        map_index: IntArray,
        zoned: BoolArray,
        budget: int,
        reserve: int,
    ) -> IntArray:
        """(B,) the actions the rows will fly (the world's buffer): one step home where due."""
        out = self._actions
        resolve_kernel(
            actions, done, steps, budget, reserve, pos, self.home, map_index, zoned,
            self.fields, out, self.returning,
        )  # fmt: skip
        if self.returning.any():
            rows = np.flatnonzero(self.returning & ~zoned[map_index])
            if rows.size:
                out[rows] = paths.staircase(pos[rows], self.home[rows], True)
        return out

    def steps_home(
        self, rows: IntArray, pos: IntArray, map_index: IntArray, zoned: BoolArray
    ) -> IntArray:
        """(K,) shortest flyable path from each listed row's drone to its home."""
        dist = np.abs(pos[rows] - self.home[rows]).sum(axis=1)
        z = np.flatnonzero(zoned[map_index[rows]])
        if z.size:
            r = rows[z]
            dist[z] = self.fields[r, pos[r, 0], pos[r, 1]]
        return dist.astype(np.int64)
