"""No-fly zones of a map: drawn by the generator, or imported from GeoJSON polygons.

A zone is a set of cells a drone may not enter (an airport, a building, a crowd, water). The camera
still images the ground of a zone from outside it, so AoI inside a zone can be covered from its
border. The flight rule itself (a blocked move is a hover) is the simulator's
(:mod:`aoisearch.sim.flight`); this module only makes the ``nofly`` layer of an :class:`AoiMap`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from aoisearch.errors import ImportFailedError, MapFormatError
from aoisearch.scenario.types import AoiMap
from aoisearch.types import BoolArray

_NEIGHBOURS = ((1, 0), (0, 1), (-1, 0), (0, -1))


def random_zones(
    rng: np.random.Generator,
    shape: tuple[int, int],
    count: int,
    size_range: tuple[float, float],
    keep_clear: int,
) -> BoolArray:
    """(H, W) ``count`` axis-aligned rectangles of random sides, none over the top-left corner.

    Args:
        rng: the map's generator (drawn from after every other feature of the map).
        shape: (H, W).
        count: number of rectangles.
        size_range: (min, max) side in cells.
        keep_clear: rows and columns of the top-left corner kept flyable (the default start area).

    Pockets of free cells that the zones cut off from the rest are filled in (:func:`fill_pockets`).
    """
    height, width = shape
    nofly = np.zeros(shape, dtype=np.bool_)
    sides = rng.uniform(size_range[0], size_range[1], size=(count, 2))
    corners = rng.random((count, 2))
    for (h, w), (u, v) in zip(sides, corners, strict=True):
        h, w = max(round(h), 1), max(round(w), 1)
        r0 = int(u * max(height - h, 1))
        c0 = int(v * max(width - w, 1))
        nofly[r0 : r0 + h, c0 : c0 + w] = True
    nofly[:keep_clear, :keep_clear] = False
    return fill_pockets(nofly)


def fill_pockets(nofly: BoolArray) -> BoolArray:
    """``nofly`` with every 4-connected free region but the largest one filled in."""
    free = ~nofly
    labels = np.full(nofly.shape, -1, dtype=np.int64)
    sizes: list[int] = []
    height, width = nofly.shape
    for start in zip(*np.nonzero(free), strict=True):  # once per region, at its first cell
        if labels[start] >= 0:
            continue
        k = len(sizes)
        labels[start] = k
        stack, size = [start], 0
        while stack:
            r, c = stack.pop()
            size += 1
            for dr, dc in _NEIGHBOURS:
                nr, nc = r + dr, c + dc
                if 0 <= nr < height and 0 <= nc < width and free[nr, nc] and labels[nr, nc] < 0:
                    labels[nr, nc] = k
                    stack.append((nr, nc))
        sizes.append(size)
    if len(sizes) <= 1:
        return nofly.copy()
    return nofly | (free & (labels != int(np.argmax(sizes))))


def with_zones(aoi_map: AoiMap, nofly: BoolArray | None, source: str) -> AoiMap:
    """``aoi_map`` with ``nofly`` added to its zones; meta records where they came from."""
    if nofly is None:
        return aoi_map
    merged = nofly if aoi_map.nofly is None else (aoi_map.nofly | nofly)
    meta = {**aoi_map.meta, "nofly": {"source": source, "cells": int(merged.sum())}}
    return dataclasses.replace(aoi_map, nofly=np.ascontiguousarray(merged), meta=meta)


def import_nofly_geojson(aoi_map: AoiMap, path: str | Path) -> AoiMap:
    """Add the polygons of a GeoJSON file (lon/lat) to the no-fly zones of an imported map.

    A cell is no-fly when any part of it lies in a polygon (a zone is never shrunk). The map must
    carry its window (``meta['window']``: lon, lat, km), as
    :func:`aoisearch.scenario.import_geojson` records it.

    Raises:
        ImportFailedError: the map has no window, the file holds no polygon, or a polygon lies
            wholly outside the map (the message names it).
        MapFormatError: the zones leave less than 5 % of the map flyable.
    """
    from aoisearch.scenario import geo  # the geo extra, only for this import

    window = aoi_map.meta.get("window")
    if not isinstance(window, dict) or not {"lon", "lat", "km"} <= set(window):
        raise ImportFailedError(
            "no-fly polygons need a geo-referenced map (meta['window'] with lon, lat, km, as "
            "`aoisearch scenario import-geojson` writes); this map has none"
        )
    shapely = geo._require("shapely")
    pyproj = geo._require("pyproj")
    lon, lat, km = float(window["lon"]), float(window["lat"]), float(window["km"])
    polygons = geo.read_geojson_polygons(path)
    to_local = pyproj.Transformer.from_crs(
        "EPSG:4326", geo.local_projection(lon, lat), always_xy=True
    )
    half = 500.0 * km
    frame = shapely.box(-half, -half, half, half)
    local = []
    for i, polygon in enumerate(polygons):
        projected = shapely.transform(
            polygon, lambda xy: np.column_stack(to_local.transform(xy[:, 0], xy[:, 1]))
        )
        if not projected.intersects(frame):
            raise ImportFailedError(
                f"no-fly polygon {i} of {str(path)!r} lies wholly outside the map window "
                f"(lon {lon:g}, lat {lat:g}, {km:g} km); check its coordinates (lon, lat order)"
            )
        local.append(projected)
    rows, cols = aoi_map.shape
    supersample = 8
    fine = geo.rasterise_coverage(
        local, (-half, -half, half, half), (rows * supersample, cols * supersample)
    )
    nofly = np.asarray(fine.reshape(rows, supersample, cols, supersample).any(axis=(1, 3)))
    zoned = with_zones(aoi_map, nofly, f"geojson:{Path(path).name}")
    assert zoned.nofly is not None
    check_flyable_share(zoned.nofly)
    return zoned


def check_flyable_share(nofly: BoolArray, minimum: float = 0.05) -> None:
    """Refuse zones that leave less than ``minimum`` of the map flyable."""
    share = 1.0 - float(np.mean(nofly))
    if share < minimum:
        raise MapFormatError(
            f"no-fly zones cover {100 * (1 - share):.1f} % of the map, leaving {100 * share:.1f} % "
            f"flyable (at least {100 * minimum:g} % is needed); shrink or remove zones"
        )
