"""The region selector of paper Eq. 5 for the few missions that pick a region this step.

:func:`best_regions` is the selector the environments and controllers call when some missions
start a leg: a compiled pass over just those missions, for every measure of
:class:`~aoisearch.sim.SelectorConfig`, equal to the argmax of :meth:`World.selector_scores`
(:func:`aoisearch.sim.regions.region_scores`; the tests check the two agree). Ties go to the
lowest region index. A fleet's drone passes the regions other drones of its mission hold as
``held``: the selector skips them.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.config import SelectorConfig
from aoisearch.sim.world import World
from aoisearch.types import BoolArray, IntArray


def best_regions(
    world: World,
    missions: IntArray,
    config: SelectorConfig,
    exclude_current: bool,
    held: BoolArray | None = None,
) -> IntArray:
    """(len(missions),) the selector's best region (paper Eq. 5) for the listed missions.

    ``held`` (len(missions), N): regions the selector skips for each listed mission (a fleet's
    drone skips the regions other drones of its mission hold: :func:`aoisearch.policies.claims.
    held_regions`); a mission whose every region is skipped chooses among all of them.
    """
    if held is None:
        held = np.zeros((missions.size, 0), dtype=np.bool_)
    elif held.shape[1]:
        skipped = np.array(held, dtype=np.bool_)
        if exclude_current:
            skipped[np.arange(missions.size), world.current_region[missions]] = True
        held = np.where(skipped.all(axis=1, keepdims=True), False, held)
    seg, out = world.segmentation, np.empty(missions.size, dtype=np.int64)
    _best_regions(
        np.ascontiguousarray(missions, dtype=np.int64), world.region_flown,
        world.region_aoi_seen, world.region_imaged, seg.num_cells, seg.centroids, seg.region_id,
        world.pos, float(config.coverage_weight), float(config.aoi_weight),
        float(config.distance_weight), float(config.current_region_weight),
        config.coverage_measure == "imaged", config.aoi_measure == "remaining",
        bool(exclude_current), held, out,
    )  # fmt: skip
    return out


@nb.njit(cache=True, nogil=True)
def _best_regions(
    missions, region_flown, region_aoi_seen, region_imaged, num_cells, centroids, region_id, pos,
    coverage_weight, aoi_weight, distance_weight, current_region_weight, imaged_coverage,
    remaining_aoi, exclude_current, held, out,
):  # fmt: skip  # pragma: no cover - jitted
    """out[i]: the selector's best region (paper Eq. 5) for mission ``missions[i]``.

    The same scores as :func:`aoisearch.sim.regions.region_scores` over
    :func:`aoisearch.sim.regions.region_features` and
    :func:`aoisearch.sim.regions.measured_features` (the same float64 operations in the same
    order: the tests check it against them), in one pass over the few missions that restart
    each step; ties go to the lowest region index.
    """
    for i in range(missions.shape[0]):
        b = missions[i]
        r = pos[b, 0]
        c = pos[b, 1]
        current = region_id[r, c]
        best = -np.inf
        arg = 0
        for k in range(num_cells.shape[0]):
            if (exclude_current and k == current) or (held.shape[1] > 0 and held[i, k]):
                continue
            flown = np.float64(region_flown[b, k])
            imaged = region_imaged[b, k] / np.float64(num_cells[k])
            alpha = imaged if imaged_coverage else flown / num_cells[k]
            if remaining_aoi:
                beta = region_aoi_seen[b, k] / np.float64(max(region_imaged[b, k], 1))
                beta = beta * (1.0 - imaged)
            else:
                beta = region_aoi_seen[b, k] / max(flown, 1.0)
            dr = r - centroids[k, 0]
            dc = c - centroids[k, 1]
            zeta = np.sqrt(dr * dr + dc * dc)
            score = coverage_weight * alpha + aoi_weight * beta + distance_weight * zeta
            if k == current:
                score += current_region_weight
            if score > best:
                best = score
                arg = k
        out[i] = arg
