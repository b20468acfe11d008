"""The ``mining`` preset: the densest windows of the packaged Madre de Dios 2024 mining polygons.

The paper's Task 2 flies over five Peruvian regions of illegal gold mining. We stand in for them
with the five densest non-overlapping 8 × 8 km windows of Earth Genome's 2024 Amazon Mining Watch
polygons (``madre_de_dios_2024.geojson``, CC BY 4.0), found deterministically:

1. project every polygon to UTM zone 19S (EPSG:32719, which holds the whole data set) and
   rasterise it at ``SEARCH_RESOLUTION_M``;
2. score every candidate window centre on a ``CANDIDATE_STEP_KM`` grid by the mined fraction of its
   window (an integral image makes each score O(1));
3. take the best candidate, drop every candidate whose window would overlap it (with a
   ``SEPARATION_MARGIN_KM`` margin for the small difference between UTM and each window's own
   projection), and repeat until five are chosen;
4. rasterise each chosen window with :func:`aoisearch.scenario.geo.import_geojson` (180 × 180).

The result is cached in ``data/mining_windows.npz`` so that loading needs neither rasterio nor the
search; :func:`build_mining_preset` rebuilds it (a test checks the cache equals a rebuild).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.errors import MapFormatError
from aoisearch.scenario.io import atomic_savez
from aoisearch.scenario.resources import data_dir, data_path
from aoisearch.scenario.types import AoiMap

MINING_GEOJSON = "madre_de_dios_2024.geojson"
MINING_CACHE = "mining_windows.npz"
NUM_WINDOWS = 5
WINDOW_KM = 8.0
GRID = (180, 180)
SUPERSAMPLE = 8
SEARCH_CRS = "EPSG:32719"
SEARCH_RESOLUTION_M = 100.0
CANDIDATE_STEP_KM = 1.0
SEPARATION_MARGIN_KM = 0.2
CITATION = "Earth Genome, Amazon Mining Watch 2024 (CC BY 4.0)"


def find_mining_windows(geojson: str | Path | None = None) -> list[dict[str, float]]:
    """The centres of the ``NUM_WINDOWS`` densest non-overlapping windows, densest first.

    Returns:
        One dict per window: ``lon``, ``lat`` (centre, degrees) and ``search_fraction`` (the mined
        fraction measured by the coarse search raster).
    """
    from aoisearch.scenario.geo import _require, rasterise_coverage, read_geojson_polygons

    shapely = _require("shapely")
    pyproj = _require("pyproj")
    polygons = read_geojson_polygons(geojson if geojson is not None else data_path(MINING_GEOJSON))
    to_utm = pyproj.Transformer.from_crs("EPSG:4326", SEARCH_CRS, always_xy=True)
    projected = [
        shapely.transform(p, lambda xy: np.column_stack(to_utm.transform(xy[:, 0], xy[:, 1])))
        for p in polygons
    ]
    res = SEARCH_RESOLUTION_M
    window_px = round(WINDOW_KM * 1000.0 / res)
    step_px = round(CANDIDATE_STEP_KM * 1000.0 / res)
    west, south, east, north = shapely.total_bounds(np.array(projected, dtype=object))
    # Pad by half a window so that windows centred on the data's edge are scored correctly.
    pad = window_px // 2 * res
    west, south = np.floor((west - pad) / res) * res, np.floor((south - pad) / res) * res
    east, north = np.ceil((east + pad) / res) * res, np.ceil((north + pad) / res) * res
    shape = (round((north - south) / res), round((east - west) / res))
    mask = rasterise_coverage(projected, (west, south, east, north), shape).astype(np.int64)

    integral = np.zeros((shape[0] + 1, shape[1] + 1), dtype=np.int64)
    integral[1:, 1:] = mask.cumsum(0).cumsum(1)
    tops = np.arange(0, shape[0] - window_px + 1, step_px)
    lefts = np.arange(0, shape[1] - window_px + 1, step_px)
    t, left = np.meshgrid(tops, lefts, indexing="ij")
    sums = (
        integral[t + window_px, left + window_px]
        - integral[t, left + window_px]
        - integral[t + window_px, left]
        + integral[t, left]
    ).ravel()
    # Window centres in UTM metres (row 0 is the northern edge of the raster).
    centre_x = west + (left.ravel() + window_px / 2) * res
    centre_y = north - (t.ravel() + window_px / 2) * res
    order = np.lexsort((np.arange(sums.size), -sums))  # densest first, ties by position
    min_gap = (WINDOW_KM + SEPARATION_MARGIN_KM) * 1000.0
    chosen: list[int] = []
    for index in order:
        if all(
            abs(centre_x[index] - centre_x[c]) >= min_gap
            or abs(centre_y[index] - centre_y[c]) >= min_gap
            for c in chosen
        ):
            chosen.append(int(index))
            if len(chosen) == NUM_WINDOWS:
                break
    to_lonlat = pyproj.Transformer.from_crs(SEARCH_CRS, "EPSG:4326", always_xy=True)
    windows = []
    for index in chosen:
        lon, lat = to_lonlat.transform(centre_x[index], centre_y[index])
        windows.append(
            {
                "lon": round(float(lon), 5),
                "lat": round(float(lat), 5),
                "search_fraction": float(sums[index]) / window_px**2,
            }
        )
    return windows


def build_mining_preset(
    *, write: bool = True, geojson: str | Path | None = None, out: str | Path | None = None
) -> list[AoiMap]:
    """Search the windows, rasterise them, and (by default) rewrite the packaged cache.

    Args:
        write: write the cache (``out``, default ``data/mining_windows.npz``).
        geojson: the polygons (default: the packaged file).
        out: where to write the cache.

    Returns:
        The ``NUM_WINDOWS`` maps, densest first.
    """
    from aoisearch.scenario.geo import import_geojson

    source = Path(geojson) if geojson is not None else data_path(MINING_GEOJSON)
    maps = []
    for rank, window in enumerate(find_mining_windows(source), start=1):
        aoi_map = import_geojson(
            source,
            window=(window["lon"], window["lat"], WINDOW_KM),
            grid=GRID,
            supersample=SUPERSAMPLE,
        )
        meta = dict(aoi_map.meta)
        meta.update(
            source="mining",
            name=f"mining_{rank}",
            path=source.name,  # the packaged file name, so the cache does not depend on the tree
            rank=rank,
            search_fraction=window["search_fraction"],
            citation=CITATION,
        )
        maps.append(AoiMap(truth=aoi_map.truth, detector=aoi_map.detector, meta=meta))
    if write:
        target = Path(out) if out is not None else data_dir() / MINING_CACHE
        atomic_savez(
            target,
            truth=np.stack([m.truth for m in maps]),
            meta=np.array(json.dumps([m.meta for m in maps], sort_keys=True)),
        )
    return maps


def load_mining_maps(path: str | Path | None = None) -> list[AoiMap]:
    """The cached mining maps (densest first); ``detector == truth``.

    Raises:
        MapFormatError: the cache is missing or corrupt (rebuild it with ``build_mining_preset()``).
    """
    path = Path(path) if path is not None else data_dir() / MINING_CACHE
    try:
        with np.load(path, allow_pickle=False) as archive:
            truth = archive["truth"]
            metas: list[dict[str, Any]] = json.loads(str(archive["meta"]))
    except (OSError, KeyError, ValueError) as exc:
        raise MapFormatError(
            f"the mining cache {str(path)!r} is missing or corrupt ({exc}); rebuild it with "
            f"aoisearch.scenario.mining.build_mining_preset()"
        ) from exc
    if truth.ndim != 3 or len(metas) != truth.shape[0]:
        raise MapFormatError(f"the mining cache {str(path)!r} has inconsistent arrays")
    return [
        AoiMap(truth=t.copy(), detector=t.copy(), meta=m) for t, m in zip(truth, metas, strict=True)
    ]
