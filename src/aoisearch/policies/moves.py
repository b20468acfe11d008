"""Vectorised helpers shared by the planners: arrival, mirrored frames, per-mission randomness.

The step towards a cell is the world's (:meth:`aoisearch.sim.World.step_towards`): a shortest
flyable path, around no-fly zones.
"""

from __future__ import annotations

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
    the same path alone, in any batch, in any worker; and the whole batch is drawn in one call.

    Args:
        seeds: (B,) mission seeds (``world.seeds``).
        counters: (B,) per-mission counters, e.g. ``world.steps``.
        stream: separates independent uses within one mission (navigate vs exploit, ...).
        high: exclusive upper bound (> 0).
    """
    with np.errstate(over="ignore"):
        x = seeds.astype(np.uint64) * _MIX_1
        x = _splitmix64(x ^ np.uint64(stream))
        x = _splitmix64(x ^ counters.astype(np.uint64))
    return (x % np.uint64(high)).astype(np.int64)
