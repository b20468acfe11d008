"""Synthetic AoI maps after the authors' simulator (BRIEF §5).

A map is built in two layers from one seed:

1. **truth** — ``num_objects`` real elliptical features (rotation 0–180°, width:height 3:4, solid
   or gradient), placed uniformly or in normally distributed clusters; overlapping features keep
   the larger probability.
2. **detector** — the truth plus ``num_false_positives`` features that exist in the detector only,
   times ``num_false_negatives`` occluders that hide AoI from the detector only, blurred
   (Gaussian, σ = ``blur_sigma``), hit by salt-and-pepper noise and squashed by a sigmoid into
   (0, 1), as a classifier's output would be.

Feature sizes are semi-major axes (OpenCV's ``ellipse`` convention, as in the authors' OpenCV
tooling) on a ``reference_size``-cell canvas (200 in the authors' simulator); they scale with
``min(height, width) / reference_size`` so the same config looks alike at any map size.

The authors give the occluders a size of "up to 30". Read as a semi-axis, 45 such occluders hide
about 60 % of the AoI from the detector (measured over 20 maps), far more than the paper's detector
misses, so we read it as the occluder's full extent (semi-axis up to 15): the detector then reports
about 73 % of the AoI cells. Real features get a minimum semi-axis of 6 reference cells so that the
``paper`` maps hold 5–15 % AoI cells (about 7 %; see ``presets.py``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from aoisearch.config import check_choice, check_int, check_range
from aoisearch.errors import ConfigError
from aoisearch.scenario import noise, shapes, zones
from aoisearch.scenario.types import AoiMap

PLACEMENTS: tuple[str, ...] = ("uniform", "clustered")
_OWNER = "GeneratorConfig"


@dataclass(frozen=True, kw_only=True)
class GeneratorConfig:
    """Every parameter of a generated map; defaults are the authors' simulator (BRIEF §5)."""

    height: int = 180
    """Rows H of the map (cells)."""
    width: int = 180
    """Columns W of the map (cells)."""
    reference_size: int = 200
    """Canvas side the feature sizes below refer to; sizes scale by min(H, W) / reference_size."""
    num_objects: int = 15
    """Real AoI features, present in the truth and (unless occluded) in the detector."""
    object_size_min: float = 6.0
    """Smallest semi-major axis of a real feature, in reference cells."""
    object_size_max: float = 15.0
    """Largest semi-major axis of a real feature, in reference cells."""
    num_false_positives: int = 7
    """Features that appear in the detector only (things the classifier mistakes for AoI)."""
    false_positive_size_min: float = 2.0
    """Smallest semi-major axis of a false positive, in reference cells."""
    false_positive_size_max: float = 15.0
    """Largest semi-major axis of a false positive, in reference cells."""
    num_false_negatives: int = 45
    """Occluders (clouds, canopy) that hide real AoI in the detector only."""
    false_negative_size_min: float = 1.0
    """Smallest semi-major axis of an occluder, in reference cells."""
    false_negative_size_max: float = 15.0
    """Largest semi-major axis of an occluder, in reference cells (the authors' 30 across)."""
    false_negative_strength: float = 1.0
    """Fraction of the AoI signal an occluder removes from the detector (1 hides it completely)."""
    aspect_ratio: float = 0.75
    """Width / height of every ellipse (the authors' 3:4)."""
    gradient_fraction: float = 0.5
    """Probability that a feature is a gradient ellipse rather than a solid one."""
    peak_value: float = 1.0
    """Probability of a solid feature and at the centre of a gradient one."""
    margin_value: float = 0.3
    """Probability of the outer ring of a gradient feature."""
    num_levels: int = 4
    """Concentric levels of a gradient feature, from peak_value to margin_value."""
    placement: str = "clustered"
    """Placement of real features: 'uniform' or 'clustered' (normal around cluster centres)."""
    num_clusters: int = 3
    """Cluster centres for 'clustered' placement."""
    cluster_spread: float = 0.08
    """Standard deviation of a feature around its cluster centre, as a fraction of the map side."""
    cluster_margin: float = 0.15
    """Cluster centres lie at least this fraction of the map side away from the border."""
    salt_pepper_density: float = 0.04
    """Fraction of detector cells replaced by salt (1) or pepper (0) before the sigmoid."""
    salt_fraction: float = 0.5
    """Share of the noisy cells that are salt rather than pepper."""
    blur_sigma: float = 1.0
    """Standard deviation of the detector's Gaussian blur, in cells (0 disables it)."""
    sigmoid_gain: float = 8.0
    """Slope of the sigmoid that maps the raw detector score into (0, 1)."""
    sigmoid_midpoint: float = 0.5
    """Raw detector score that the sigmoid maps to 0.5."""
    num_nofly_zones: int = 0
    """Rectangular no-fly zones (0: none, and the other draws are unchanged)."""
    nofly_size_min: float = 15.0
    """Smallest side of a no-fly zone, in reference cells."""
    nofly_size_max: float = 40.0
    """Largest side of a no-fly zone, in reference cells."""
    nofly_keep_clear: float = 55.0
    """Side of the top-left square kept flyable (the default start area), in reference cells."""

    def __post_init__(self) -> None:
        check_int(_OWNER, "height", self.height, 5, 4096)
        check_int(_OWNER, "width", self.width, 5, 4096)
        check_int(_OWNER, "reference_size", self.reference_size, 1)
        for prefix in ("object", "false_positive", "false_negative"):
            count = "num_objects" if prefix == "object" else f"num_{prefix}s"
            check_int(_OWNER, count, getattr(self, count), 0, 10_000)
            low, high = f"{prefix}_size_min", f"{prefix}_size_max"
            check_range(_OWNER, low, getattr(self, low), 0.0, low_open=True)
            check_range(_OWNER, high, getattr(self, high), 0.0, low_open=True)
            if getattr(self, low) > getattr(self, high):
                raise ConfigError(
                    f"{_OWNER}.{low} = {getattr(self, low)!r} exceeds {_OWNER}.{high} = "
                    f"{getattr(self, high)!r}; the minimum size must not exceed the maximum"
                )
        check_range(_OWNER, "false_negative_strength", self.false_negative_strength, 0.0, 1.0)
        check_range(_OWNER, "aspect_ratio", self.aspect_ratio, 0.0, 1.0, low_open=True)
        check_range(_OWNER, "gradient_fraction", self.gradient_fraction, 0.0, 1.0)
        check_range(_OWNER, "peak_value", self.peak_value, 0.0, 1.0, low_open=True)
        check_range(_OWNER, "margin_value", self.margin_value, 0.0, self.peak_value)
        check_int(_OWNER, "num_levels", self.num_levels, 1, 100)
        check_choice(_OWNER, "placement", self.placement, PLACEMENTS)
        check_int(_OWNER, "num_clusters", self.num_clusters, 1, 1000)
        check_range(_OWNER, "cluster_spread", self.cluster_spread, 0.0, 1.0)
        check_range(_OWNER, "cluster_margin", self.cluster_margin, 0.0, 0.5, high_open=True)
        check_range(_OWNER, "salt_pepper_density", self.salt_pepper_density, 0.0, 1.0)
        check_range(_OWNER, "salt_fraction", self.salt_fraction, 0.0, 1.0)
        check_range(_OWNER, "blur_sigma", self.blur_sigma, 0.0, 50.0)
        check_range(_OWNER, "sigmoid_gain", self.sigmoid_gain, 0.0, 1000.0, low_open=True)
        check_range(_OWNER, "sigmoid_midpoint", self.sigmoid_midpoint, -10.0, 10.0)
        check_int(_OWNER, "num_nofly_zones", self.num_nofly_zones, 0, 1000)
        check_range(_OWNER, "nofly_size_min", self.nofly_size_min, 0.0, low_open=True)
        check_range(_OWNER, "nofly_size_max", self.nofly_size_max, self.nofly_size_min)
        check_range(_OWNER, "nofly_keep_clear", self.nofly_keep_clear, 0.0)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the generated maps."""
        return (self.height, self.width)

    @property
    def scale(self) -> float:
        """Cells of this map per reference cell: feature sizes are multiplied by it."""
        return min(self.height, self.width) / self.reference_size

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready field values (recorded in every generated map's ``meta``)."""
        return dataclasses.asdict(self)


def map_seed(seed: int, index: int) -> int:
    """The seed of map ``index`` of a set generated from ``seed`` (numpy ``SeedSequence``)."""
    _check_seed(seed)
    check_int("generate_maps", "index", index, 0)
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def generate_map(config: GeneratorConfig, seed: int, *, name: str | None = None) -> AoiMap:
    """Generate one map; the same (config, seed) gives the same arrays bit for bit.

    Args:
        config: the generator parameters.
        seed: non-negative integer seed of this map.
        name: recorded as ``meta['name']`` (default ``generated_<seed>``).

    Returns:
        The map: truth in [0, 1], detector in (0, 1), meta with the parameters and the seed.

    Raises:
        ConfigError: ``seed`` is not a non-negative integer.
    """
    _check_seed(seed)
    rng = np.random.default_rng(seed)
    shape, scale = config.shape, config.scale
    profile: dict[str, Any] = {
        "peak_value": config.peak_value,
        "margin_value": config.margin_value,
        "num_levels": config.num_levels,
    }

    # The order of the draws below is part of the format: changing it changes every map.
    if config.placement == "clustered":
        centres = shapes.clustered_centres(
            rng,
            config.num_objects,
            shape,
            num_clusters=config.num_clusters,
            spread=config.cluster_spread,
            margin=config.cluster_margin,
        )
    else:
        centres = shapes.uniform_centres(rng, config.num_objects, shape)
    objects = shapes.random_ellipses(
        rng,
        centres,
        (config.object_size_min * scale, config.object_size_max * scale),
        config.gradient_fraction,
    )
    # Detector errors are not tied to where the AoI is: they fall uniformly over the map.
    false_pos = shapes.random_ellipses(
        rng,
        shapes.uniform_centres(rng, config.num_false_positives, shape),
        (config.false_positive_size_min * scale, config.false_positive_size_max * scale),
        config.gradient_fraction,
    )
    occluders = shapes.random_ellipses(
        rng,
        shapes.uniform_centres(rng, config.num_false_negatives, shape),
        (config.false_negative_size_min * scale, config.false_negative_size_max * scale),
        0.0,  # an occluder hides what is under it completely, so it is solid
    )

    truth = shapes.draw_ellipses(shape, objects, config.aspect_ratio, **profile)
    raw = np.maximum(truth, shapes.draw_ellipses(shape, false_pos, config.aspect_ratio, **profile))
    hidden = shapes.draw_ellipses(
        shape, occluders, config.aspect_ratio, peak_value=1.0, margin_value=1.0, num_levels=1
    )
    raw *= 1.0 - config.false_negative_strength * hidden
    # Blur before the impulse noise: the blur stands for the optics and the classifier's
    # receptive field, while salt-and-pepper are per-cell misclassifications that stay sharp.
    raw = noise.gaussian_blur(raw, config.blur_sigma)
    raw = noise.salt_and_pepper(raw, rng, config.salt_pepper_density, config.salt_fraction)
    detector = noise.sigmoid(raw, config.sigmoid_gain, config.sigmoid_midpoint)

    meta = {
        "source": "generator",
        "name": name if name is not None else f"generated_{seed}",
        "seed": int(seed),
        "generator": config.to_dict(),
    }
    nofly = None
    if config.num_nofly_zones:  # drawn last, so maps without zones keep every draw above
        sizes = (config.nofly_size_min * scale, config.nofly_size_max * scale)
        clear = round(config.nofly_keep_clear * scale)
        nofly = zones.random_zones(rng, shape, config.num_nofly_zones, sizes, clear)
    return AoiMap(
        truth=np.clip(truth, 0.0, 1.0).astype(np.float32),
        detector=np.clip(detector, 0.0, 1.0).astype(np.float32),
        meta=meta,
        nofly=nofly,
    )


def generate_maps(
    config: GeneratorConfig, count: int, seed: int, *, prefix: str = "map"
) -> list[AoiMap]:
    """Generate ``count`` maps; map ``i`` uses ``map_seed(seed, i)`` so each can be rebuilt alone.

    Raises:
        ConfigError: ``count`` or ``seed`` is not a non-negative integer.
    """
    check_int("generate_maps", "count", count, 0, 1_000_000)
    _check_seed(seed)
    maps = []
    for index in range(count):
        aoi_map = generate_map(config, map_seed(seed, index), name=f"{prefix}_{index:03d}")
        aoi_map.meta.update(base_seed=int(seed), index=index)
        maps.append(aoi_map)
    return maps


def _check_seed(seed: int) -> None:
    if isinstance(seed, np.integer):
        seed = int(seed)
    check_int("generate_map", "seed", seed, 0)
