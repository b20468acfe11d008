"""Vectorised helpers shared by the planners: arrival, mirrored frames, per-mission randomness.

The step towards a cell is the world's (:meth:`aoisearch.sim.World.step_towards`): a shortest
flyable path, around no-fly zones.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.constants import Action
from aoisearch.types import BoolArray, IntArray

_FORWARD, _RIGHT, _BACK, _LEFT, _HOVER = (int(a) for a in Action)


def at_target(pos: IntArray, target: IntArray) -> BoolArray:
    """(B,) the drone stands on its target cell."""
    return (pos[:, 0] == target[:, 0]) & (pos[:, 1] == target[:, 1])


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX_1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX_2 = np.uint64(0x94D049BB133111EB)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    x = x + _GOLDEN
    x = (x ^ (x >> np.uint64(30))) * _MIX_1
    x = (x ^ (x >> np.uint64(27))) * _MIX_2
    return x ^ (x >> np.uint64(31))


def mission_random_ints(seeds: IntArray, counters: IntArray, stream: int, high: int) -> IntArray:
    """(B,) integers in [0, high), a pure function of each mission's (seed, counter, stream).

    A counter-based generator (splitmix64 hashing) rather than one ``Generator`` per mission: the
    draw of a mission never depends on which other missions share its batch, so a mission gives
    the same path alone, in any batch, in any worker; and the whole batch is drawn in one call
    (compiled; :func:`mission_random_ints_numpy` is the NumPy form it is tested against).

    Args:
        seeds: (B,) mission seeds (``world.seeds``).
        counters: (B,) per-mission counters, e.g. ``world.steps``.
        stream: separates independent uses within one mission (navigate vs exploit, ...).
        high: exclusive upper bound (> 0).
    """
    if high <= 0:
        raise ValueError(f"mission_random_ints needs high > 0; got {high}")
    seeds, counters = np.broadcast_arrays(np.asarray(seeds), np.asarray(counters))
    shape = seeds.shape
    out = np.empty(shape, dtype=np.int64)
    _random_ints(
        np.ascontiguousarray(seeds.astype(np.uint64, copy=False)).reshape(-1),
        np.ascontiguousarray(counters.astype(np.uint64, copy=False)).reshape(-1),
        np.uint64(stream), np.uint64(high), out.reshape(-1),
    )  # fmt: skip
    return out


def mission_random_ints_at(
    seeds: IntArray, counters: IntArray, missions: IntArray, stream: int, high: int
) -> IntArray:
    """``mission_random_ints(seeds[missions], counters[missions], stream, high)`` in one compiled
    call, without the copies (what a policy acting on some missions draws each step).

    Args:
        seeds: (B,) int64 mission seeds (``world.seeds``).
        counters: (B,) int64 counters (``world.steps``).
        missions: (n,) int64 indices into them.
        stream: as :func:`mission_random_ints`.
        high: exclusive upper bound (> 0).
    """
    if high <= 0:
        raise ValueError(f"mission_random_ints_at needs high > 0; got {high}")
    out = np.empty(len(missions), dtype=np.int64)
    if not _random_ints_at(
        seeds, counters, np.ascontiguousarray(missions, dtype=np.int64), np.uint64(stream),
        np.uint64(high), out,
    ):  # fmt: skip
        raise IndexError(f"mission_random_ints_at: missions must lie in [0, {len(seeds)})")
    return out


def mission_random_ints_numpy(
    seeds: IntArray, counters: IntArray, stream: int, high: int
) -> IntArray:
    """The NumPy form of :func:`mission_random_ints` (the reference it is tested against)."""
    with np.errstate(over="ignore"):
        x = seeds.astype(np.uint64) * _MIX_1
        x = _splitmix64(x ^ np.uint64(stream))
        x = _splitmix64(x ^ counters.astype(np.uint64))
    return (x % np.uint64(high)).astype(np.int64)


@nb.njit(cache=True, nogil=True)
def _mix(x):  # pragma: no cover - jitted
    """One splitmix64 round (:func:`_splitmix64` on one uint64)."""
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@nb.njit(cache=True, nogil=True)
def _draw(seed, counter, stream, high):  # pragma: no cover - jitted
    """One mission's integer in [0, high) from its uint64 (seed, counter, stream)."""
    x = seed * np.uint64(0xBF58476D1CE4E5B9)
    x = _mix(x ^ stream)
    x = _mix(x ^ counter)
    return np.int64(x % high)


@nb.njit(cache=True, nogil=True)
def _random_ints(seeds, counters, stream, high, out):  # pragma: no cover - jitted
    for b in range(seeds.shape[0]):
        out[b] = _draw(seeds[b], counters[b], stream, high)


@nb.njit(cache=True, nogil=True)
def _random_ints_at(seeds, counters, missions, stream, high, out):  # pragma: no cover - jitted
    """out[r] as :func:`_random_ints` for mission ``missions[r]`` (int64 seeds and counters read
    as uint64, as ``astype``); False (nothing drawn) where a mission lies outside the arrays."""
    for r in range(missions.shape[0]):
        if not (0 <= missions[r] < seeds.shape[0] and missions[r] < counters.shape[0]):
            return False
    for r in range(missions.shape[0]):
        b = missions[r]
        out[r] = _draw(np.uint64(seeds[b]), np.uint64(counters[b]), stream, high)
    return True
