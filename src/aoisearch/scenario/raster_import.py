"""Imagery of any size to a map, window by window: per-cell fractions of pixels passing a rule.

The grid is given either as ``grid=(rows, cols)`` (``numpy.array_split`` boundaries over the
pixels, the authors' ``createMap``) or as ``cell_m``, a cell side on the ground in metres: the grid
then follows the image's extent and resolution (``floor(extent / cell)`` cells per axis, anchored
at the top-left corner; the remainder, less than a cell, is left out), so a strip gives a
rectangular map. Pixel boundaries of the cells are rounded to whole pixels.

The image is read one window of whole cells at a time (:mod:`aoisearch.scenario.raster`), the
colour rule and the per-cell counts run compiled over the window, and only the (rows, cols)
counts are kept: memory is that of one window (:data:`~aoisearch.scenario.raster.WINDOW_PIXELS`
pixels) plus GDAL's capped block cache, whatever the image's size. With ``min_px_per_cell`` the
reading uses the coarsest overview (a COG's, or a JPEG's DCT-scaled ones) whose cells still span
that many pixels, trading exactness for speed on large cells.

The map's meta records where it lies when the image is georeferenced: ``crs`` (``EPSG:xxxx`` or
WKT), ``geotransform`` (affine ``a, b, c, d, e, f`` from cell-edge coordinates (col, row) to CRS
coordinates: ``x = a·col + b·row + c``, ``y = d·col + e·row + f``) and ``cell_size_m`` ((row, col)
ground metres of a cell). See :func:`aoisearch.scenario.types.map_georef`.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.config import check_int
from aoisearch.errors import ConfigError, ImportFailedError
from aoisearch.scenario import raster
from aoisearch.scenario.imagery import (
    AUTHORS_RED_RGB_BOX,
    BLUE_TARP_HSV_BOX,
    Box,
    check_box,
    check_grid,
    split_sizes,
)
from aoisearch.scenario.raster_kernels import count_rule_pixels, hsv_tables
from aoisearch.scenario.types import AoiMap
from aoisearch.types import IntArray

#: Relative tolerance when a cell size meets the pixel size or the image's extent.
_TOLERANCE = 1e-9


def edges_for_grid(info: raster.RasterInfo, grid: tuple[int, int]) -> tuple[IntArray, IntArray]:
    rows, cols = grid
    if info.height < rows or info.width < cols:
        raise ImportFailedError(
            f"the image is {info.height} x {info.width} pixels, smaller than the {rows} x {cols} "
            f"grid; every cell needs at least one pixel: use a smaller --grid"
        )
    row_edges = np.concatenate(([0], np.cumsum(split_sizes(info.height, rows))))
    col_edges = np.concatenate(([0], np.cumsum(split_sizes(info.width, cols))))
    return row_edges.astype(np.int64), col_edges.astype(np.int64)


def edges_for_cell(
    info: raster.RasterInfo, cell_m: float
) -> tuple[IntArray, IntArray, float, float]:
    row_m, col_m = raster.ground_pixel_size_m(info)
    if cell_m < max(row_m, col_m) * (1 - _TOLERANCE):
        raise ImportFailedError(
            f"a cell of {cell_m:g} m is smaller than a pixel of {str(info.path)!r} "
            f"({row_m:.4g} x {col_m:.4g} m on the ground); use --cell-m >= {max(row_m, col_m):.4g}"
        )
    cell_px_row, cell_px_col = cell_m / row_m, cell_m / col_m
    rows = math.floor(info.height / cell_px_row + _TOLERANCE)
    cols = math.floor(info.width / cell_px_col + _TOLERANCE)
    if rows < 1 or cols < 1:
        raise ImportFailedError(
            f"a cell of {cell_m:g} m is larger than the image {str(info.path)!r} "
            f"({info.height * row_m:.1f} x {info.width * col_m:.1f} m on the ground); use a "
            f"smaller --cell-m"
        )
    row_edges = raster.pixel_edges(info.height, cell_px_row, rows)
    col_edges = raster.pixel_edges(info.width, cell_px_col, cols)
    return row_edges, col_edges, cell_px_row, cell_px_col


def _overview_factor(
    info: raster.RasterInfo, row_edges: IntArray, col_edges: IntArray, min_px: int
) -> int:
    if min_px <= 0 or not info.overviews:
        return 1
    smallest = int(min(np.diff(row_edges).min(), np.diff(col_edges).min()))
    usable = [f for f in info.overviews if smallest / f >= min_px]
    return max(usable, default=1)


def _rule(rgb_box: Box | None, hsv_box: Box | None) -> tuple[bool, Box, dict[str, Any]]:
    if (rgb_box is None) == (hsv_box is None):
        raise ConfigError(
            "give exactly one colour rule, rgb_box or hsv_box (e.g. hsv_box="
            f"{BLUE_TARP_HSV_BOX} for blue tarps, rgb_box={AUTHORS_RED_RGB_BOX} for red)"
        )
    kind, box = ("rgb", rgb_box) if rgb_box is not None else ("hsv", hsv_box)
    low, high = check_box(box, kind)
    return kind == "hsv", (low, high), {"kind": f"{kind}_box", "low": list(low), "high": list(high)}


def count_cells(
    path: Path,
    info: raster.RasterInfo,
    row_edges: IntArray,
    col_edges: IntArray,
    *,
    hsv: bool,
    box: Box,
    factor: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-cell (rows, cols, 2) passing and valid pixels, the (2, 3) colour range, and the
    (rows, cols) pixels of each cell at the level read, counted window by window."""
    rasterio = raster._rasterio()
    low, high = (np.asarray(end, dtype=np.int64) for end in box)
    sdiv, hdiv = hsv_tables()
    counts = np.zeros((len(row_edges) - 1, len(col_edges) - 1, 2), dtype=np.int64)
    colour_range = np.array([[255, 255, 255], [0, 0, 0]], dtype=np.int64)
    no_mask = np.zeros((1, 1), dtype=np.bool_)
    level = None if factor == 1 else info.overviews.index(factor)
    with raster.open_raster(path) as (dataset, _):
        if level is not None:
            dataset = rasterio.open(path, overview_level=level)
            scale_r, scale_c = dataset.height / info.height, dataset.width / info.width
            row_edges = np.rint(row_edges * scale_r).astype(np.int64)
            col_edges = np.rint(col_edges * scale_c).astype(np.int64)
            if (np.diff(row_edges) < 1).any() or (np.diff(col_edges) < 1).any():
                raise ImportFailedError(f"overview x{factor} of {str(path)!r} is too coarse")
        try:
            block_rows = int(dataset.block_shapes[0][0])
            for r0, r1, c0, c1 in raster.windows(row_edges, col_edges, block_rows=block_rows):
                y0, y1, x0, x1 = row_edges[r0], row_edges[r1], col_edges[c0], col_edges[c1]
                window = rasterio.windows.Window(int(x0), int(y0), int(x1 - x0), int(y1 - y0))
                rgb, valid = raster.read_rgb_window(dataset, info, window)
                rgb = np.ascontiguousarray(rgb)
                cell_rows = np.repeat(np.arange(r1 - r0), np.diff(row_edges[r0 : r1 + 1]))
                cell_cols = np.repeat(np.arange(c1 - c0), np.diff(col_edges[c0 : c1 + 1]))
                count_rule_pixels(
                    rgb,
                    no_mask if valid is None else valid,
                    valid is not None,
                    cell_rows,
                    cell_cols,
                    hsv,
                    low,
                    high,
                    sdiv,
                    hdiv,
                    counts[r0:r1, c0:c1],
                    colour_range,
                )
        finally:
            if level is not None:
                dataset.close()
    total = np.outer(np.diff(row_edges), np.diff(col_edges)).astype(np.float64)
    return counts, colour_range, total


def import_raster(
    path: str | Path,
    *,
    grid: tuple[int, int] | None = None,
    cell_m: float | None = None,
    rgb_box: Box | None = None,
    hsv_box: Box | None = None,
    min_px_per_cell: int = 0,
    source: str = "image",
) -> AoiMap:
    """Turn an image of any size into a map of per-cell fractions of pixels passing a colour rule.

    Args:
        path: any image GDAL reads (GeoTIFF/COG, JPEG, PNG, ...), with its sidecars.
        grid: (rows, cols) of the map (default 180 x 180 when ``cell_m`` is not given).
        cell_m: side of a cell on the ground in metres (needs a georeferenced image).
        rgb_box: inclusive ((r, g, b), (r, g, b)) rule; give exactly one of the two rules.
        hsv_box: inclusive ((h, s, v), (h, s, v)) rule in OpenCV's scale; hue may wrap.
        min_px_per_cell: read the coarsest overview whose cells still span this many pixels a
            side (0: always the full resolution).
        source: the meta's ``source`` ("image" or "geotiff").

    Returns:
        A map with ``detector == truth``; meta: source, name, path, rule, grid, pixels,
        matched_pixel_fraction, nodata_fraction, and ``crs``/``geotransform``/``cell_size_m``
        where known.

    Raises:
        ImportFailedError: a missing, unreadable, truncated or one-colour image; an image smaller
            than the grid; a cell smaller than a pixel or larger than the image; ``cell_m``
            without georeferencing (or without a CRS).
        ConfigError: no rule or both, a bad box or grid, both ``grid`` and ``cell_m``.
    """
    path = Path(path)
    hsv, box, rule = _rule(rgb_box, hsv_box)
    if grid is not None and cell_m is not None:
        raise ConfigError("give the grid as --grid ROWSxCOLS or as --cell-m METRES, not both")
    if cell_m is not None and not (
        isinstance(cell_m, int | float) and math.isfinite(cell_m) and cell_m > 0
    ):
        raise ConfigError(f"cell_m must be a positive number of metres, got {cell_m!r}")
    check_int("import_raster", "min_px_per_cell", min_px_per_cell, 0)
    kind = "GeoTIFF" if source == "geotiff" else "image"
    with raster.open_raster(path, kind=kind) as (_, info):
        pass
    raster.check_colour_raster(info)
    transposed = info.exif_orientation >= 5
    cell_px = None
    if cell_m is not None:
        if info.exif_orientation != 1:
            raise ImportFailedError(
                f"{str(path)!r} is rotated by EXIF; --cell-m needs a north-up image"
            )
        row_edges, col_edges, *cell_px = edges_for_cell(info, float(cell_m))
    else:
        rows, cols = check_grid(grid if grid is not None else (180, 180))
        row_edges, col_edges = edges_for_grid(info, (cols, rows) if transposed else (rows, cols))
    factor = _overview_factor(info, row_edges, col_edges, min_px_per_cell)
    counts, colour_range, total = count_cells(
        path, info, row_edges, col_edges, hsv=hsv, box=box, factor=factor
    )
    passing, valid = counts[..., 0], counts[..., 1]
    num_valid = int(valid.sum())
    if num_valid == 0:
        raise ImportFailedError(f"every pixel of {str(path)!r} is nodata or transparent")
    if (colour_range[0] == colour_range[1]).all():
        colour = tuple(int(v) for v in colour_range[0])
        raise ImportFailedError(
            f"every pixel of {str(path)!r} has the same colour {colour}: the image is blank (a "
            f"failed export or an empty tile?); there is nothing for a colour rule to tell apart"
        )
    truth = raster.apply_orientation((passing / total).astype(np.float32), info.exif_orientation)
    matched = float(passing.sum() / total.sum())
    if matched == 0.0:
        warnings.warn(
            f"the colour rule {rule} matches no pixel of {str(path)!r}; the map holds no AoI "
            f"(check the box, or whether the colour is really there)",
            UserWarning,
            stacklevel=2,
        )
    meta: dict[str, Any] = {
        "source": source,
        "name": path.stem,
        "path": str(path),
        "rule": rule,
        "grid": list(truth.shape),
        "pixels": [info.height, info.width],
        "matched_pixel_fraction": matched,
        "nodata_fraction": float(1.0 - num_valid / total.sum()),
        "detector": "equals truth",
    }
    if factor > 1:
        meta["overview_factor"] = factor
    meta.update(grid_georef(info, row_edges, col_edges, cell_m, cell_px))
    return AoiMap(truth=truth, detector=truth.copy(), meta=meta)


def grid_georef(
    info: raster.RasterInfo,
    row_edges: IntArray,
    col_edges: IntArray,
    cell_m: float | None,
    cell_px: list[float] | None,
) -> dict[str, Any]:
    """The meta keys ``crs``, ``geotransform``, ``cell_size_m`` (and ``bounds``) of a grid."""
    if info.transform is None:
        return {"crs": None}
    rows, cols = len(row_edges) - 1, len(col_edges) - 1
    if cell_px is None:  # array_split cells: the mean cell (exact within a pixel)
        cell_px = [(row_edges[-1] - row_edges[0]) / rows, (col_edges[-1] - col_edges[0]) / cols]
    a, b, c, d, e, f = info.transform
    pr, pc = float(cell_px[0]), float(cell_px[1])
    out: dict[str, Any] = {
        "crs": info.crs,
        "geotransform": [a * pc, b * pr, c, d * pc, e * pr, f],
        "bounds": [c, f + e * info.height, c + a * info.width, f],
    }
    if cell_m is not None:
        out["cell_size_m"] = [float(cell_m), float(cell_m)]
    elif info.crs is not None:
        row_m, col_m = raster.ground_pixel_size_m(info)
        out["cell_size_m"] = [row_m * pr, col_m * pc]
    return out
