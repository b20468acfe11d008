"""The mission GIF draws every drone of the mission."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from aoisearch.experiments.animation import animate_mission
from aoisearch.policies import make_policy
from aoisearch.sim import WorldConfig
from aoisearch.sim.fleet import FleetWorld
from aoisearch.testing import random_map

DRONE = np.array([255, 200, 0])


def _first_frame(path: Path) -> np.ndarray:
    with Image.open(path) as gif:
        gif.seek(0)
        return np.asarray(gif.convert("RGB")).astype(int)


def test_the_gif_shows_all_drones(tmp_path: Path) -> None:
    aoi_map, config, scale = random_map(40, 40, seed=3), WorldConfig(budget_steps=60), 3
    out = animate_mission(make_policy("lawnmower"), aoi_map, tmp_path / "fleet.gif", seed=2,
                          config=config, num_frames=6, scale=scale, drones=3)  # fmt: skip
    starts = FleetWorld([aoi_map], 1, config, drones=3)
    starts.reset([2])
    frame = _first_frame(out)
    drone_pixels = np.abs(frame - DRONE).sum(axis=2) < 40
    for r, c in starts.pos:
        assert drone_pixels[r * scale + 1, c * scale + 1], (r, c)
    with Image.open(out) as gif:
        assert gif.n_frames >= 6
    single = animate_mission(make_policy("lawnmower"), aoi_map, tmp_path / "one.gif", seed=2,
                             config=config, num_frames=6, scale=scale)  # fmt: skip
    one = np.abs(_first_frame(single) - DRONE).sum(axis=2) < 40
    assert one.sum() < drone_pixels.sum()
    r, c = starts.pos[0]
    assert one[r * scale + 1, c * scale + 1]
