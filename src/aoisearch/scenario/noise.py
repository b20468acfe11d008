"""Detector noise models: Gaussian blur, salt-and-pepper, and the output sigmoid.

Pure functions of arrays (random draws come from the generator passed in), each vectorised over the
whole grid. SciPy is not a dependency, so the blur is a separable convolution written with NumPy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from aoisearch.types import Float64Array

#: The blur kernel is cut at this many standard deviations (SciPy's ``gaussian_filter`` default).
BLUR_TRUNCATE = 4.0


def gaussian_kernel(sigma: float) -> Float64Array:
    """The normalised 1-D Gaussian kernel of standard deviation ``sigma`` (cut at 4 sigma)."""
    radius = max(1, math.ceil(BLUR_TRUNCATE * sigma))
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    kernel = np.exp(-0.5 * (x / sigma) ** 2)
    return kernel / kernel.sum()


def gaussian_blur(image: np.ndarray, sigma: float) -> Float64Array:
    """Blur a 2-D grid with a separable Gaussian of standard deviation ``sigma`` cells.

    The border is mirrored (edge cell repeated, as SciPy's ``reflect`` mode), so a constant grid
    stays constant and no mass leaks off the map. ``sigma <= 0`` returns an unblurred copy.

    Args:
        image: (H, W) grid.
        sigma: standard deviation in cells.

    Returns:
        (H, W) float64 blurred grid.
    """
    out = np.asarray(image, dtype=np.float64)
    if sigma <= 0:
        return out.copy()
    kernel = gaussian_kernel(sigma)
    radius = kernel.size // 2
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (radius, radius)
        padded = np.pad(out, pad, mode="symmetric")
        # One matrix product per axis: every window of the padded grid against the kernel.
        out = sliding_window_view(padded, kernel.size, axis=axis) @ kernel
    return out


def salt_and_pepper(
    image: Float64Array, rng: np.random.Generator, density: float, salt_fraction: float
) -> Float64Array:
    """Set a random ``density`` of cells to 1 (salt, with probability ``salt_fraction``) or 0.

    Both random fields are always drawn over the whole grid, so the stream of draws (and hence
    every later draw of the same generator) does not depend on the image's values.
    """
    noisy = rng.random(image.shape) < density
    salt = rng.random(image.shape) < salt_fraction
    out = image.copy()
    out[noisy & salt] = 1.0
    out[noisy & ~salt] = 0.0
    return out


def sigmoid(x: Float64Array, gain: float, midpoint: float) -> Float64Array:
    """The logistic ``1 / (1 + exp(-gain (x - midpoint)))``: any raw score into (0, 1)."""
    # Clip the exponent: far from the midpoint the value is 0 or 1 to float precision anyway.
    z = np.clip(gain * (x - midpoint), -60.0, 60.0)
    return 1.0 / (1.0 + np.exp(-z))
