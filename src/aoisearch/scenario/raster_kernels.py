"""The per-pixel colour rule and per-cell counting of a window, compiled (no per-pixel Python).

:func:`count_rule_pixels` is the compiled twin of :func:`aoisearch.scenario.imagery.rule_mask`
followed by a per-cell sum; ``tests/scenario/test_raster.py`` checks one against the other.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.types import IntArray

_HSV_SHIFT = 12  # OpenCV's fixed-point precision for 8-bit RGB -> HSV
_HSV_ONE = 1 << _HSV_SHIFT


def hsv_tables() -> tuple[IntArray, IntArray]:
    """OpenCV's fixed-point divisors: sdiv[v] = round((255 << 12) / v), hdiv[d] = round(...)."""
    v = np.arange(256, dtype=np.float64)
    sdiv = np.where(v > 0, np.rint(255 * _HSV_ONE / np.maximum(v, 1)), 0).astype(np.int64)
    hdiv = np.where(v > 0, np.rint(180 * _HSV_ONE / (6.0 * np.maximum(v, 1))), 0).astype(np.int64)
    return sdiv, hdiv


@nb.njit(cache=True, nogil=True)
def count_rule_pixels(
    rgb, valid, has_valid, cell_rows, cell_cols, hsv, low, high, sdiv, hdiv, counts, colour_range
):  # pragma: no cover - jitted
    """Add the pixels of one window that pass the colour rule to their cells.

    Args:
        rgb: (3, h, w) uint8 R, G, B planes of the window.
        valid: (h, w) bool, pixels that hold data (read only when ``has_valid``).
        has_valid: whether ``valid`` applies (else every pixel is valid).
        cell_rows: (h,) int64 cell row (of ``counts``) of each pixel row.
        cell_cols: (w,) int64 cell column of each pixel column.
        hsv: the rule is an OpenCV HSV box (else an RGB box).
        low, high: (3,) int64 inclusive box; an HSV hue with low > high wraps around.
        sdiv, hdiv: :func:`hsv_tables`.
        counts: (R, C, 2) int64: [..., 0] += passing pixels, [..., 1] += valid pixels.
        colour_range: (2, 3) int64 running min (row 0) and max (row 1) of R, G, B over valid pixels.
    """
    height = rgb.shape[1]
    width = rgb.shape[2]
    half = _HSV_ONE >> 1
    num_cols = counts.shape[1]
    # per-row sums in contiguous buffers, and the colour range in registers: the inner loop
    # touches no strided array but the pixels
    row_pass = np.zeros(num_cols, dtype=np.int64)
    row_valid = np.zeros(num_cols, dtype=np.int64)
    lo_r, lo_g, lo_b = colour_range[0, 0], colour_range[0, 1], colour_range[0, 2]
    hi_r, hi_g, hi_b = colour_range[1, 0], colour_range[1, 1], colour_range[1, 2]
    l0, l1, l2 = low[0], low[1], low[2]
    h0, h1, h2 = high[0], high[1], high[2]
    wraps = l0 > h0
    for y in range(height):
        row_pass[:] = 0
        row_valid[:] = 0
        for x in range(width):
            if has_valid and not valid[y, x]:
                continue
            cc = cell_cols[x]
            r = np.int64(rgb[0, y, x])
            g = np.int64(rgb[1, y, x])
            b = np.int64(rgb[2, y, x])
            lo_r = min(lo_r, r)
            lo_g = min(lo_g, g)
            lo_b = min(lo_b, b)
            hi_r = max(hi_r, r)
            hi_g = max(hi_g, g)
            hi_b = max(hi_b, b)
            row_valid[cc] += 1
            if hsv:
                v = max(r, g, b)
                diff = v - min(r, g, b)
                s = (diff * sdiv[v] + half) >> _HSV_SHIFT
                if v == r:
                    h = g - b
                elif v == g:
                    h = b - r + 2 * diff
                else:
                    h = r - g + 4 * diff
                h = (h * hdiv[diff] + half) >> _HSV_SHIFT
                if h < 0:
                    h += 180
                h = min(max(h, 0), 255)
                s = min(max(s, 0), 255)
                hue_ok = (h >= l0 or h <= h0) if wraps else (l0 <= h <= h0)
                ok = hue_ok and l1 <= s <= h1 and l2 <= v <= h2
            else:
                ok = l0 <= r <= h0 and l1 <= g <= h1 and l2 <= b <= h2
            if ok:
                row_pass[cc] += 1
        cr = cell_rows[y]
        for j in range(num_cols):
            counts[cr, j, 0] += row_pass[j]
            counts[cr, j, 1] += row_valid[j]
    colour_range[0, 0], colour_range[0, 1], colour_range[0, 2] = lo_r, lo_g, lo_b
    colour_range[1, 0], colour_range[1, 1], colour_range[1, 2] = hi_r, hi_g, hi_b
