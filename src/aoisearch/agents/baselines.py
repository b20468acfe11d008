"""Scripted references the learned sub-policies are measured against (issue acceptance).

- :func:`straight_line_actions` — pi_n's reference: a straight line from the drone to its target
  region's centroid (a Bresenham staircase: each step closes the larger remaining offset), the
  path a pilot would fly; the episode ends, as for pi_n, on entering the region.
- :class:`RegionSweep` — pi_r's reference: a lawnmower of the region being exploited, its passes
  spaced by the camera footprint (2s + 1 cells) so that the footprints tile the region, starting at
  the region's corner nearest the drone; after the last pass it hovers.
- :func:`random_actions` — uniform actions from per-mission streams.

Each is an act function of :func:`aoisearch.agents.evaluate.run_episodes` (``world`` is read
from the env, never the ground truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from torch import Tensor

from aoisearch.policies.moves import mission_random_ints, step_towards
from aoisearch.sim import NUM_ACTIONS, Action, World
from aoisearch.types import IntArray

_FORWARD, _RIGHT, _BACK, _LEFT, _HOVER = (int(a) for a in Action)


def straight_line_actions(world: World) -> IntArray:
    """(B,) one step of the straight line from each drone to its target region's centroid."""
    centroid = world.segmentation.centroids[world.target_region]
    d = centroid - world.pos.astype(np.float64)
    rows = np.abs(d[:, 0]) >= np.abs(d[:, 1])
    act = np.where(
        rows,
        np.where(d[:, 0] > 0, _FORWARD, _BACK),
        np.where(d[:, 1] > 0, _RIGHT, _LEFT),
    )
    done = (np.abs(d[:, 0]) < 0.5) & (np.abs(d[:, 1]) < 0.5)
    return np.where(done, _HOVER, act).astype(np.int64)


def random_actions(world: World, stream: int = 0x5EED) -> IntArray:
    """(B,) uniform actions drawn from each mission's (seed, step)."""
    return mission_random_ints(world.seeds, world.steps, stream, NUM_ACTIONS)


class RegionSweep:
    """Footprint-spaced lawnmower of the region each drone stands in when its episode starts."""

    def __init__(self, world: World) -> None:
        self.world = world
        B = world.num_missions
        self.waypoints: list[IntArray] = [np.zeros((0, 2), dtype=np.int64)] * B
        self.index = np.zeros(B, dtype=np.int64)

    def plan(self, missions: IntArray) -> None:
        """Plan the passes of the listed missions over the region they stand in."""
        w = self.world
        s, side = w.config.camera_half_size, w.config.footprint_side
        lo, hi_r, hi_c = s, w.height - 1 - s, w.width - 1 - s
        for b in missions:
            r, c = int(w.pos[b, 0]), int(w.pos[b, 1])
            r0, r1, c0, c1 = w.segmentation.bounds(int(w.current_region[b]))
            # drone rows whose footprint covers the region's rows, spaced by the footprint
            first, last = min(max(r0 + s, lo), hi_r), min(max(r1 - 1 - s, lo), hi_r)
            rows = [*range(first, last, side), last]
            left, right = min(max(c0 + s, lo), hi_c), min(max(c1 - 1 - s, lo), hi_c)
            if abs(r - rows[-1]) < abs(r - rows[0]):
                rows = rows[::-1]
            ends = [left, right] if abs(c - left) <= abs(c - right) else [right, left]
            points = []
            for k, row in enumerate(dict.fromkeys(rows)):
                a, b_ = ends if k % 2 == 0 else ends[::-1]
                points += [(row, a), (row, b_)]
            self.waypoints[b] = np.asarray(points, dtype=np.int64)
            self.index[b] = 0

    def act(self) -> IntArray:
        """(B,) one step towards each mission's current waypoint (hover when all are done)."""
        w = self.world
        B = w.num_missions
        target = w.pos.copy()
        for b in range(B):
            pts = self.waypoints[b]
            k = int(self.index[b])
            while k < len(pts) and (pts[k] == w.pos[b]).all():
                k += 1
            self.index[b] = k
            if k < len(pts):
                target[b] = pts[k]
        return step_towards(w.pos, target)


def world_act_fn(world: World, fn: Any) -> Any:
    """Wrap ``fn(world) -> actions`` as an act function of ``run_episodes``."""

    def act(state: Tensor, ego: Tensor, first: Tensor, carried: Any) -> tuple[IntArray, Any]:
        del state, ego, first
        return fn(world), carried

    return act


def sweep_act_fn(world: World) -> Any:
    """:class:`RegionSweep` as an act function of ``run_episodes`` (replans on episode starts)."""
    sweep = RegionSweep(world)

    def act(state: Tensor, ego: Tensor, first: Tensor, carried: Any) -> tuple[IntArray, Any]:
        del state, ego
        starts = np.flatnonzero(first.numpy())
        if starts.size:
            sweep.plan(starts)
        return sweep.act(), carried

    return act
