"""The map generator: determinism, value ranges, shapes, noise models and config validation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.errors import ConfigError
from aoisearch.scenario import GeneratorConfig, generate_map, generate_maps, get_preset, map_seed
from aoisearch.scenario.noise import gaussian_blur, gaussian_kernel, salt_and_pepper, sigmoid
from aoisearch.scenario.shapes import draw_ellipse

SMALL = GeneratorConfig(height=48, width=64)


def test_same_seed_same_map_bit_for_bit() -> None:
    a, b = generate_map(SMALL, 11), generate_map(SMALL, 11)
    assert a.truth.tobytes() == b.truth.tobytes()
    assert a.detector.tobytes() == b.detector.tobytes()
    assert a.meta == b.meta


def test_different_seeds_differ() -> None:
    a, b = generate_map(SMALL, 1), generate_map(SMALL, 2)
    assert not np.array_equal(a.truth, b.truth)
    assert not np.array_equal(a.detector, b.detector)


def test_generate_maps_uses_derived_seeds() -> None:
    maps = generate_maps(SMALL, 3, seed=5)
    for index, aoi_map in enumerate(maps):
        alone = generate_map(SMALL, map_seed(5, index))
        assert np.array_equal(aoi_map.truth, alone.truth)
        assert np.array_equal(aoi_map.detector, alone.detector)
        assert aoi_map.meta["seed"] == map_seed(5, index)
        assert (aoi_map.meta["base_seed"], aoi_map.meta["index"]) == (5, index)
    assert len({map_seed(5, i) for i in range(100)}) == 100
    assert map_seed(5, 0) != map_seed(6, 0)
    # the meta records every generator parameter, so a map can be rebuilt from its file alone
    rebuilt = generate_map(GeneratorConfig(**maps[1].meta["generator"]), maps[1].meta["seed"])
    assert np.array_equal(rebuilt.detector, maps[1].detector)


@settings(max_examples=25, deadline=None)
@given(
    height=st.integers(8, 72),
    width=st.integers(8, 72),
    placement=st.sampled_from(["uniform", "clustered"]),
    gradient_fraction=st.floats(0.0, 1.0),
    blur_sigma=st.sampled_from([0.0, 0.5, 1.0, 2.5]),
    seed=st.integers(0, 2**32 - 1),
)
def test_values_stay_in_range(
    height: int, width: int, placement: str, gradient_fraction: float, blur_sigma: float, seed: int
) -> None:
    config = GeneratorConfig(
        height=height,
        width=width,
        placement=placement,
        gradient_fraction=gradient_fraction,
        blur_sigma=blur_sigma,
    )
    aoi_map = generate_map(config, seed)
    assert aoi_map.shape == (height, width)
    for grid in (aoi_map.truth, aoi_map.detector):
        assert grid.dtype == np.float32
        assert np.isfinite(grid).all() and grid.min() >= 0.0 and grid.max() <= 1.0
    assert aoi_map.detector.min() > 0.0 and aoi_map.detector.max() < 1.0  # the sigmoid's range


def test_truth_levels_are_the_configured_profile() -> None:
    config = dataclasses.replace(SMALL, gradient_fraction=1.0, num_levels=4)
    values = np.unique(generate_map(config, 3).truth).astype(np.float64)
    expected = np.array([0.0, 0.3, 1 - 1.4 / 3, 1 - 0.7 / 3, 1.0])
    assert np.isclose(values[:, None], expected[None, :], atol=1e-6).any(axis=1).all()
    assert len(values) >= 3
    solid = dataclasses.replace(SMALL, gradient_fraction=0.0)
    assert set(np.unique(generate_map(solid, 3).truth)) == {0.0, 1.0}


def test_clean_detector_agrees_with_truth_and_paper_detector_errs() -> None:
    clean = dataclasses.replace(get_preset("clean"), height=90, width=90)
    m = generate_map(clean, 4)
    assert np.array_equal(m.detector > 0.5, m.truth > 0.5)
    noisy = generate_map(dataclasses.replace(clean, **_noise_of_paper()), 4)
    assert np.array_equal(noisy.truth, m.truth)  # detector errors never touch the truth
    disagree = np.mean((noisy.detector > 0.5) != (noisy.truth > 0.5))
    assert 0.01 < disagree < 0.2


def _noise_of_paper() -> dict[str, object]:
    paper = get_preset("paper")
    keys = ("num_false_positives", "num_false_negatives", "salt_pepper_density", "blur_sigma")
    return {k: getattr(paper, k) for k in keys}


def test_false_positives_and_occluders_act_on_the_detector_only() -> None:
    base = dataclasses.replace(get_preset("clean"), height=90, width=90)
    fp = generate_map(dataclasses.replace(base, num_false_positives=30), 8)
    assert np.mean((fp.detector > 0.5) & (fp.truth <= 0.5)) > 0.01
    fn = generate_map(dataclasses.replace(base, num_false_negatives=60), 8)
    assert np.mean((fn.detector <= 0.5) & (fn.truth > 0.5)) > 0.002


def test_sizes_scale_with_the_map() -> None:
    def mean_fraction(side: int) -> float:
        config = dataclasses.replace(get_preset("paper"), height=side, width=side)
        return float(np.mean([m.aoi_fraction() for m in generate_maps(config, 12, seed=0)]))

    assert mean_fraction(90) == pytest.approx(mean_fraction(180), rel=0.3)


def test_ellipse_area_orientation_and_gradient() -> None:
    canvas = np.zeros((101, 101))
    draw_ellipse(
        canvas,
        (50.0, 50.0),
        40.0,
        0.75,
        0.0,
        peak_value=1.0,
        margin_value=0.3,
        num_levels=4,
        gradient=False,
    )
    assert canvas.sum() == pytest.approx(math.pi * 40 * 30, rel=0.01)
    rows, cols = np.nonzero(canvas)
    assert (rows.max() - rows.min(), cols.max() - cols.min()) == (80, 60)  # height along rows
    turned = np.zeros((101, 101))
    draw_ellipse(
        turned,
        (50.0, 50.0),
        40.0,
        0.75,
        math.pi / 2,
        peak_value=1.0,
        margin_value=0.3,
        num_levels=4,
        gradient=True,
    )
    rows, cols = np.nonzero(turned)
    assert (rows.max() - rows.min(), cols.max() - cols.min()) == (60, 80)
    assert turned[50, 50] == 1.0 and turned[50, 11] == pytest.approx(0.3)
    clipped = np.zeros((10, 10))
    draw_ellipse(
        clipped,
        (-3.0, 5.0),
        6.0,
        0.75,
        0.3,
        peak_value=0.8,
        margin_value=0.3,
        num_levels=4,
        gradient=False,
    )
    assert clipped.max() == pytest.approx(0.8) and clipped[9].sum() == 0


def test_blur_matches_a_direct_convolution_and_keeps_constants() -> None:
    impulse = np.zeros((31, 31))
    impulse[15, 15] = 1.0
    kernel = gaussian_kernel(1.0)
    expected = np.zeros((31, 31))
    r = kernel.size // 2
    expected[15 - r : 16 + r, 15 - r : 16 + r] = np.outer(kernel, kernel)
    assert np.allclose(gaussian_blur(impulse, 1.0), expected)
    assert np.allclose(gaussian_blur(np.full((7, 9), 0.4), 2.0), 0.4)
    assert np.array_equal(gaussian_blur(impulse, 0.0), impulse)


def test_salt_and_pepper_density_and_sigmoid() -> None:
    rng = np.random.default_rng(0)
    out = salt_and_pepper(np.full((200, 200), 0.5), rng, 0.04, 0.5)
    assert np.mean(out != 0.5) == pytest.approx(0.04, abs=0.004)
    assert np.mean(out == 1.0) == pytest.approx(0.02, abs=0.003)
    assert sigmoid(np.array([0.5]), 8.0, 0.5)[0] == 0.5
    assert np.all(np.diff(sigmoid(np.linspace(-5, 5, 11), 8.0, 0.5)) >= 0)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("height", 3, "height = 3 is out of range"),
        ("width", 10.5, "width must be an integer"),
        ("num_objects", -1, "num_objects = -1"),
        ("aspect_ratio", 0.0, "aspect_ratio"),
        ("placement", "ring", "choose one of uniform, clustered"),
        ("object_size_min", 20.0, "object_size_min = 20.0 exceeds"),
        ("margin_value", 1.5, "margin_value"),
        ("salt_pepper_density", 1.2, "salt_pepper_density"),
        ("blur_sigma", float("nan"), "finite"),
        ("cluster_margin", 0.5, "cluster_margin"),
    ],
)
def test_config_refuses_bad_values(field: str, value: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        GeneratorConfig(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seeds_are_refused(seed: object) -> None:
    with pytest.raises(ConfigError, match="seed"):
        generate_map(SMALL, seed)  # type: ignore[arg-type]
