"""Elliptical features and where they are placed: the building blocks of generated maps.

An ellipse is evaluated with NumPy over its bounding box only (one array expression per feature,
never a loop over cells), and stamped into the canvas with ``np.maximum`` so that overlapping
features keep the larger probability.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aoisearch.types import Float64Array


@dataclass(frozen=True)
class Ellipses:
    """A batch of N elliptical features, in cell units of the map they are drawn on.

    Attributes:
        centre_rc: (N, 2) float64 centre (row, col).
        semi_major: (N,) float64 semi-axis along the feature's height, in cells.
        angle_rad: (N,) float64 rotation of the height axis from the row axis, in [0, pi).
        gradient: (N,) bool, True for a gradient feature, False for a solid one.
    """

    centre_rc: Float64Array
    semi_major: Float64Array
    angle_rad: Float64Array
    gradient: np.ndarray

    def __len__(self) -> int:
        return int(self.semi_major.shape[0])


def draw_ellipse(
    canvas: Float64Array,
    centre_rc: tuple[float, float],
    semi_major: float,
    aspect_ratio: float,
    angle_rad: float,
    *,
    peak_value: float,
    margin_value: float,
    num_levels: int,
    gradient: bool,
) -> None:
    """Stamp one (possibly rotated, possibly gradient) ellipse into ``canvas`` in place.

    A cell belongs to the ellipse when its centre lies inside it. A solid ellipse holds
    ``peak_value`` everywhere; a gradient one holds ``num_levels`` concentric rings stepping
    linearly from ``peak_value`` at the centre to ``margin_value`` at the outer ring.

    Args:
        canvas: (H, W) float64 grid, modified in place (``np.maximum`` with the feature).
        centre_rc: centre (row, col) in cells; may lie off the canvas (the feature is clipped).
        semi_major: semi-axis along the feature's height, in cells (> 0).
        aspect_ratio: width / height, so the other semi-axis is ``semi_major * aspect_ratio``.
        angle_rad: rotation of the height axis from the row axis.
        peak_value: value of a solid ellipse and of a gradient ellipse's centre.
        margin_value: value of a gradient ellipse's outer ring.
        num_levels: number of rings of a gradient ellipse (1 makes it solid).
        gradient: whether the ellipse is a gradient one.
    """
    height, width = canvas.shape
    row, col = centre_rc
    # The semi-major axis bounds the ellipse in every direction whatever its rotation.
    r0, r1 = (
        max(0, int(np.floor(row - semi_major))),
        min(height, int(np.ceil(row + semi_major)) + 1),
    )
    c0, c1 = max(0, int(np.floor(col - semi_major))), min(width, int(np.ceil(col + semi_major)) + 1)
    if r0 >= r1 or c0 >= c1:
        return
    dr = np.arange(r0, r1, dtype=np.float64)[:, None] - row
    dc = np.arange(c0, c1, dtype=np.float64)[None, :] - col
    cos, sin = np.cos(angle_rad), np.sin(angle_rad)
    along = (dr * cos + dc * sin) / semi_major
    across = (-dr * sin + dc * cos) / (semi_major * aspect_ratio)
    rho = np.sqrt(along**2 + across**2)  # 0 at the centre, 1 on the boundary
    inside = rho <= 1.0
    if gradient and num_levels > 1:
        level = np.minimum(np.floor(rho * num_levels), num_levels - 1)
        values = peak_value + (margin_value - peak_value) * level / (num_levels - 1)
    else:
        values = np.full(rho.shape, peak_value)
    patch = canvas[r0:r1, c0:c1]
    np.maximum(patch, np.where(inside, values, 0.0), out=patch)


def draw_ellipses(
    shape: tuple[int, int],
    ellipses: Ellipses,
    aspect_ratio: float,
    *,
    peak_value: float,
    margin_value: float,
    num_levels: int,
) -> Float64Array:
    """A new (H, W) float64 canvas of zeros with every ellipse of the batch stamped into it."""
    canvas = np.zeros(shape, dtype=np.float64)
    for i in range(len(ellipses)):  # one vectorised stamp per feature (tens per map)
        draw_ellipse(
            canvas,
            (float(ellipses.centre_rc[i, 0]), float(ellipses.centre_rc[i, 1])),
            float(ellipses.semi_major[i]),
            aspect_ratio,
            float(ellipses.angle_rad[i]),
            peak_value=peak_value,
            margin_value=margin_value,
            num_levels=num_levels,
            gradient=bool(ellipses.gradient[i]),
        )
    return canvas


def uniform_centres(rng: np.random.Generator, count: int, shape: tuple[int, int]) -> Float64Array:
    """(count, 2) centres drawn uniformly over the map's cells."""
    high = np.array([shape[0] - 1, shape[1] - 1], dtype=np.float64)
    return rng.random((count, 2)) * high


def clustered_centres(
    rng: np.random.Generator,
    count: int,
    shape: tuple[int, int],
    *,
    num_clusters: int,
    spread: float,
    margin: float,
) -> Float64Array:
    """(count, 2) centres drawn from a mixture of normal distributions tied to the map size.

    Cluster means are uniform over the map less a border of ``margin`` times each side; each
    feature picks a cluster uniformly and is offset by a normal draw of standard deviation
    ``spread`` times each side (so clusters scale with the map). Centres are clipped to the map.
    """
    side = np.array([shape[0] - 1, shape[1] - 1], dtype=np.float64)
    means = (margin + (1.0 - 2.0 * margin) * rng.random((num_clusters, 2))) * side
    which = rng.integers(0, num_clusters, size=count)
    offsets = rng.normal(0.0, 1.0, size=(count, 2)) * spread * side
    return np.clip(means[which] + offsets, 0.0, side)


def random_ellipses(
    rng: np.random.Generator,
    centres: Float64Array,
    size_range: tuple[float, float],
    gradient_fraction: float,
) -> Ellipses:
    """Sizes (uniform in ``size_range``), rotations (uniform in [0, 180) degrees) and styles."""
    count = centres.shape[0]
    low, high = size_range
    semi_major = np.asarray(low + (high - low) * rng.random(count), dtype=np.float64)
    angle = np.asarray(np.pi * rng.random(count), dtype=np.float64)
    gradient = np.asarray(rng.random(count) < gradient_fraction)
    return Ellipses(centre_rc=centres, semi_major=semi_major, angle_rad=angle, gradient=gradient)
