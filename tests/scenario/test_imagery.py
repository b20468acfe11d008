"""RGB importer: array_split cell fractions, RGB/HSV rules, real photo, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from aoisearch.errors import ConfigError, ImportFailedError
from aoisearch.scenario import (
    BLUE_TARP_HSV_BOX,
    cell_fractions,
    data_path,
    hsv_box_mask,
    import_image,
    rgb_box_mask,
    rgb_to_hsv_opencv,
)
from aoisearch.scenario.imagery import split_sizes

RED, BLUE, GREEN, BROWN = (230, 20, 25), (20, 40, 230), (40, 160, 50), (140, 100, 60)


def brute_force_fractions(mask: np.ndarray, grid: tuple[int, int]) -> np.ndarray:
    """The authors' createMap, loop by loop: the reference the vectorised code must match."""
    out = np.zeros(grid)
    row_blocks = np.array_split(np.arange(mask.shape[0]), grid[0])
    col_blocks = np.array_split(np.arange(mask.shape[1]), grid[1])
    for i, rows in enumerate(row_blocks):
        for j, cols in enumerate(col_blocks):
            out[i, j] = mask[np.ix_(rows, cols)].mean()
    return out


def test_uneven_split_sizes() -> None:
    assert split_sizes(7, 3).tolist() == [3, 2, 2]
    assert split_sizes(10, 4).tolist() == [3, 3, 2, 2]
    assert split_sizes(6, 6).tolist() == [1] * 6


def test_cell_fractions_on_a_constructed_uneven_mask() -> None:
    # 7 x 5 pixels into 3 x 2 cells: rows split 3,2,2 and columns 3,2.
    mask = np.zeros((7, 5), dtype=bool)
    mask[0:3, 0:3] = True  # fills cell (0, 0): 9 of 9
    mask[3, 3] = True  # one pixel of cell (1, 1): 1 of 4
    mask[5:7, 0] = True  # two pixels of cell (2, 0): 2 of 6
    expected = np.array([[1.0, 0.0], [0.0, 0.25], [2 / 6, 0.0]], dtype=np.float32)
    got = cell_fractions(mask, (3, 2))
    assert got.dtype == np.float32 and got.shape == (3, 2)
    assert np.allclose(got, expected)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_cell_fractions_equal_a_brute_force_loop(data: st.DataObject) -> None:
    height, width = data.draw(st.integers(1, 40)), data.draw(st.integers(1, 40))
    grid = (data.draw(st.integers(1, height)), data.draw(st.integers(1, width)))
    seed = data.draw(st.integers(0, 2**31))
    mask = np.random.default_rng(seed).random((height, width)) < 0.3
    assert np.allclose(cell_fractions(mask, grid), brute_force_fractions(mask, grid), atol=1e-7)


def labelled_image(shape: tuple[int, int], seed: int, colour: tuple[int, int, int]) -> tuple:
    """A pixel image where a random mask holds ``colour`` and the rest green/brown clutter."""
    rng = np.random.default_rng(seed)
    mask = rng.random(shape) < 0.25
    other = np.where(rng.random(shape)[..., None] < 0.5, GREEN, BROWN)
    return np.where(mask[..., None], colour, other).astype(np.uint8), mask


def test_rgb_rule_on_a_png_gives_exact_fractions(tmp_path: Path) -> None:
    rgb, mask = labelled_image((61, 92), 1, RED)
    path = tmp_path / "red.png"
    Image.fromarray(rgb).save(path)
    aoi_map = import_image(path, grid=(4, 5), rgb_box=((200, 0, 0), (255, 80, 80)))
    assert np.allclose(aoi_map.truth, brute_force_fractions(mask, (4, 5)), atol=1e-7)
    assert np.array_equal(aoi_map.detector, aoi_map.truth)  # imported maps: detector = truth
    assert aoi_map.meta["rule"] == {"kind": "rgb_box", "low": [200, 0, 0], "high": [255, 80, 80]}
    assert aoi_map.meta["grid"] == [4, 5] and aoi_map.meta["source"] == "image"


def test_hsv_rule_on_a_png_gives_exact_fractions(tmp_path: Path) -> None:
    rgb, mask = labelled_image((50, 37), 2, BLUE)
    path = tmp_path / "blue.png"
    Image.fromarray(rgb).save(path)
    aoi_map = import_image(path, grid=(6, 5), hsv_box=BLUE_TARP_HSV_BOX)
    assert np.allclose(aoi_map.truth, brute_force_fractions(mask, (6, 5)), atol=1e-7)


def test_rules_survive_jpeg_for_well_separated_colours(tmp_path: Path) -> None:
    # 16-pixel colour blocks aligned with JPEG's blocks, colours far from the box edges, no
    # chroma subsampling (4:2:0 would smear the colour across block edges).
    rng = np.random.default_rng(3)
    blocks = rng.random((8, 10)) < 0.3
    mask = np.kron(blocks, np.ones((16, 16), dtype=bool))
    rgb = np.where(mask[..., None], BLUE, BROWN).astype(np.uint8)
    path = tmp_path / "blue.jpg"
    Image.fromarray(rgb).save(path, quality=90, subsampling=0)
    aoi_map = import_image(path, grid=(8, 10), hsv_box=BLUE_TARP_HSV_BOX)
    assert np.abs(aoi_map.truth - blocks).max() < 0.05
    rgb_map = import_image(path, grid=(8, 10), rgb_box=((0, 0, 180), (80, 100, 255)))
    assert np.abs(rgb_map.truth - blocks).max() < 0.05


def test_hue_box_wraps_around_red() -> None:
    pixels = np.array([[[255, 0, 0], [255, 0, 40], [0, 255, 0], [255, 80, 0]]], dtype=np.uint8)
    hues = rgb_to_hsv_opencv(pixels)[0, :, 0].tolist()
    assert hues == [0, 175, 60, 9]
    wrapped = hsv_box_mask(pixels, (170, 100, 100), (10, 255, 255))
    assert wrapped[0].tolist() == [True, True, False, True]
    assert rgb_box_mask(pixels, (200, 0, 0), (255, 50, 50))[0].tolist() == [
        True,
        True,
        False,
        False,
    ]


def test_hsv_matches_opencv_bit_for_bit() -> None:
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, 256, size=(300, 400, 3), dtype=np.uint8)
    greys = np.repeat(np.arange(256, dtype=np.uint8)[None, :, None], 3, axis=2)
    for image in (pixels, greys):
        assert np.array_equal(rgb_to_hsv_opencv(image), cv2.cvtColor(image, cv2.COLOR_RGB2HSV))
    low, high = (95, 60, 40), (130, 255, 230)
    expected = cv2.inRange(cv2.cvtColor(pixels, cv2.COLOR_RGB2HSV), low, high) > 0
    assert np.array_equal(hsv_box_mask(pixels, low, high), expected)


def test_tarp_photo_has_a_plausible_share_of_blue() -> None:
    aoi_map = import_image(data_path("haiti_2010_camp_a.jpg"), hsv_box=BLUE_TARP_HSV_BOX)
    fraction = aoi_map.meta["matched_pixel_fraction"]
    print(f"blue tarp pixels: {100 * fraction:.2f} % of the photo, rule {BLUE_TARP_HSV_BOX}")
    assert 0.012 < fraction < 0.025  # 1.82 % measured: a few tarps among trees and soil
    # cells differ by a pixel in size (array_split), so the cell mean only nearly equals it
    assert float(aoi_map.truth.mean()) == pytest.approx(fraction, rel=0.1)
    assert aoi_map.shape == (180, 180) and aoi_map.meta["pixels"] == [636, 831]
    # The data README's rougher rule flags about 1 %.
    narrow = import_image(
        data_path("haiti_2010_camp_a.jpg"), hsv_box=((95, 80, 60), (130, 255, 255))
    )
    assert 0.005 < narrow.meta["matched_pixel_fraction"] < 0.015


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ImportFailedError, match="does not exist"):
        import_image(tmp_path / "nope.png", hsv_box=BLUE_TARP_HSV_BOX)


def test_not_an_image(tmp_path: Path) -> None:
    path = tmp_path / "fake.png"
    path.write_text("this is not a picture")
    with pytest.raises(ImportFailedError, match="not a readable image"):
        import_image(path, hsv_box=BLUE_TARP_HSV_BOX)


def test_image_smaller_than_the_grid(tmp_path: Path) -> None:
    path = tmp_path / "small.png"
    Image.fromarray(np.zeros((20, 200, 3), dtype=np.uint8)).save(path)
    with pytest.raises(ImportFailedError, match="20 x 200 pixels, smaller than the 180 x 180 grid"):
        import_image(path, hsv_box=BLUE_TARP_HSV_BOX)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"hsv_box": ((90, 200, 50), (130, 100, 255))}, "empty: low S = 200 exceeds high S = 100"),
        ({"hsv_box": ((90, 50, 250), (130, 255, 60))}, "empty: low V"),
        ({"rgb_box": ((10, 0, 0), (5, 255, 255))}, "empty: low R"),
        (
            {"hsv_box": ((90, 50, 50), (200, 255, 255))},
            "high H = 200 is out of range; allowed 0..179",
        ),
        ({"rgb_box": ((0, 0), (1, 1))}, "two triples"),
        ({}, "exactly one colour rule"),
        ({"rgb_box": ((0, 0, 0), (1, 1, 1)), "hsv_box": BLUE_TARP_HSV_BOX}, "exactly one"),
        ({"hsv_box": BLUE_TARP_HSV_BOX, "grid": (0, 5)}, "grid must be two positive"),
    ],
)
def test_bad_rules_are_refused(tmp_path: Path, kwargs: dict, message: str) -> None:
    path = tmp_path / "img.png"
    Image.fromarray(np.zeros((20, 20, 3), dtype=np.uint8)).save(path)
    with pytest.raises(ConfigError, match=message):
        import_image(path, **({"grid": (4, 4)} | kwargs))


def test_rule_matching_no_pixel_warns(tmp_path: Path) -> None:
    path = tmp_path / "green.png"
    rgb = np.full((20, 20, 3), GREEN, dtype=np.uint8)
    rgb[:, 10:] = BROWN
    Image.fromarray(rgb).save(path)
    with pytest.warns(UserWarning, match="matches no pixel"):
        aoi_map = import_image(path, grid=(4, 4), hsv_box=BLUE_TARP_HSV_BOX)
    assert not aoi_map.truth.any()


def test_hue_wrap_is_not_an_empty_box(tmp_path: Path) -> None:
    path = tmp_path / "red.png"
    rgb = np.full((8, 8, 3), (255, 0, 0), dtype=np.uint8)
    rgb[:, 4:] = (255, 0, 40)  # hue 175: the other side of the wrap
    Image.fromarray(rgb).save(path)
    aoi_map = import_image(path, grid=(2, 2), hsv_box=((170, 100, 100), (10, 255, 255)))
    assert np.all(aoi_map.truth == 1.0)
