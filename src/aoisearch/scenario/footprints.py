"""A real truth for imported imagery: polygons (e.g. OSM building footprints) laid on its grid.

``scenario import PHOTO --truth FOOTPRINTS.geojson``: the colour rule on the photo is the
*detector* (what the drone's camera would flag, false positives and misses included), the
polygons are the *truth* (each cell: the fraction of its area they cover, measured on a grid
``supersample`` times finer). The polygons (WGS84 lon/lat) are projected into the map's own CRS
and rasterised on its geotransform, so truth and detector share the grid exactly.
:func:`detector_scores` says how good the rule is against the truth, per cell.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.config import check_int
from aoisearch.errors import ImportFailedError
from aoisearch.scenario.geo import rasterise_coverage, read_geojson_polygons
from aoisearch.scenario.types import AOI_THRESHOLD, AoiMap, map_georef
from aoisearch.types import FloatArray


def polygon_truth(
    path: str | Path, aoi_map: AoiMap, *, supersample: int = 8
) -> tuple[FloatArray, int]:
    """(H, W) float32 covered fraction of each cell of ``aoi_map``, and how many polygons touch it.

    Raises:
        ImportFailedError: the map does not know where it lies, is not north-up, or the file
            holds no polygon.
    """
    import shapely
    from pyproj import Transformer

    check_int("polygon_truth", "supersample", supersample, 1, 64)
    georef = map_georef(aoi_map.meta)
    if georef is None:
        raise ImportFailedError(
            "a polygon truth needs a georeferenced image (its CRS and geotransform) to lay the "
            "polygons on the grid"
        )
    a, b, c, d, e, f = georef.geotransform
    if b != 0 or d != 0 or a <= 0 or e >= 0:
        raise ImportFailedError("a polygon truth needs a north-up image (no rotation terms)")
    polygons = read_geojson_polygons(path)
    to_map = Transformer.from_crs("EPSG:4326", georef.crs, always_xy=True)
    projected = [
        shapely.transform(p, lambda xy: np.column_stack(to_map.transform(xy[:, 0], xy[:, 1])))
        for p in polygons
    ]
    height, width = aoi_map.shape
    bounds = (c, f + e * height, c + a * width, f)
    outline = shapely.box(*bounds)
    inside = [p for p in projected if p.intersects(outline)]
    fine = rasterise_coverage(inside, bounds, (height * supersample, width * supersample))
    truth = fine.reshape(height, supersample, width, supersample).mean(axis=(1, 3))
    return truth.astype(np.float32), len(inside)


def detector_scores(
    truth: FloatArray, detector: FloatArray, threshold: float = AOI_THRESHOLD
) -> dict[str, float]:
    """Cell-level precision, recall and F1 of ``detector > threshold`` against the truth's cells
    above it, and the area-weighted (soft) versions: Σ min(d, t) / Σ d and Σ min(d, t) / Σ t."""
    positive, actual = detector > threshold, truth > threshold
    hits = float(np.sum(positive & actual))
    precision = hits / max(float(positive.sum()), 1.0)
    recall = hits / max(float(actual.sum()), 1.0)
    overlap = float(np.minimum(truth, detector).sum())
    return {
        "threshold": threshold,
        "precision": precision,
        "recall": recall,
        "f1": 2 * precision * recall / max(precision + recall, 1e-12),
        "soft_precision": overlap / max(float(detector.sum()), 1e-12),
        "soft_recall": overlap / max(float(truth.sum()), 1e-12),
        "truth_cells": float(actual.sum()),
        "detected_cells": float(positive.sum()),
    }


def with_polygon_truth(aoi_map: AoiMap, path: str | Path, *, supersample: int = 8) -> AoiMap:
    """``aoi_map`` (an imported image: detector = its colour rule) with the polygons as truth.

    The meta records the truth's source and the detector's scores against it.
    """
    truth, count = polygon_truth(path, aoi_map, supersample=supersample)
    if count == 0:
        raise ImportFailedError(f"no polygon of {str(path)!r} lies over the image")
    scores = detector_scores(truth, aoi_map.detector)
    meta: dict[str, Any] = dict(aoi_map.meta)
    meta["truth"] = {
        "kind": "polygon_coverage",
        "path": str(path),
        "polygons": count,
        "supersample": supersample,
    }
    meta["detector"] = {"kind": "colour rule", "rule": meta.get("rule"), "scores": scores}
    return AoiMap(truth=truth, detector=aoi_map.detector, meta=meta)
