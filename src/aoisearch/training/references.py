"""Scripted references the learned sub-policies are measured against (issue acceptance).

- :func:`straight_line_actions` — pi_n's reference: a straight line from the drone to its target
  region's centroid (a Bresenham staircase: each step closes the larger remaining offset), the
  path a pilot would fly; the episode ends, as for pi_n, on entering the region.
- :class:`RegionSweep` — pi_r's reference: a lawnmower of the region being exploited, its passes
  spaced by the camera footprint (2s + 1 cells) so that the footprints tile the region, starting at
  the region's corner nearest the drone; after the last pass it hovers.
- :func:`random_actions` — uniform actions from per-mission streams.
- :func:`edge_follower_actions` — a one-step-lookahead heuristic on what the drone knows: the
  move whose new footprint images the most unseen cells next to seen AoI (plus a small weight
  per unseen cell); the ``fast`` preset's teacher for pi_r's imitation warm start.

Each is an act function of :func:`aoisearch.training.evaluate.run_episodes` (``world`` is read
from the env, never the ground truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from torch import Tensor

from aoisearch.policies.moves import mission_random_ints
from aoisearch.sim import NUM_ACTIONS, Action, World
from aoisearch.sim.constants import ACTION_DELTAS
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


def edge_follower_actions(
    world: World, unseen_weight: float = 0.05, stream: int = 0xED6E
) -> IntArray:
    """(B,) the move imaging the most AoI-adjacent unseen cells (see the module docstring).

    Each move is scored over the row (or column) of cells its new footprint brings into view:
    an unseen cell counts ``unseen_weight`` plus the detector value the drone knows at the
    footprint edge next to it (AoI tends to continue). Moves off the allowed area are excluded;
    when no move images anything new, a random move is drawn from the mission's stream.
    """
    s = world.config.camera_half_size
    B = world.num_missions
    lanes = np.arange(B)[:, None]
    offs = np.arange(-s, s + 1)[None, :]
    r, c = world.pos[:, 0, None], world.pos[:, 1, None]
    scores = np.full((B, 4), -np.inf)
    allowed = world.action_mask()
    for a in range(4):
        dr, dc = int(ACTION_DELTAS[a, 0]), int(ACTION_DELTAS[a, 1])
        if dr:
            new_r, new_c = r + dr * (s + 1) + 0 * offs, c + offs
            edge_r, edge_c = r + dr * s + 0 * offs, new_c
        else:
            new_r, new_c = r + offs, c + dc * (s + 1) + 0 * offs
            edge_r, edge_c = new_r, c + dc * s + 0 * offs
        new_r = np.clip(new_r, 0, world.height - 1)
        new_c = np.clip(new_c, 0, world.width - 1)
        unseen = ~world.seen[lanes, new_r, new_c]
        edge = np.clip(world.known[lanes, edge_r, edge_c], 0.0, 1.0)
        score = (unseen * (edge + unseen_weight)).sum(axis=1)
        scores[:, a] = np.where(allowed[:, a], score, -np.inf)
    best = scores.argmax(axis=1)
    stuck = ~(scores.max(axis=1) > 0)
    fallback = mission_random_ints(world.seeds, world.steps, stream, 4)
    return np.where(stuck, fallback, best).astype(np.int64)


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
        lo_r, hi_r, lo_c, hi_c = w.allowed_box
        for b in missions:
            r, c = int(w.pos[b, 0]), int(w.pos[b, 1])
            r0, r1, c0, c1 = w.segmentation.bounds(int(w.current_region[b]))
            # drone rows whose footprint covers the region's rows, spaced by the footprint
            first, last = min(max(r0 + s, lo_r), hi_r), min(max(r1 - 1 - s, lo_r), hi_r)
            rows = [*range(first, last, side), last]
            left, right = min(max(c0 + s, lo_c), hi_c), min(max(c1 - 1 - s, lo_c), hi_c)
            if abs(r - rows[-1]) < abs(r - rows[0]):
                rows = rows[::-1]
            ends = [left, right] if abs(c - left) <= abs(c - right) else [right, left]
            points = []
            for k, row in enumerate(dict.fromkeys(rows)):
                a, b_ = ends if k % 2 == 0 else ends[::-1]
                points += [(row, a), (row, b_)]
            self.waypoints[b] = w.nearest_flyable(
                np.asarray(points, dtype=np.int64), [b] * len(points)
            )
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
        return w.step_towards(target)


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
