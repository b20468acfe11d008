"""An RGB picture of one mission: the map, what has been imaged and flown, the drone."""

from __future__ import annotations

import numpy as np

from aoisearch.sim import World

_FLOWN = np.array([40, 170, 255], dtype=np.float32)
_AOI = np.array([255, 150, 40], dtype=np.float32)
_DRONE = np.array([255, 30, 30], dtype=np.uint8)
_TARGET = np.array([255, 0, 255], dtype=np.uint8)
_REGION = np.array([255, 230, 0], dtype=np.uint8)


def render_frame(world: World, mission: int, scale: int = 3) -> np.ndarray:
    """An (H*scale, W*scale, 3) uint8 image of one mission.

    The ground truth is drawn grey (bright = AoI) and dimmed where it has never been imaged,
    the imaged AoI is tinted orange, the flown cells blue, the target region is outlined in
    yellow, T_L is magenta and the drone's footprint red.
    """
    b = int(mission)
    truth = world.truth[world.map_index[b]]
    grey = (40.0 + 180.0 * truth)[..., None].repeat(3, axis=2)
    seen = world.seen[b]
    image = np.where(seen[..., None], grey, 0.35 * grey)
    aoi = seen & (truth > world.config.aoi_threshold)
    image[aoi] = 0.5 * image[aoi] + 0.5 * _AOI
    flown = world.visits[b] > 0
    image[flown] = 0.4 * image[flown] + 0.6 * _FLOWN
    image = image.astype(np.uint8)
    r0, r1, c0, c1 = world.segmentation.bounds(int(world.target_region[b]))
    image[[r0, r1 - 1], c0:c1] = _REGION
    image[r0:r1, [c0, c1 - 1]] = _REGION
    tr, tc = world.local_target[b]
    image[tr, tc] = _TARGET
    s = world.config.camera_half_size
    r, c = world.pos[b]
    image[r - s : r + s + 1, [c - s, c + s]] = _DRONE
    image[[r - s, r + s], c - s : c + s + 1] = _DRONE
    image[r, c] = _DRONE
    return np.ascontiguousarray(image.repeat(scale, axis=0).repeat(scale, axis=1))
