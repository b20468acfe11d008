"""CameraDetector: exact fractions on synthetic frames, the rule's validation, the tarp photo."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tests.field.conftest import BLUE_RGB, SOIL_RGB

from aoisearch.errors import ConfigError
from aoisearch.field import BLUE_TARP_HSV, CameraDetector

# Tarps marked by hand on haiti_2010_camp_a.jpg, (x, y) pixels, by looking at 2x-4x crops of the
# photo: 15 blue or blue-patterned tarps. #5 (258, 270) and #14 (400, 445) are pale, sun-bleached
# tarps that the rule is not expected to find.
HAND_MARKED_TARPS = [
    (150, 122), (238, 150), (258, 170), (468, 158), (258, 270), (270, 323), (216, 355),
    (244, 343), (253, 380), (330, 365), (290, 424), (332, 459), (504, 388), (400, 445),
    (411, 538),
]  # fmt: skip


def frame_with_blue(cells: int, sub_px: int, blue_pixels: dict[tuple[int, int], int]) -> np.ndarray:
    """A soil frame of ``cells`` x ``cells`` sub-cells; sub-cell (i, j) gets n blue pixels."""
    frame = np.empty((cells * sub_px, cells * sub_px, 3), dtype=np.uint8)
    frame[:] = SOIL_RGB
    for (i, j), n in blue_pixels.items():
        block = frame[i * sub_px : (i + 1) * sub_px, j * sub_px : (j + 1) * sub_px].reshape(-1, 3)
        block[:n] = BLUE_RGB
        frame[i * sub_px : (i + 1) * sub_px, j * sub_px : (j + 1) * sub_px] = block.reshape(
            sub_px, sub_px, 3
        )
    return frame


def test_known_fractions_per_sub_cell() -> None:
    blue = {(0, 0): 100, (1, 2): 50, (4, 4): 1, (3, 0): 25}
    values = CameraDetector.blue_tarp().detect(frame_with_blue(5, 10, blue))
    expected = np.zeros((5, 5), dtype=np.float32)
    for (i, j), n in blue.items():
        expected[i, j] = n / 100
    assert values.dtype == np.float32 and values.shape == (5, 5)
    np.testing.assert_array_equal(values, expected)


def test_bgr_frames_give_the_same_values() -> None:
    frame = frame_with_blue(3, 7, {(0, 1): 49, (2, 2): 7})
    rgb = CameraDetector.blue_tarp(3).detect(frame)
    bgr = CameraDetector.blue_tarp(3, channels="bgr").detect(np.ascontiguousarray(frame[..., ::-1]))
    np.testing.assert_array_equal(rgb, bgr)
    assert rgb[0, 1] == 1.0 and rgb[2, 2] == pytest.approx(7 / 49)


@settings(max_examples=40, deadline=None)
@given(
    height=st.integers(5, 40),
    width=st.integers(5, 40),
    cells=st.sampled_from([1, 3, 5]),
    seed=st.integers(0, 2**16),
)
def test_uneven_frames_use_array_split_boundaries(height, width, cells, seed) -> None:
    rng = np.random.default_rng(seed)
    is_blue = rng.random((height, width)) < 0.3
    frame = np.where(is_blue[..., None], np.uint8(BLUE_RGB), np.uint8(SOIL_RGB)).astype(np.uint8)
    values = CameraDetector.blue_tarp(cells).detect(frame)
    rows = np.array_split(np.arange(height), cells)
    cols = np.array_split(np.arange(width), cells)
    for i, r in enumerate(rows):
        for j, c in enumerate(cols):
            assert values[i, j] == pytest.approx(is_blue[np.ix_(r, c)].mean(), abs=1e-6)


def test_sigmoid_calibration() -> None:
    frame = frame_with_blue(5, 4, {(0, 0): 16, (2, 3): 4})
    raw = CameraDetector.blue_tarp().detect(frame)
    calibrated = CameraDetector.blue_tarp(sigmoid=(12.0, 0.3)).detect(frame)
    np.testing.assert_allclose(calibrated, 1 / (1 + np.exp(-12.0 * (raw - 0.3))), rtol=1e-6)
    assert calibrated.dtype == np.float32 and 0 < calibrated.min() < calibrated.max() < 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"hsv_low": (130, 50, 80), "hsv_high": (95, 255, 255)}, "empty"),
        ({"hsv_low": (95, 50, 80), "hsv_high": (190, 255, 255)}, "0..179"),
        ({"hsv_low": (95, 50), "hsv_high": (130, 255, 255)}, "triple"),
        ({"footprint_cells": 4}, "odd"),
        ({"sigmoid": (0.0, 0.5)}, "gain"),
        ({"sigmoid": (5.0, 1.5)}, "midpoint"),
        ({"channels": "hsv"}, "rgb or bgr"),
    ],
)
def test_bad_rules_are_refused(kwargs, match) -> None:
    with pytest.raises(ConfigError, match=match):
        CameraDetector(**kwargs)


def test_bad_frames_are_refused() -> None:
    detector = CameraDetector.blue_tarp()
    with pytest.raises(ConfigError, match="uint8"):
        detector.detect(np.zeros((10, 10, 3), dtype=np.float32))
    with pytest.raises(ConfigError, match=r"\(h, w, 3\)"):
        detector.detect(np.zeros((10, 10), dtype=np.uint8))


def test_blue_tarp_rule_on_the_photo(photo_path: Path) -> None:
    """1.47 % of the pixels; 12 tarp-sized blobs, each on a hand-marked tarp; 13 of 15 found."""
    bgr = cv2.imread(str(photo_path))
    detector = CameraDetector.blue_tarp(channels="bgr")
    assert (detector.hsv_low, detector.hsv_high) == BLUE_TARP_HSV
    mask = detector.mask(bgr)
    assert 0.013 < mask.mean() < 0.017  # 0.0147 measured
    closed = cv2.morphologyEx(
        mask.astype(np.uint8), cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    )
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(closed, connectivity=8)
    blobs = [k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] >= 150]  # >= ~1 m²
    assert len(blobs) == 12
    marks = np.array(HAND_MARKED_TARPS, dtype=float)
    for k in blobs:  # no blob away from a tarp: no false detection of tarp size
        assert np.hypot(*(marks - centroids[k]).T).min() < 15
    found = [
        bool(np.isin(labels[y - 12 : y + 13, x - 12 : x + 13], blobs).any())
        for x, y in HAND_MARKED_TARPS
    ]
    assert sum(found) == 13
    assert not found[4] and not found[13]  # the two pale tarps
