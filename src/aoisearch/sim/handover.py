"""The hand-over rules between target-directed navigation (pi_n) and AoI exploitation (pi_r).

Shared by the Exploit-v1 environment and every controller of the selector / navigate / exploit
framework, so the rules live in one place (BRIEF §3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aoisearch.config import check_int, check_range
from aoisearch.types import BoolArray, Float64Array, IntArray


@dataclass(frozen=True, kw_only=True)
class HandoverConfig:
    """When each sub-policy hands over; defaults from the authors' code (BRIEF §3)."""

    navigate_max_steps: int = 300
    """kappa_1: the most steps pi_n flies towards one target region."""
    check_every: int = 100
    """kappa_2: steps between two evaluations of the selector during exploitation."""
    exploit_max_steps: int = 500
    """The most steps pi_r exploits one region."""
    min_gain: float = 0.005
    """Exploitation ends at a check when the AoI gain since the last check is below this and the
    selector's best region is no longer the current one."""

    def __post_init__(self) -> None:
        owner = "HandoverConfig"
        check_int(owner, "navigate_max_steps", self.navigate_max_steps, 1)
        check_int(owner, "check_every", self.check_every, 1)
        check_int(owner, "exploit_max_steps", self.exploit_max_steps, 1)
        check_range(owner, "min_gain", self.min_gain, 0.0, 1.0)


def exploit_gain(
    aoi_seen_now: IntArray, aoi_seen_before: IntArray, region_cells: IntArray
) -> Float64Array:
    """AoI gain of exploitation over one check interval, from what the drone knows.

    The drone cannot know the ground-truth coverage, so the gain is the number of AoI cells
    (detector value above the world's ``aoi_threshold``) newly imaged in the region being
    exploited, as a fraction of that region's cells.

    Args:
        aoi_seen_now: (B,) imaged AoI cells of the exploited region now.
        aoi_seen_before: (B,) the same count at the previous check.
        region_cells: (B,) cells of the exploited region.
    """
    return (aoi_seen_now - aoi_seen_before) / np.maximum(region_cells, 1).astype(np.float64)


def exploit_should_end(
    gain: Float64Array,
    best_region: IntArray,
    current_region: IntArray,
    config: HandoverConfig,
) -> BoolArray:
    """(B,) the kappa_2 rule: the gain fell below ``min_gain`` and the best region moved on."""
    return (gain < config.min_gain) & (best_region != current_region)
