"""Typed, validated configuration of the world and of the region selector."""

from __future__ import annotations

import functools
from dataclasses import dataclass

from aoisearch.config import check_choice, check_int, check_range
from aoisearch.sim.layout import StateLayout

VISIT_ENCODINGS = ("graded", "binary")
COVERAGE_MEASURES = ("flown", "imaged")
AOI_MEASURES = ("per_flown", "remaining")


@dataclass(frozen=True, kw_only=True)
class WorldConfig:
    """The batched world's parameters; the defaults are the paper's (BRIEF §2)."""

    camera_half_size: int = 2
    """s: the camera sees the (2s+1) x (2s+1) cells centred on the drone."""
    budget_steps: int = 18_000
    """T: the number of actions (moves or hovers) a mission may take."""
    region_rows: int = 3
    """Number of region rows of the map segmentation."""
    region_cols: int = 3
    """Number of region columns of the map segmentation."""
    start_low: int = 12
    """Smallest start row/column (inclusive), clipped to the allowed area."""
    start_high: int = 47
    """Largest start row/column (inclusive), clipped to the allowed area."""
    aoi_threshold: float = 0.5
    """epsilon: a detector value above it counts as AoI (for beta and the reward's AoI test)."""
    visit_encoding: str = "graded"
    """How visit counts n become V: 'graded' n/(n+1) or 'binary' (1 once visited)."""
    mark_drone: bool = True
    """Mark the drone's own cell in the egocentric map (it moves inside the window)."""
    record_history: bool = True
    """Keep the per-step history of every metric (for curves); costs (B, T+1) floats per metric."""
    return_home: bool = False
    """Fly each drone home when its remaining budget comes down to the shortest flyable path
    home plus ``reserve_steps``; the mission ends on landing (:mod:`aoisearch.sim.battery`)."""
    reserve_steps: int = 0
    """Budget steps a drone still holds when it lands home (with ``return_home``)."""

    def __post_init__(self) -> None:
        owner = "WorldConfig"
        check_int(owner, "camera_half_size", self.camera_half_size, 0, 50)
        check_int(owner, "budget_steps", self.budget_steps, 1, 10_000_000)
        check_int(owner, "region_rows", self.region_rows, 1, 1000)
        check_int(owner, "region_cols", self.region_cols, 1, 1000)
        check_int(owner, "start_low", self.start_low, 0)
        check_int(owner, "start_high", self.start_high, self.start_low)
        check_range(owner, "aoi_threshold", self.aoi_threshold, 0.0, 1.0)
        check_choice(owner, "visit_encoding", self.visit_encoding, VISIT_ENCODINGS)
        check_int(owner, "reserve_steps", self.reserve_steps, 0, self.budget_steps - 1)

    @property
    def footprint_side(self) -> int:
        """Side of the camera footprint, 2s+1."""
        return 2 * self.camera_half_size + 1

    @property
    def ego_side(self) -> int:
        """Side of the egocentric map m_t, (2s+1)^2 (25 for s = 2)."""
        return self.footprint_side**2

    @property
    def ego_half_size(self) -> int:
        """Half side of m_t: the drone may be this far from the window's centre."""
        return self.ego_side // 2

    @property
    def num_regions(self) -> int:
        """N, the number of regions."""
        return self.region_rows * self.region_cols

    @property
    def num_footprint_cells(self) -> int:
        """(2s+1)^2, the length of the observation o_t."""
        return self.footprint_side**2

    def state_layout(self, *, with_offset: bool = True) -> StateLayout:
        """Names and slices of the state vector (with the offset to T_L: navigation's)."""
        return _state_layout(self.num_footprint_cells, with_offset)

    @property
    def state_size(self) -> int:
        """Length of the navigation state: o_t, V of 4 neighbours, offset to T_L (31 for s = 2)."""
        return self.state_layout().size


@functools.cache
def _state_layout(num_footprint_cells: int, with_offset: bool) -> StateLayout:
    """One checked (frozen) layout per size: the envs ask for it on every step."""
    return StateLayout(num_footprint_cells, with_offset)


@dataclass(frozen=True, kw_only=True)
class SelectorConfig:
    """Weights of the region selector, paper Eq. 5; defaults from the authors' code (BRIEF §3)."""

    coverage_weight: float = -1500.0
    """omega_1 (a cost, <= 0) on alpha_i, the fraction of the region flown over."""
    aoi_weight: float = 100.0
    """omega_2 (a gain, >= 0) on beta_i, the AoI cells seen per flown cell of the region."""
    distance_weight: float = -2.0
    """omega_3 (a cost, <= 0) per cell of Euclidean distance to the region's centroid."""
    current_region_weight: float = -100.0
    """Added to the score of the region the drone is already in."""
    coverage_measure: str = "flown"
    """alpha_i: 'flown' (the authors' code: fraction of the region stood on) or 'imaged'
    (fraction of the region ever inside the footprint)."""
    aoi_measure: str = "per_flown"
    """beta_i: 'per_flown' (the authors' code: AoI cells seen per flown cell) or 'remaining'
    (AoI density seen in the region times its unimaged fraction: the AoI still to be found)."""

    @property
    def is_paper(self) -> bool:
        """True when alpha and beta are measured as in the authors' code."""
        return self.coverage_measure == "flown" and self.aoi_measure == "per_flown"

    def __post_init__(self) -> None:
        owner = "SelectorConfig"
        check_choice(owner, "coverage_measure", self.coverage_measure, COVERAGE_MEASURES)
        check_choice(owner, "aoi_measure", self.aoi_measure, AOI_MEASURES)
        check_range(owner, "coverage_weight", self.coverage_weight, None, 0.0)
        check_range(owner, "aoi_weight", self.aoi_weight, 0.0, None)
        check_range(owner, "distance_weight", self.distance_weight, None, 0.0)
        check_range(owner, "current_region_weight", self.current_region_weight)
