"""The flight rules, written once: where a drone may stand, which moves it may make, how far it is.

A drone stands on a *flyable* cell: inside the allowed area (its camera footprint stays on the
map, BRIEF §2) and not in a no-fly zone. A move onto a cell that is not flyable is a hover. Every
layer above ``sim/`` (environments, planners, agents, the field code) asks these functions, or the
:class:`~aoisearch.sim.World` methods built on them, instead of re-deriving the area or the travel.
"""

from __future__ import annotations

import numpy as np

from aoisearch.errors import MapFormatError
from aoisearch.sim import paths
from aoisearch.sim.constants import NUM_ACTIONS
from aoisearch.types import BoolArray, Int32Array, IntArray


def allowed_box(height: int, width: int, camera_half_size: int) -> tuple[int, int, int, int]:
    """(first row, last row, first col, last col), inclusive, of the cells whose footprint fits."""
    s = camera_half_size
    return s, height - 1 - s, s, width - 1 - s


def allowed_area(height: int, width: int, camera_half_size: int) -> BoolArray:
    """(H, W) the cells whose camera footprint lies on the map (the edge rule, BRIEF §2)."""
    r0, r1, c0, c1 = allowed_box(height, width, camera_half_size)
    area = np.zeros((height, width), dtype=np.bool_)
    area[r0 : r1 + 1, c0 : c1 + 1] = True
    return area


def flyable_masks(
    height: int, width: int, camera_half_size: int, nofly: BoolArray | None = None
) -> BoolArray:
    """(M, H, W) flyable cells: the allowed area less each map's no-fly cells.

    Args:
        height, width: map size.
        camera_half_size: s.
        nofly: (M, H, W) cells a drone may not enter; None: none (one mask, M = 1).
    """
    area = allowed_area(height, width, camera_half_size)
    if nofly is None:
        return area[None].copy()
    nofly = np.asarray(nofly, dtype=np.bool_)
    if nofly.ndim != 3 or nofly.shape[1:] != (height, width):
        raise MapFormatError(
            f"no-fly masks must be a stack of {height} x {width} grids; got shape {nofly.shape}"
        )
    return np.ascontiguousarray(area[None] & ~nofly)


def has_zones(flyable: BoolArray, camera_half_size: int) -> BoolArray:
    """(M,) whether a map's flyable area is less than the obstacle-free allowed rectangle."""
    area = allowed_area(flyable.shape[1], flyable.shape[2], camera_half_size)
    return ~np.all(flyable == area[None], axis=(1, 2))


def cells_flyable(flyable: BoolArray, map_index: IntArray, cells: IntArray) -> BoolArray:
    """(...) whether each (row, col) of ``cells`` (..., 2) is flyable on its mission's map.

    ``map_index`` broadcasts against ``cells[..., 0]``; cells off the map are not flyable.
    """
    cells = np.asarray(cells, dtype=np.int64)
    r, c = cells[..., 0], cells[..., 1]
    _, height, width = flyable.shape
    inside = (r >= 0) & (r < height) & (c >= 0) & (c < width)
    m = np.broadcast_to(np.asarray(map_index, dtype=np.int64), r.shape)
    return inside & flyable[m, np.clip(r, 0, height - 1), np.clip(c, 0, width - 1)]


def action_mask(flyable: BoolArray, map_index: IntArray, pos: IntArray) -> BoolArray:
    """(B, 5) the actions that move each drone onto a flyable cell (hover is always allowed).

    The same rule as :func:`cells_flyable` of each drone's five next cells, in one compiled pass
    (a test checks the two agree).
    """
    mask = np.empty((pos.shape[0], NUM_ACTIONS), dtype=np.bool_)
    paths.action_masks(
        flyable,
        np.ascontiguousarray(map_index, dtype=np.int64),
        np.ascontiguousarray(pos, dtype=np.int64),
        mask,
    )
    return mask


def distance_fields(flyable: BoolArray, map_index: IntArray, sources: IntArray) -> Int32Array:
    """(K, H, W) int32 flyable-path distance of every cell to each source cell (K, 2).

    Cells with no path hold :data:`~aoisearch.sim.paths.UNREACHABLE`.
    """
    sources = np.ascontiguousarray(np.asarray(sources, dtype=np.int64).reshape(-1, 2))
    out = np.empty((sources.shape[0], flyable.shape[1], flyable.shape[2]), dtype=np.int32)
    if sources.shape[0]:
        maps = np.ascontiguousarray(np.asarray(map_index, dtype=np.int64).reshape(-1))
        paths.distance_fields(flyable, maps, sources, out)
    return out


def lookup_travel(slot: IntArray, fields: Int32Array, pos: IntArray, cells: IntArray) -> IntArray:
    """(K, ...) steps from each drone ``pos`` (K, 2) to ``cells`` (K, ..., 2).

    ``fields[slot[k]]`` is drone k's distance field where ``slot[k] >= 0`` (maps with zones);
    elsewhere the area is the obstacle-free rectangle and the travel is the Manhattan distance.
    Cells off the map or with no path give :data:`~aoisearch.sim.paths.UNREACHABLE`.
    """
    cells = np.asarray(cells, dtype=np.int64)
    lead = (pos.shape[0],) + (1,) * (cells.ndim - 2)
    out = np.abs(cells - pos.reshape(*lead, 2)).sum(axis=-1)
    pick = np.flatnonzero(slot >= 0)
    if pick.size:
        _, height, width = fields.shape
        sub = cells[pick].reshape(pick.size, -1, 2)
        r, c = sub[..., 0], sub[..., 1]
        inside = (r >= 0) & (r < height) & (c >= 0) & (c < width)
        flat = np.clip(r, 0, height - 1) * width + np.clip(c, 0, width - 1)
        got = np.take_along_axis(fields[slot[pick]].reshape(pick.size, -1), flat, axis=1)
        out[pick] = np.where(inside, got, paths.UNREACHABLE).reshape(out[pick].shape)
    return out.astype(np.int64)


def check_maps_flyable(flyable: BoolArray) -> None:
    """Refuse maps whose no-fly zones leave no cell a drone may stand on."""
    empty = np.flatnonzero(~flyable.reshape(flyable.shape[0], -1).any(axis=1))
    if empty.size:
        raise MapFormatError(
            f"map(s) {empty.tolist()} have no flyable cell: their no-fly zones cover the whole "
            "area where the camera footprint fits; shrink the zones or use larger maps"
        )


def nearest_flyable(flyable: BoolArray, map_index: IntArray, cells: IntArray) -> IntArray:
    """(K, 2) each cell, or where it is not flyable the nearest flyable one (Manhattan; ties: the
    first in row-major order): how a drawn start or home cell leaves a no-fly zone."""
    out = np.array(cells, dtype=np.int64).reshape(-1, 2)
    bad = np.flatnonzero(~cells_flyable(flyable, map_index, out))
    for k in bad:
        options = np.argwhere(flyable[map_index[k]])
        out[k] = options[int(np.argmin(np.abs(options - out[k]).sum(axis=1)))]
    return out


def imageable_share(
    flyable: BoolArray, truth: np.ndarray, map_index: IntArray, starts: IntArray, s: int
) -> np.ndarray:
    """(K,) share of each map's AoI mass that a drone can image from cells reachable from start."""
    fields = distance_fields(flyable, map_index, starts)
    shares = np.ones(len(starts), dtype=np.float64)
    for k, field in enumerate(fields):
        seen = imageable_cells(field != paths.UNREACHABLE, s)
        mass = truth[map_index[k]]
        total = float(mass.sum(dtype=np.float64))
        shares[k] = float(mass[seen].sum(dtype=np.float64)) / total if total > 0 else 1.0
    return shares


def imageable_cells(stand: BoolArray, s: int) -> BoolArray:
    """(H, W) the cells inside the footprint of some cell of ``stand`` (H, W): what a drone that
    may stand on those cells can image (the ground of a zone deeper than s stays unseen)."""
    side = 2 * s + 1
    grid = np.pad(stand, s).astype(np.int64)
    table = np.pad(grid.cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    return (
        table[side:, side:] - table[:-side, side:] - table[side:, :-side] + table[:-side, :-side]
    ) > 0
