"""An oracle that knows the ground truth: the practical upper reference of every table.

It clusters the AoI cells (8-connected components of ``truth > aoi_min``), visits the clusters in
nearest-neighbour order (the tour is built online: after each cluster, the nearest one that still
holds unimaged AoI, measured to the corners of its bounding box), and images each with
footprint-spaced horizontal passes over its bounding box, entered at the nearest corner; a pass
whose strip holds no unimaged AoI any more is skipped, and each pass starts at its end nearer the
drone. When no cluster is left it plans greedily on the remaining unimaged truth mass per step of
travel, then hovers once everything is imaged.

With several drones per mission the drones tour distinct clusters (a drone with none of its own
takes over half of another drone's passes), and in the greedy tail a drone skips the views whose
footprints overlap the view another drone of its mission flies to, while any other view holds
unimaged truth (:mod:`aoisearch.policies.claims`).

It is declared ``uses_ground_truth = True`` and every report marks it "(oracle)".
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from aoisearch.config import check_int, check_range
from aoisearch.policies import kernels
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.claims import claim_reach, claimed_cells, claims_of, drones_of
from aoisearch.policies.coverage import pass_rows
from aoisearch.policies.moves import at_target
from aoisearch.sim import World
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.types import IntArray


@dataclass(frozen=True, kw_only=True)
class OracleConfig:
    """Options of the ground-truth oracle."""

    side_overlap: int = 0
    """Rows shared by the footprints of neighbouring passes over a cluster."""
    aoi_min: float = 0.0
    """Cells with truth above this are clustered; the rest is left to the greedy tail."""

    def __post_init__(self) -> None:
        check_int("OracleConfig", "side_overlap", self.side_overlap, 0)
        check_range("OracleConfig", "aoi_min", self.aoi_min, 0.0, 1.0, high_open=True)


@dataclass(frozen=True)
class _Clusters:
    labels: np.ndarray  # (H, W) int32 cluster of each cell, -1 outside any
    boxes: np.ndarray  # (K, 4) int64 row0, row1, col0, col1 (inclusive) of each cluster


def _clusters(truth: np.ndarray, aoi_min: float) -> _Clusters:
    labels, count = kernels.label_components(truth > aoi_min)
    rows, cols = np.nonzero(labels >= 0)
    lab = labels[rows, cols]
    boxes = np.empty((count, 4), dtype=np.int64)
    boxes[:, 0] = np.iinfo(np.int64).max
    boxes[:, 1] = -1
    boxes[:, 2] = np.iinfo(np.int64).max
    boxes[:, 3] = -1
    np.minimum.at(boxes[:, 0], lab, rows)
    np.maximum.at(boxes[:, 1], lab, rows)
    np.minimum.at(boxes[:, 2], lab, cols)
    np.maximum.at(boxes[:, 3], lab, cols)
    return _Clusters(labels, boxes)


class OraclePolicy:
    """Cluster tour with footprint-spaced passes, then greedy on the remaining truth mass."""

    name = "oracle"
    uses_ground_truth = True

    def __init__(self, config: OracleConfig | None = None) -> None:
        self.config = config if config is not None else OracleConfig()

    def reset(self, world: World) -> None:
        """Cluster the AoI of every map in use and start each mission's tour."""
        B = world.num_missions
        self.spacing = max(world.config.footprint_side - self.config.side_overlap, 1)
        self._clusters = {
            # AoI under a no-fly zone deeper than the camera reaches is left out
            int(m): _clusters(np.where(world.imageable[m], world.truth[m], 0), self.config.aoi_min)
            for m in np.unique(world.map_index)
        }
        self.targets = world.pos.copy()  # (B, 2) current waypoint of each mission
        self.finished = np.zeros(B, dtype=np.bool_)  # (B,) all AoI imaged: hover
        self._passes: list[deque[tuple[int, int, int]]] = [deque() for _ in range(B)]
        self._pass_end: list[tuple[int, int] | None] = [None] * B
        # per mission: the cluster last toured and its unimaged cells then, and the clusters a
        # tour did not shrink (behind no-fly zones its passes cannot reach): skipped from then on
        self._tour: list[tuple[int, int] | None] = [None] * B
        self._given_up: list[set[int]] = [set() for _ in range(B)]
        for b in range(B):
            self._advance(world, b)

    def act(self, world: World) -> IntArray:
        """Advance the plans of the missions that reached their waypoint; step towards the rest."""
        # a waypoint behind a no-fly zone the drone cannot reach counts as done
        arrived = at_target(world.pos, self.targets) | world.unreachable
        for b in np.flatnonzero(arrived & ~world.done & ~self.finished):
            self._advance(world, int(b))
        return world.step_towards(self.targets)

    def _advance(self, world: World, b: int) -> None:
        pos = (int(world.pos[b, 0]), int(world.pos[b, 1]))
        while True:
            end = self._pass_end[b]
            if end is not None:  # the drone stands at a pass start: fly the pass
                self._pass_end[b] = None
                if end != pos:
                    self.targets[b] = self._flyable(world, b, end)
                    return
                continue
            if self._passes[b]:
                row, lo, hi = self._passes[b].popleft()
                if not self._strip_has_aoi(world, b, row, lo, hi):
                    continue
                start, stop = (lo, hi) if abs(pos[1] - lo) <= abs(pos[1] - hi) else (hi, lo)
                self._pass_end[b] = (row, stop)
                if (row, start) != pos:
                    self.targets[b] = self._flyable(world, b, (row, start))
                    return
                continue
            if not self._plan_cluster(world, b, pos):
                self._plan_greedy(world, b)
                return

    @staticmethod
    def _flyable(world: World, b: int, cell: tuple[int, int]) -> IntArray:
        """``cell``, or the nearest flyable cell where a no-fly zone holds it."""
        return world.nearest_flyable(np.array([cell]), [b])[0]

    def _strip_has_aoi(self, world: World, b: int, row: int, lo: int, hi: int) -> bool:
        s = world.config.camera_half_size
        window = (slice(row - s, row + s + 1), slice(lo - s, hi + s + 1))
        m = world.map_index[b]
        aoi = (world.truth[m][window] > self.config.aoi_min) & world.imageable[m][window]
        return bool(np.any(aoi & ~world.seen[b][window]))

    def _plan_cluster(self, world: World, b: int, pos: tuple[int, int]) -> bool:
        """Queue the passes of the nearest cluster that still holds unimaged AoI."""
        m = int(world.map_index[b])
        clusters = self._clusters[m]
        if clusters.boxes.shape[0] == 0:
            return False
        inside = (clusters.labels >= 0) & ~world.seen[b]
        left = np.bincount(clusters.labels[inside], minlength=clusters.boxes.shape[0])
        last = self._tour[b]
        if last is not None and left[last[0]] >= last[1]:
            self._given_up[b].add(last[0])
        left[list(self._given_up[b])] = 0
        left[self._held(world, b)] = 0  # a fleet: clusters another drone of the mission tours
        todo = np.flatnonzero(left > 0)
        if todo.size == 0:
            return self._share_passes(world, b, pos)
        s = world.config.camera_half_size
        lo_r, hi_r, lo_c, hi_c = world.allowed_box
        boxes = clusters.boxes[todo]
        rows0 = np.clip(boxes[:, 0] + s, lo_r, hi_r)
        rows1 = np.maximum(np.clip(boxes[:, 1] - s, lo_r, hi_r), rows0)
        cols0 = np.clip(boxes[:, 2] + s, lo_c, hi_c)
        cols1 = np.maximum(np.clip(boxes[:, 3] - s, lo_c, hi_c), cols0)
        d_top, d_bottom = np.abs(rows0 - pos[0]), np.abs(rows1 - pos[0])
        corners = np.stack(
            [np.stack([rr, cc], axis=-1) for rr in (rows0, rows1) for cc in (cols0, cols1)],
            axis=1,
        )  # (clusters, 4, 2): the corners a tour of the box may start from
        dist = world.travel(corners[None], [b])[0].min(axis=1)
        k = int(np.argmin(dist))  # ties: the lowest cluster label (row-major first cell)
        self._tour[b] = (int(todo[k]), int(left[todo[k]]))
        r0, r1, c0, c1 = int(rows0[k]), int(rows1[k]), int(cols0[k]), int(cols1[k])
        # pass rows over the box, as the lawnmower lays them over the map
        rows = pass_rows(r0, r1, self.spacing)
        if d_bottom[k] < d_top[k]:
            rows = rows[::-1]
        self._passes[b].extend((int(r), c0, c1) for r in rows)
        return True

    def _partners(self, world: World, b: int) -> list[int]:
        """The other live drones of drone row b's mission (none in a single-drone world)."""
        K = drones_of(world)
        first = b - b % K
        return [o for o in range(first, first + K) if o != b and not world.done[o]]

    def _held(self, world: World, b: int) -> list[int]:
        """The clusters the other drones of b's mission are flying passes over."""
        return [
            tour[0]
            for o in self._partners(world, b)
            if (tour := self._tour[o]) is not None and (self._passes[o] or self._pass_end[o])
        ]

    def _share_passes(self, world: World, b: int, pos: tuple[int, int]) -> bool:
        """Take over the later half of the passes of the partner with the most passes left.

        A fleet's drone with no cluster of its own splits another drone's cluster with it: the
        partner keeps the passes it flies first, this drone flies the rest, from its nearer end.
        """
        partners = [o for o in self._partners(world, b) if len(self._passes[o]) >= 2]
        if not partners:
            return False
        o = max(partners, key=lambda q: len(self._passes[q]))
        queue = self._passes[o]
        keep = len(queue) - len(queue) // 2
        taken = [queue.pop() for _ in range(len(queue) - keep)][::-1]
        if abs(taken[-1][0] - pos[0]) < abs(taken[0][0] - pos[0]):
            taken = taken[::-1]
        self._passes[b].extend(taken)
        tour = self._tour[o]
        self._tour[b] = None if tour is None else (tour[0], tour[1] + 1)  # never "given up"
        return True

    def _plan_greedy(self, world: World, b: int) -> None:
        """Fly to the view with the most unimaged truth mass per step of travel (or finish)."""
        s = world.config.camera_half_size
        values = np.where(world.seen[b], 0.0, world.truth[world.map_index[b]].astype(np.float64))
        gain = footprint_sums(values, s)  # (H - 2s, W - 2s): views centred at (s + i, s + j)
        views = np.stack(list(np.indices(gain.shape)), axis=-1) + s
        travel = world.travel(views[None], [b])[0]
        score = np.where((gain > 1e-12) & (travel < UNREACHABLE), gain / (travel + 1.0), 0.0)
        claims = claims_of(world, np.array([b]), self.targets)
        if (
            claims.shape[1] > 0
        ):  # a fleet: skip views overlapping another drone's, while others remain
            free = np.where(claimed_cells(claims, views[None], claim_reach(world))[0], 0.0, score)
            if free.max() > 0.0:
                score = free
        best = int(np.argmax(score))
        if score.flat[best] <= 0.0:
            self.finished[b] = True
            return
        self.targets[b] = np.unravel_index(best, gain.shape)
        self.targets[b] += s


def footprint_sums(grid: np.ndarray, s: int) -> np.ndarray:
    """Sum of ``grid`` over the footprint of every allowed view (summed-area table)."""
    table = np.zeros((grid.shape[0] + 1, grid.shape[1] + 1), dtype=np.float64)
    table[1:, 1:] = grid.cumsum(axis=0).cumsum(axis=1)
    side = 2 * s + 1
    return table[side:, side:] - table[:-side, side:] - table[side:, :-side] + table[:-side, :-side]


def make_oracle(**options: object) -> Policy:
    """The ground-truth oracle; options: :class:`OracleConfig` fields."""
    return OraclePolicy(from_options(OracleConfig, options))
