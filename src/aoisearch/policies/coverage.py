"""Coverage baselines: the paper's ``sweep`` and the practitioner's footprint-spaced ``lawnmower``.

Both fly a boustrophedon over the allowed area (the cells where the footprint stays on the map):
horizontal passes joined by short moves down at alternating ends. They differ in the spacing of
the passes and in where they start:

- ``sweep`` (paper §V, "Sweeping policy"): flies from the start to the top-left allowed cell
  (rows first, then columns), then passes one row apart, so the zigzag itself never re-flies a cell
  (cells crossed on the way to the corner are flown again when a pass reaches them). With a 5 x 5
  footprint it re-images 4 of every 5 rows (BRIEF §4).
- ``lawnmower``: passes ``2s + 1 - side_overlap`` rows apart, so the footprints tile the map; it
  starts at the allowed-area corner nearest the drone (Manhattan; ties: top before bottom, left
  before right).

Pass rows, in the frame where the start corner is the top-left one, are ``s, s + d, s + 2d, ...``
and a last one at the allowed area's last row so that the bottom rows are imaged too. After the
last pass the whole map has been imaged (for the lawnmower) and the drone hovers: nothing is
left to gain.

With K drones per mission (:mod:`aoisearch.sim.fleet`) the passes are split into K strips of
consecutive passes, one per drone, each flown the same way (the lawnmower from the strip corner
nearest its drone).

Steps for the lawnmower to image a whole H x W map, from a start at Manhattan distance D to the
corner: ``D + P (W - 2s - 1) + (H - 2s - 1)`` with ``P = 1 + ceil((H - 2s - 1) / d)`` passes
(6,475 + D for the paper's 180 x 180 maps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aoisearch.config import check_int
from aoisearch.errors import ConfigError
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.claims import drones_of
from aoisearch.sim import World
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.types import IntArray


@dataclass(frozen=True, kw_only=True)
class LawnmowerConfig:
    """Options of the footprint-spaced lawnmower."""

    side_overlap: int = 0
    """Rows shared by the footprints of two neighbouring passes (0: they tile exactly)."""

    def __post_init__(self) -> None:
        check_int("LawnmowerConfig", "side_overlap", self.side_overlap, 0)


def pass_rows(first: int, last: int, spacing: int) -> IntArray:
    """Drone rows of passes over rows ``first..last``: ``first, first + d, ...`` then ``last``."""
    rows = [*range(first, last, spacing), last]
    return np.asarray(rows, dtype=np.int64)


def lawnmower_steps_to_image(height: int, width: int, s: int, spacing: int, approach: int) -> int:
    """Steps the lawnmower needs to image a whole map (see the module docstring)."""
    num_passes = 1 + math.ceil((height - 2 * s - 1) / spacing)
    return approach + num_passes * (width - 2 * s - 1) + (height - 2 * s - 1)


class BoustrophedonPolicy:
    """Horizontal back-and-forth passes over the allowed area, vectorised over the batch.

    Args:
        name: registered method name.
        spacing: rows between two passes; ``None`` spaces them by the world's footprint
            ``2s + 1`` minus ``side_overlap``.
        side_overlap: rows shared by neighbouring footprints when ``spacing`` is ``None``.
        nearest_corner: start at the corner nearest the drone (else always the top-left one).
    """

    uses_ground_truth = False

    def __init__(
        self, name: str, *, spacing: int | None, side_overlap: int = 0, nearest_corner: bool
    ) -> None:
        self.name = name
        self._spacing = spacing
        self.side_overlap = side_overlap
        self.nearest_corner = nearest_corner

    def reset(self, world: World) -> None:
        """Pick each mission's start corner and lay its passes out as waypoints."""
        footprint = world.config.footprint_side
        spacing = footprint - self.side_overlap if self._spacing is None else self._spacing
        if not 1 <= spacing <= footprint:
            raise ConfigError(
                f"{self.name}: pass spacing {spacing} must lie in [1, {footprint}] (the camera "
                "footprint); lower LawnmowerConfig.side_overlap accordingly"
            )
        self.spacing = spacing
        r0, r1, c0, c1 = world.allowed_box
        self.rows = pass_rows(r0, r1, spacing)
        B = world.num_missions
        self.strips = self._strips(world)  # (B,) pass rows each drone flies
        first = np.array([rows[0] for rows in self.strips], dtype=np.int64)
        last = np.array([rows[-1] for rows in self.strips], dtype=np.int64)
        r, c = world.pos[:, 0], world.pos[:, 1]
        # ties go to the top (left) corner, hence the strict comparisons
        self.flip_rows = (last - r) < (r - first) if self.nearest_corner else np.zeros(B, np.bool_)
        self.flip_cols = (c1 - c) < (c - c0) if self.nearest_corner else np.zeros(B, np.bool_)
        plans = [self._waypoints(world, b) for b in range(B)]
        longest = max(len(p) for p in plans)
        self.waypoints = np.zeros((B, longest, 2), dtype=np.int64)  # (B, P, 2) in flying order
        self.num_waypoints = np.array([len(p) for p in plans], dtype=np.int64)  # (B,)
        for b, points in enumerate(plans):
            self.waypoints[b, : len(points)] = points
        self.index = np.zeros(B, dtype=np.int64)  # (B,) next waypoint

    def _strips(self, world: World) -> list[IntArray]:
        """The pass rows of each drone row: all of them with one drone per mission.

        The K drones of a fleet's mission (:mod:`aoisearch.sim.fleet`) split the passes into K
        strips of consecutive passes (sizes differ by at most one); the drones, ordered by row,
        take them from the top down (the order-keeping match minimises the total row distance).
        """
        K = drones_of(world)
        if K == 1:
            return [self.rows] * world.num_missions
        if self.rows.size < K:
            raise ConfigError(
                f"{self.name}: {K} drones cannot split {self.rows.size} passes into strips; "
                f"fly at most {self.rows.size} drones per mission on these maps"
            )
        chunks = np.array_split(self.rows, K)
        strips: list[IntArray] = [self.rows] * world.num_missions
        for mission in range(world.num_missions // K):
            rows = np.arange(mission * K, (mission + 1) * K)
            order = rows[np.lexsort((world.pos[rows, 1], world.pos[rows, 0]))]
            for row, chunk in zip(order, chunks, strict=True):
                strips[row] = chunk
        return strips

    def _waypoints(self, world: World, b: int) -> np.ndarray:
        """The start corner, then both ends of every flyable run of every pass, in flying order.

        On a map without zones each pass is one run, so the drone flies the classic zigzag:
        to the corner (rows first), along a pass, down to the next one at the same end. A zone
        splits a pass into runs; the world's shortest paths carry the drone round it. Waypoints
        it cannot reach from its start (cut off by zones) are left out.
        """
        _, _, c0, c1 = world.allowed_box
        strip = self.strips[b]
        rows = strip[0] + strip[-1] - strip if self.flip_rows[b] else strip  # mirrored passes
        forward = not self.flip_cols[b]
        points = [(rows[0], c1 if self.flip_cols[b] else c0)]
        flyable = world.flyable[world.map_index[b]]
        for k, row in enumerate(rows):
            towards_c1 = forward if k % 2 == 0 else not forward
            line = flyable[row, c0 : c1 + 1]
            edges = np.flatnonzero(np.diff(np.concatenate([[False], line, [False]]).astype(int)))
            runs = [(c0 + s, c0 + e - 1) for s, e in zip(edges[::2], edges[1::2], strict=True)]
            if not towards_c1:
                runs = [(e, s) for s, e in runs[::-1]]
            points += [(row, col) for run in runs for col in run]
        cells = np.asarray(points, dtype=np.int64)
        if world.zoned[world.map_index[b]]:
            reach = world.travel(cells[None], [b])[0]
            cells = cells[reach < UNREACHABLE]
        return cells

    def act(self, world: World) -> IntArray:
        """One step of every mission towards its next waypoint (hover after the last one)."""
        lanes = np.arange(world.num_missions)
        while True:  # skip the waypoints the drones stand on (a run may be a single cell)
            live = self.index < self.num_waypoints
            target = self.waypoints[lanes, np.minimum(self.index, self.waypoints.shape[1] - 1)]
            arrived = live & np.all(target == world.pos, axis=1)
            if not arrived.any():
                break
            self.index[arrived] += 1
        target = np.where(live[:, None], target, world.pos)
        return world.step_towards(target)


def make_sweep(**options: object) -> Policy:
    """The paper's sweeping baseline (no options)."""
    if options:
        raise ConfigError(f"sweep takes no options; got {', '.join(sorted(options))}")
    return BoustrophedonPolicy("sweep", spacing=1, nearest_corner=False)


def make_lawnmower(**options: object) -> Policy:
    """The footprint-spaced lawnmower; options: :class:`LawnmowerConfig` fields."""
    config = from_options(LawnmowerConfig, options)
    return BoustrophedonPolicy(
        "lawnmower", spacing=None, side_overlap=config.side_overlap, nearest_corner=True
    )
