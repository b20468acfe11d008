"""Rewards of the three tasks as pure, vectorised functions of a world step (BRIEF §3).

Every function takes the batched world's :class:`~aoisearch.sim.StepInfo` (and the per-mission
cell values the reward is computed from) and returns a ``(B,)`` float64 array, so the Gymnasium
environments, the adaptive controller and the training code can all score a batched
:class:`~aoisearch.sim.World` the same way. Missions that did not act this step score 0. The
per-step terms run in one compiled pass over the batch (a dozen NumPy temporaries per step were
a measurable share of a B = 1024 step).

The revisit penalty is ``-revisit_penalty * V(x)`` as the paper writes it (``revisit_scaling =
'visits'``, the default), with ``V`` of the revisited cell *before* the step: ``n / (n + 1)``, or 1
under binary visit counts; ``'flat'`` applies the full penalty on every revisit, as the authors'
code does. A hover or a blocked move pays the hover penalty instead (never both).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from aoisearch.config import check_choice, check_range
from aoisearch.sim import StepInfo, World
from aoisearch.types import Float64Array, FloatArray, IntArray

REVISIT_SCALINGS = ("visits", "flat")
REWARD_SOURCES = ("detector", "truth")


@dataclass(frozen=True, kw_only=True)
class NavigateRewardConfig:
    """R_n of target-directed navigation; defaults from the authors' code (BRIEF §3)."""

    aoi_scale: float = 100.0
    """A new cell holding AoI (p > aoi_threshold) earns ``aoi_scale * p``."""
    revisit_penalty: float = 25.0
    """Paid (times V(x) under 'visits') when the drone moves onto a cell it has stood on."""
    revisit_scaling: str = "visits"
    """'visits': the penalty is scaled by V(x) of the revisited cell (the paper); 'flat': not."""
    hover_penalty: float = 25.0
    """Paid for a hover or a move blocked by the map's edge."""
    local_target_bonus: float = 700.0
    """Earned when the local target T_L comes inside the camera footprint."""
    region_bonus: float = 100.0
    """Earned when the drone reaches its target region (ends the episode)."""

    def __post_init__(self) -> None:
        owner = "NavigateRewardConfig"
        for name in ("aoi_scale", "revisit_penalty", "hover_penalty"):
            check_range(owner, name, getattr(self, name), 0.0)
        check_range(owner, "local_target_bonus", self.local_target_bonus)
        check_range(owner, "region_bonus", self.region_bonus)
        check_choice(owner, "revisit_scaling", self.revisit_scaling, REVISIT_SCALINGS)


@dataclass(frozen=True, kw_only=True)
class ExploitRewardConfig:
    """R_e of AoI exploitation; defaults from the authors' code (BRIEF §3)."""

    aoi_scale: float = 400.0
    """A new cell holding AoI (p > aoi_threshold) earns ``aoi_scale * p`` (the code's 200 * 2p)."""
    revisit_penalty: float = 10.0
    """Paid (times V(x) under 'visits') when the drone moves onto a cell it has stood on."""
    revisit_scaling: str = "visits"
    """'visits': the penalty is scaled by V(x) of the revisited cell (the paper); 'flat': not."""
    hover_penalty: float = 10.0
    """Paid for a hover or a move blocked by the map's edge."""
    coverage_bonus: float = 200.0
    """At the episode's end: ``coverage_bonus * (fraction of the region's cells imaged)``."""

    def __post_init__(self) -> None:
        owner = "ExploitRewardConfig"
        for name in ("aoi_scale", "revisit_penalty", "hover_penalty", "coverage_bonus"):
            check_range(owner, name, getattr(self, name), 0.0)
        check_choice(owner, "revisit_scaling", self.revisit_scaling, REVISIT_SCALINGS)


def cell_values(world: World, info: StepInfo, source: str) -> FloatArray:
    """(B,) value p of each drone's cell after the step, seen by the detector or in the truth."""
    if source == "detector":
        return info.cell_value
    return world.truth[world.map_index, world.pos[:, 0], world.pos[:, 1]]


@nb.njit(cache=True, nogil=True)
def _leg_reward_kernel(
    active, moved, prev_visits, p, reached, in_region, aoi_scale, revisit_penalty,
    flat_revisits, hover_penalty, target_bonus, region_bonus, aoi_threshold, out,
):  # fmt: skip  # pragma: no cover - jitted
    """R_n (or R_e with zero bonuses) of every mission, one pass (no temporaries)."""
    for b in range(active.shape[0]):
        if not active[b]:
            out[b] = 0.0
            continue
        prev = prev_visits[b]
        r = 0.0
        if prev == 0 and p[b] > aoi_threshold:
            r += aoi_scale * np.float64(p[b])
        if not moved[b]:
            r -= hover_penalty
        elif prev > 0:
            r -= revisit_penalty * (1.0 if flat_revisits else prev / (prev + 1.0))
        if reached[b]:
            r += target_bonus
        if in_region[b]:
            r += region_bonus
        out[b] = r


def _leg_reward(
    info: StepInfo,
    p: FloatArray,
    *,
    aoi_scale: float,
    revisit_penalty: float,
    flat_revisits: bool,
    hover_penalty: float,
    target_bonus: float,
    region_bonus: float,
    aoi_threshold: float,
) -> Float64Array:
    out = np.empty(info.active.shape[0], dtype=np.float64)
    _leg_reward_kernel(
        info.active, info.moved, info.prev_visits, np.asarray(p, dtype=np.float32),
        info.reached_target, info.in_target_region, float(aoi_scale), float(revisit_penalty),
        bool(flat_revisits), float(hover_penalty), float(target_bonus), float(region_bonus),
        float(aoi_threshold), out,
    )  # fmt: skip
    return out


def navigate_reward(
    info: StepInfo,
    p: FloatArray,
    config: NavigateRewardConfig,
    *,
    aoi_threshold: float,
    binary_visits: bool = False,
) -> Float64Array:
    """(B,) R_n of one step.

    Args:
        info: the world's step outputs.
        p: (B,) value of each drone's new cell (see :func:`cell_values`).
        config: the reward constants.
        aoi_threshold: epsilon, a cell holds AoI when p exceeds it (``WorldConfig.aoi_threshold``).
        binary_visits: V is binary (1 on any revisit) rather than graded.
    """
    return _leg_reward(
        info,
        p,
        aoi_scale=config.aoi_scale,
        revisit_penalty=config.revisit_penalty,
        flat_revisits=config.revisit_scaling == "flat" or binary_visits,
        hover_penalty=config.hover_penalty,
        target_bonus=config.local_target_bonus,
        region_bonus=config.region_bonus,
        aoi_threshold=aoi_threshold,
    )


def exploit_reward(
    info: StepInfo,
    p: FloatArray,
    config: ExploitRewardConfig,
    *,
    aoi_threshold: float,
    binary_visits: bool = False,
) -> Float64Array:
    """(B,) R_e of one step, without the end-of-episode bonus (:func:`exploit_end_bonus`)."""
    return _leg_reward(
        info,
        p,
        aoi_scale=config.aoi_scale,
        revisit_penalty=config.revisit_penalty,
        flat_revisits=config.revisit_scaling == "flat" or binary_visits,
        hover_penalty=config.hover_penalty,
        target_bonus=0.0,
        region_bonus=0.0,
        aoi_threshold=aoi_threshold,
    )


def region_imaged_fraction(world: World, missions: IntArray, regions: IntArray) -> Float64Array:
    """(len(missions),) fraction of each listed mission's region that has been imaged."""
    cells = world.segmentation.num_cells[regions]
    return world.region_imaged[missions, regions] / cells.astype(np.float64)


def exploit_end_bonus(fraction: Float64Array, config: ExploitRewardConfig) -> Float64Array:
    """The bonus of the missions whose episode ends: ``coverage_bonus * fraction``.

    Args:
        fraction: (M,) fraction of the exploited region imaged, for the M ending missions
            (:func:`region_imaged_fraction`).
        config: the reward constants.
    """
    return config.coverage_bonus * fraction


def mission_reward(info: StepInfo, aoi_total: Float64Array, scale: float = 1.0) -> Float64Array:
    """(B,) AoI coverage gained this step (truth mass newly imaged / the map's truth mass).

    Args:
        info: the world's step outputs.
        aoi_total: (B,) truth mass of each mission's map (``world.aoi_total[world.map_index]``).
        scale: multiplies the reward (coverage gains are small numbers).
    """
    gain = np.divide(
        info.new_truth, aoi_total, out=np.zeros(aoi_total.shape[0]), where=aoi_total > 0
    )
    return scale * gain
