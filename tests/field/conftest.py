"""Shared fixtures of the field tests: the packaged tarp photo and a small synthetic scene."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from aoisearch.field import CameraDetector, GeoReference, ImageryScene
from aoisearch.scenario.resources import data_path

BLUE_RGB = (30, 70, 200)  # hue ≈ 112 (OpenCV), S ≈ 217, V = 200: passes the blue-tarp rule
SOIL_RGB = (130, 95, 60)  # hue ≈ 15: fails it


@pytest.fixture(autouse=True)
def _restore_mavlink_version() -> Iterator[None]:
    """pymavlink switches itself to MAVLink 2 process-wide on the first v2 packet: undo it."""
    had_v2 = "MAVLINK20" in os.environ
    yield
    if not had_v2 and "MAVLINK20" in os.environ:
        from pymavlink import mavutil

        del os.environ["MAVLINK20"]
        mavutil.set_dialect(mavutil.current_dialect)


@pytest.fixture(scope="session")
def photo_path() -> Path:
    """The packaged copy of ../shared/data/tarps/haiti_2010_camp_a.jpg (identical bytes)."""
    return data_path("haiti_2010_camp_a.jpg")


@pytest.fixture(scope="session")
def photo_scene(photo_path: Path) -> ImageryScene:
    """The tarp photo at 25 px (2 m) cells: a 25 x 33 grid, a 10 m footprint of 5 x 5 cells."""
    return ImageryScene.from_file(photo_path, 25, metres_per_px=0.08)


def synthetic_rgb(height_px: int, width_px: int, seed: int = 0) -> np.ndarray:
    """Noisy soil with a few blue rectangles, as uint8 RGB."""
    rng = np.random.default_rng(seed)
    rgb = np.empty((height_px, width_px, 3), dtype=np.uint8)
    rgb[:] = SOIL_RGB
    rgb = np.clip(rgb + rng.integers(-15, 16, rgb.shape), 0, 255).astype(np.uint8)
    for _ in range(12):
        h, w = rng.integers(3, 20, 2)
        y, x = rng.integers(0, height_px - h), rng.integers(0, width_px - w)
        rgb[y : y + h, x : x + w] = BLUE_RGB
    return rgb


@pytest.fixture(scope="session")
def synthetic_scene() -> ImageryScene:
    """A 20 x 24-cell scene of 6 px cells with blue tarps, 0.5 m per pixel (3 m cells)."""
    return ImageryScene.from_array(
        synthetic_rgb(120, 144, seed=3), 6, CameraDetector.blue_tarp(), metres_per_px=0.5
    )


@pytest.fixture
def geo() -> GeoReference:
    """A tilted grid near Port-au-Prince."""
    return GeoReference(origin_lat=18.54, origin_lon=-72.34, cell_m=3.0, heading_deg=37.0)
