"""An RGB picture of one mission: the map, what has been imaged and flown, the drone."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aoisearch.sim import World
from aoisearch.types import IntArray

_FLOWN = np.array([40, 170, 255], dtype=np.float32)
_AOI = np.array([255, 150, 40], dtype=np.float32)
_DRONE = np.array([255, 30, 30], dtype=np.uint8)
_TARGET = np.array([255, 0, 255], dtype=np.uint8)
_REGION = np.array([255, 230, 0], dtype=np.uint8)


def render_frame(
    world: World, mission: int, scale: int = 3, *, rows: Sequence[int] | IntArray | None = None
) -> np.ndarray:
    """An (H*scale, W*scale, 3) uint8 image of one mission.

    The ground truth is drawn grey (bright = AoI) and dimmed where it has never been imaged,
    the imaged AoI is tinted orange, the flown cells blue, the target region is outlined in
    yellow, T_L is magenta and the drone's footprint red.

    Args:
        world: the batched world.
        mission: the row of the mission's drone.
        scale: pixels per cell.
        rows: the rows of all the drones to draw (a fleet's mission, which share what is
            imaged: :class:`~aoisearch.sim.fleet.FleetWorld`); each drone's flown cells, target
            region, T_L and footprint are drawn. Default ``[mission]``.
    """
    drones = [int(mission)] if rows is None else [int(r) for r in rows]
    b = drones[0]
    truth = world.truth[world.map_index[b]]
    grey = (40.0 + 180.0 * truth)[..., None].repeat(3, axis=2)
    seen = world.seen[b]
    image = np.where(seen[..., None], grey, 0.35 * grey)
    aoi = seen & (truth > world.config.aoi_threshold)
    image[aoi] = 0.5 * image[aoi] + 0.5 * _AOI
    flown = (world.visits[drones] > 0).any(axis=0)
    image[flown] = 0.4 * image[flown] + 0.6 * _FLOWN
    image = image.astype(np.uint8)
    s = world.config.camera_half_size
    for d in drones:
        r0, r1, c0, c1 = world.segmentation.bounds(int(world.target_region[d]))
        image[[r0, r1 - 1], c0:c1] = _REGION
        image[r0:r1, [c0, c1 - 1]] = _REGION
    for d in drones:
        tr, tc = world.local_target[d]
        image[tr, tc] = _TARGET
    for d in drones:
        r, c = world.pos[d]
        image[r - s : r + s + 1, [c - s, c + s]] = _DRONE
        image[[r - s, r + s], c - s : c + s + 1] = _DRONE
        image[r, c] = _DRONE
    return np.ascontiguousarray(image.repeat(scale, axis=0).repeat(scale, axis=1))
