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
from aoisearch.policies.moves import flip_actions
from aoisearch.sim import Action, World
from aoisearch.types import IntArray

_APPROACH, _PASSES, _DONE = 0, 1, 2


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
        """Pick each mission's start corner and plan the passes."""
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
        if self.nearest_corner:
            r, c = world.pos[:, 0], world.pos[:, 1]
            # ties go to the top (left) corner, hence the strict comparisons
            self.flip_rows = (r1 - r) < (r - r0)
            self.flip_cols = (c1 - c) < (c - c0)
        else:
            self.flip_rows = np.zeros(B, dtype=np.bool_)
            self.flip_cols = np.zeros(B, dtype=np.bool_)
        self.phase = np.full(B, _APPROACH, dtype=np.int64)  # (B,) approach / passes / done
        self.pass_index = np.zeros(B, dtype=np.int64)  # (B,) current pass k

    def act(self, world: World) -> IntArray:
        """One step of every mission's boustrophedon."""
        r0, r1, c0, c1 = world.allowed_box
        # work in the mirrored frame where the start corner is the top-left one
        r = np.where(self.flip_rows, r0 + r1 - world.pos[:, 0], world.pos[:, 0])
        c = np.where(self.flip_cols, c0 + c1 - world.pos[:, 1], world.pos[:, 1])
        phase, k = self.phase, self.pass_index
        phase[(phase == _APPROACH) & (r == r0) & (c == c0)] = _PASSES
        going_right = k % 2 == 0
        end_col = np.where(going_right, c1, c0)
        row_k = self.rows[np.minimum(k, len(self.rows) - 1)]
        at_end = (phase == _PASSES) & (r == row_k) & (c == end_col)
        last = k + 1 >= len(self.rows)
        k[at_end & ~last] += 1
        phase[at_end & last] = _DONE
        going_right = k % 2 == 0
        row_k = self.rows[np.minimum(k, len(self.rows) - 1)]
        act = np.full(world.num_missions, int(Action.HOVER), dtype=np.int64)
        approach = phase == _APPROACH
        act[approach & (c > c0)] = int(Action.LEFT)
        act[approach & (r > r0)] = int(Action.BACK)  # rows first: this overrides LEFT
        passing = phase == _PASSES
        act[passing] = np.where(
            r[passing] < row_k[passing],
            int(Action.FORWARD),
            np.where(going_right[passing], int(Action.RIGHT), int(Action.LEFT)),
        )
        return flip_actions(act, self.flip_rows, self.flip_cols)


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
