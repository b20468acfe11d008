"""A probability raster (one band of values in [0, 1]) to a map of per-cell means, by windows."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.config import check_int
from aoisearch.errors import ConfigError, ImportFailedError
from aoisearch.scenario import raster
from aoisearch.scenario.imagery import check_grid
from aoisearch.scenario.raster_import import edges_for_cell, edges_for_grid, grid_georef
from aoisearch.scenario.types import AoiMap


def import_probability(
    path: str | Path,
    *,
    grid: tuple[int, int] | None = None,
    cell_m: float | None = None,
    band: int | None = None,
) -> AoiMap:
    """Each cell's value is the mean of its pixels of ``band`` (nodata pixels count as 0).

    Raises:
        ImportFailedError: missing/unreadable file, values outside [0, 1], raster smaller than the
            grid, a cell smaller than a pixel or larger than the raster.
        ConfigError: several bands and no ``band``, a bad ``band`` or grid, ``grid`` and ``cell_m``.
    """
    rasterio = raster._rasterio()
    path = Path(path)
    if grid is not None and cell_m is not None:
        raise ConfigError("give the grid as --grid ROWSxCOLS or as --cell-m METRES, not both")
    with raster.open_raster(path, kind="GeoTIFF") as (dataset, info):
        if band is None and info.count != 1:
            raise ConfigError(
                f"{str(path)!r} has {info.count} bands: give a colour rule for an RGB raster, "
                f"or band=K (1..{info.count}) for a probability band"
            )
        chosen = 1 if band is None else band
        check_int("import_geotiff", "band", chosen, 1, info.count)
        cell_px: list[float] | None = None
        if cell_m is not None:
            row_edges, col_edges, *cell_px = edges_for_cell(info, float(cell_m))
        else:
            row_edges, col_edges = edges_for_grid(
                info, check_grid(grid if grid is not None else (180, 180))
            )
        sums = np.zeros((len(row_edges) - 1, len(col_edges) - 1), dtype=np.float64)
        low, high, missing = math.inf, -math.inf, 0
        for r0, r1, c0, c1 in raster.windows(row_edges, col_edges):
            y0, y1, x0, x1 = row_edges[r0], row_edges[r1], col_edges[c0], col_edges[c1]
            window = rasterio.windows.Window(int(x0), int(y0), int(x1 - x0), int(y1 - y0))
            try:
                values = dataset.read(chosen, window=window, masked=True)
            except rasterio.errors.RasterioIOError as exc:
                raise ImportFailedError(f"{str(path)!r} cannot be decoded: {exc}") from exc
            data = np.ma.filled(values.astype(np.float64), np.nan)
            bad = ~np.isfinite(data)
            missing += int(bad.sum())
            data = np.where(bad, 0.0, data)
            if (~bad).any():
                low, high = min(low, float(data[~bad].min())), max(high, float(data[~bad].max()))
            starts_r = row_edges[r0:r1] - y0
            starts_c = col_edges[c0:c1] - x0
            block = np.add.reduceat(np.add.reduceat(data, starts_r, axis=0), starts_c, axis=1)
            sums[r0:r1, c0:c1] = block
    if missing:
        warnings.warn(
            f"{missing} nodata/NaN pixel(s) of {str(path)!r} band {chosen} count as 0",
            UserWarning,
            stacklevel=3,
        )
    if low < 0.0 or high > 1.0:
        raise ImportFailedError(
            f"{str(path)!r} band {chosen} holds values {low:g}..{high:g}; a probability band must "
            f"lie in [0, 1] (scale it first, or give a colour rule for an RGB raster)"
        )
    counts = np.outer(np.diff(row_edges), np.diff(col_edges))
    truth = np.clip(sums / counts, 0.0, 1.0).astype(np.float32)
    meta: dict[str, Any] = {
        "source": "geotiff",
        "name": path.stem,
        "path": str(path),
        "rule": {"kind": "probability_band", "band": chosen},
        "grid": list(truth.shape),
        "pixels": [info.height, info.width],
        "detector": "equals truth",
    }
    meta.update(grid_georef(info, row_edges, col_edges, cell_m, cell_px))
    return AoiMap(truth=truth, detector=truth.copy(), meta=meta)
