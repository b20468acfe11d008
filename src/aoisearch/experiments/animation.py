"""An animated GIF of one mission: the map, the drone (or all K drones), the imaged area growing.

Frames are composed directly as RGB arrays with NumPy (one image per frame, no plotting library on
the loop) and written with Pillow, so a whole 18,000-step mission animates in a few seconds.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from aoisearch.fileio import atomic_write
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.fleet import FleetWorld, check_drones

_GROUND = np.array([238, 232, 214], dtype=np.float32)  # bare ground
_AOI = np.array([196, 30, 30], dtype=np.float32)  # full AoI
_FLOWN = np.array([40, 70, 190], dtype=np.float32)  # the drone's track
_DRONE = np.array([255, 200, 0], dtype=np.uint8)


def _frame(truth: np.ndarray, seen: np.ndarray, visits: np.ndarray, pos: np.ndarray, scale: int):
    """One RGB frame; ``visits`` are the drones' summed counts, ``pos`` (K, 2) their cells."""
    g = truth[..., None]
    rgb = _GROUND * (1.0 - g) + _AOI * g
    rgb = np.where(seen[..., None], rgb, rgb * 0.35)  # never imaged: dimmed
    flown = np.minimum(visits, 3)[..., None] / 3.0
    rgb = np.where(
        visits[..., None] > 0, rgb * (1 - 0.55 - 0.3 * flown) + _FLOWN * (0.55 + 0.3 * flown), rgb
    )
    img = np.repeat(np.repeat(rgb.clip(0, 255).astype(np.uint8), scale, 0), scale, 1)
    half = max(2, scale)
    for row, col in np.asarray(pos).reshape(-1, 2):  # every drone of the mission
        r, c = int(row) * scale, int(col) * scale
        img[max(r - half, 0) : r + scale + half, max(c - half, 0) : c + scale + half] = _DRONE
    return img


@contextlib.contextmanager
def _one_torch_thread() -> Iterator[None]:
    """One mission is a batch of one: torch's thread pool only spins (measured: a 6,000-step
    adaptive mission took 125 s with 2 threads beside another busy process, 14 s with 1)."""
    torch = sys.modules.get("torch")
    if torch is None:
        yield
        return
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def animate_mission(
    policy: Any,
    aoi_map: Any,
    out: str | Path,
    *,
    seed: int = 0,
    config: WorldConfig | None = None,
    num_frames: int = 120,
    scale: int = 2,
    frame_ms: int = 60,
    drones: int = 1,
) -> Path:
    """Fly one mission of ``policy`` over ``aoi_map`` and write it as a looping GIF.

    Args:
        policy: any :class:`aoisearch.policies.Policy`.
        aoi_map: the map (``truth`` and ``detector`` grids).
        out: the GIF to write (atomically).
        seed: the mission's seed (start cell).
        config: the world (default: the paper's, 18,000 steps).
        num_frames: frames over the whole mission (the last one shows the end).
        scale: pixels per cell.
        frame_ms: display time of each frame.
        drones: K drones sharing the mission (a :class:`~aoisearch.sim.fleet.FleetWorld`; the
            policy's K-drone form); every drone is drawn, the tracks of all of them.

    Returns:
        The path written.
    """
    config = config if config is not None else WorldConfig()
    K = check_drones(drones)
    world = World([aoi_map], 1, config) if K == 1 else FleetWorld([aoi_map], 1, config, drones=K)
    world.reset([seed])
    truth = world.truth[0]
    every = max(1, world.config.budget_steps // max(num_frames - 1, 1))

    def frame() -> np.ndarray:
        visits = world.visits[0] if K == 1 else world.visits.sum(axis=0)
        return _frame(truth, world.seen[0], visits, world.pos, scale)

    frames = [frame()]
    with _one_torch_thread():
        policy.reset(world)
        while not world.done.all():
            world.step(policy.act(world))
            if world.steps[0] % every == 0 or world.done.all():
                frames.append(frame())
    images = [
        Image.fromarray(f).quantize(colors=64, method=Image.Quantize.MEDIANCUT) for f in frames
    ]
    durations = [frame_ms] * (len(images) - 1) + [frame_ms * 25]  # hold the last frame
    return atomic_write(
        out,
        lambda f: images[0].save(
            f, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0
        ),
    )
