"""ImageryScene: the World's detector grid is exactly the camera's view of the photo."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.field.conftest import synthetic_rgb

from aoisearch.errors import ConfigError, FieldError
from aoisearch.field import CameraDetector, ImageryScene, cell_px_for_footprint
from aoisearch.sim import World, WorldConfig


def test_photo_grid_matches_the_paper_field(photo_scene: ImageryScene) -> None:
    assert cell_px_for_footprint(10.0, 0.08, 5) == 25
    assert photo_scene.shape == (25, 33)  # 50 x 66 m at 2 m cells
    assert photo_scene.image.shape == (625, 825, 3)
    assert photo_scene.crop_offset_px == (5, 3)
    aoi_map = photo_scene.aoi_map()
    assert aoi_map.shape == (25, 33)
    assert 0.013 < aoi_map.meta["matched_pixel_fraction"] < 0.017
    np.testing.assert_array_equal(aoi_map.truth, aoi_map.detector)


@pytest.mark.parametrize("scene_name", ["photo_scene", "synthetic_scene"])
def test_footprint_view_equals_the_detector_grid(scene_name, request) -> None:
    scene: ImageryScene = request.getfixturevalue(scene_name)
    grid = scene.aoi_map().detector
    s, (height, width) = scene.half_size, scene.shape
    for r in range(s, height - s):
        for c in range(s, width - s):
            view = scene.detector.detect(scene.frame_at(r, c))
            np.testing.assert_array_equal(view, grid[r - s : r + s + 1, c - s : c + s + 1])


def test_truth_is_the_raw_fraction_of_the_truth_rule() -> None:
    rgb = synthetic_rgb(60, 60, seed=5)
    calibrated = CameraDetector.blue_tarp(sigmoid=(10.0, 0.4))
    plain = ImageryScene.from_array(rgb, 6).aoi_map()
    scene = ImageryScene.from_array(rgb, 6, calibrated)
    aoi_map = scene.aoi_map()
    np.testing.assert_array_equal(aoi_map.truth, plain.truth)
    np.testing.assert_allclose(aoi_map.detector, calibrated.calibrate(plain.truth), rtol=1e-6)
    stricter = dataclasses.replace(calibrated, hsv_low=(110, 50, 80), sigmoid=None)
    strict_map = ImageryScene.from_array(rgb, 6, calibrated, truth_detector=stricter).aoi_map()
    assert np.all(strict_map.truth <= plain.truth)


def test_world_flies_the_scene_unchanged(synthetic_scene: ImageryScene) -> None:
    aoi_map = synthetic_scene.aoi_map()
    world = World([aoi_map], 1, WorldConfig(budget_steps=5))
    world.reset([0], starts=[(4, 6)])
    np.testing.assert_array_equal(world.known[0, 2:7, 4:9], aoi_map.detector[2:7, 4:9])


def test_edges_and_bad_inputs(synthetic_scene: ImageryScene) -> None:
    with pytest.raises(FieldError, match="too close to the edge"):
        synthetic_scene.frame_at(1, 5)
    with pytest.raises(ConfigError, match="fewer than the 5 x 5 footprint"):
        ImageryScene.from_array(synthetic_rgb(20, 20), 6)
    with pytest.raises(ConfigError, match="uint8 RGB"):
        ImageryScene.from_array(np.zeros((60, 60)), 6)
    with pytest.raises(FieldError, match="metres_per_px"):
        ImageryScene.from_array(synthetic_rgb(60, 60), 6).georeference(0.0, 0.0)
    geo = synthetic_scene.georeference(18.5, -72.3, 15.0)
    assert geo.cell_m == 3.0 and geo.heading_deg == 15.0
