"""No-fly zones as geofence polygons a ground station can load: the zone mask, vectorised.

A map's ``nofly`` layer is a raster (one bool per cell). :func:`zone_polygons` turns it into
hole-free polygons in cell coordinates (x = column, y = row; cell (r, c) is the square
[c - 0.5, c + 0.5] x [r - 0.5, r + 0.5]): rasterio's ``features.shapes`` traces each 4-connected
zone along its cell edges (exact: every vertex is a cell corner); a zone with a hole (free cells it
encloses) is cut along a row of cell centres through the hole, since a QGroundControl / MAVLink
fence polygon has no holes. Collinear vertices are dropped and each polygon is grown by ``pad``
cells (a mitred buffer: still rectilinear, 4 vertices for a rectangle).

The polygons are not simplified further, on purpose: a polygon with fewer vertices that still
covers every zone cell cuts across a concave corner of the trace, and there it covers the centre
of the free cell in that corner, where a plan may fly (Douglas-Peucker at 0.1-2 cells on a grown
45-degree staircase, a 1:4 staircase and an ellipse never kept every free centre out). A zone
drawn as rectangles costs 4 vertices each; a rasterised GeoJSON polygon 2 per step of its edge.

So a drone on a free cell's centre is never inside an exclusion polygon, and every point of a
zone cell is. :func:`fence_polygons` converts the vertices to (lat, lon) with the placement's own
``cell_to_latlon`` (the one cell -> WGS84 rule of :mod:`aoisearch.field.geo` /
:mod:`aoisearch.field.map_geo`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from affine import Affine
from rasterio import features
from shapely.geometry import LineString, Polygon, shape
from shapely.ops import split

from aoisearch.errors import FieldError
from aoisearch.field.geo import Placement
from aoisearch.types import BoolArray, IntArray

#: Cell-edge affine of rasterio's trace: pixel (col, row) corner -> cell coordinates (x, y).
CELL_EDGES = Affine(1.0, 0.0, -0.5, 0.0, 1.0, -0.5)
#: Cells a zone's polygon is grown by beyond its cell edges (a margin; below half a cell).
DEFAULT_PAD = 0.2


@dataclass(frozen=True)
class ZonePolygon:
    """One exclusion polygon of a no-fly zone, in cell coordinates (x = col, y = row)."""

    zone: int
    """1-based number of the zone (4-connected component of the mask, row-major order)."""
    polygon: Polygon
    """The simplified polygon (hole-free, covering the zone's cells it came from)."""


def zone_labels(nofly: BoolArray) -> tuple[IntArray, int]:
    """(H, W) 1-based zone number of each no-fly cell (0 elsewhere) and the number of zones.

    Zones are the 4-connected components of the mask (the moves' connectivity), numbered in
    row-major order of their first cell: how plans and ``aoisearch fly`` name a zone.
    """
    labels, traces = _traced(_mask(nofly))
    return labels, len(traces)


def _traced(mask: BoolArray) -> tuple[IntArray, list[Polygon]]:
    """Zone labels and the exact cell-edge trace of each zone (index k - 1 for zone k)."""
    if not mask.any():
        return np.zeros(mask.shape, dtype=np.int64), []
    traces = [
        shape(g)
        for g, _ in features.shapes(
            mask.astype(np.uint8), mask=mask, transform=CELL_EDGES, connectivity=4
        )
    ]
    burnt = features.rasterize(
        [(t, k + 1) for k, t in enumerate(traces)],
        out_shape=mask.shape,
        transform=CELL_EDGES,
        fill=0,
        dtype="int32",
    )  # a cell centre inside trace k (traces only meet along edges)
    found, first = np.unique(burnt.reshape(-1), return_index=True)
    order = [int(v) for _, v in sorted(zip(first, found, strict=True)) if v > 0]
    renumber = np.zeros(len(traces) + 1, dtype=np.int64)
    renumber[order] = np.arange(1, len(order) + 1)
    return renumber[burnt], [traces[v - 1] for v in order]


def describe_zone(nofly: BoolArray, cell: tuple[int, int]) -> str | None:
    """'no-fly zone k of n (rows a..b, cols c..d)' for the zone holding ``cell``; None if free."""
    labels, count = zone_labels(nofly)
    r, c = int(cell[0]), int(cell[1])
    height, width = labels.shape
    if not (0 <= r < height and 0 <= c < width) or labels[r, c] == 0:
        return None
    k = int(labels[r, c])
    rows, cols = np.nonzero(labels == k)
    return (
        f"no-fly zone {k} of {count} (rows {rows.min()}..{rows.max()}, "
        f"cols {cols.min()}..{cols.max()}, {rows.size} cells)"
    )


def zone_polygons(nofly: BoolArray, *, pad: float = DEFAULT_PAD) -> list[ZonePolygon]:
    """Hole-free polygons, in cell coordinates, that cover the no-fly cells (module notes).

    Args:
        nofly: (H, W) bool, True where a drone may not fly.
        pad: cells each polygon is grown by, in [0, 0.5) (below half a cell, so the centre of
            every free cell stays outside).

    Raises:
        FieldError: ``nofly`` is not a 2-D bool grid, or ``pad`` is outside [0, 0.5).
    """
    if not 0.0 <= pad < 0.5:
        raise FieldError(f"the fence pad must lie in [0, 0.5) cells, got {pad}")
    _, traces = _traced(_mask(nofly))
    return [
        ZonePolygon(zone, _grown(piece, pad))
        for zone, trace in enumerate(traces, start=1)
        for piece in _without_holes(trace)
    ]


def fence_polygons(
    polygons: Sequence[ZonePolygon], geo: Placement
) -> list[list[tuple[float, float]]]:
    """(lat, lon) vertices of each polygon (no closing repeat), through ``geo.cell_to_latlon``."""
    out = []
    for item in polygons:
        ring = np.asarray(item.polygon.exterior.coords)[:-1]
        lat, lon = geo.cell_to_latlon(ring[:, 1], ring[:, 0])
        out.append([(float(a), float(b)) for a, b in zip(lat, lon, strict=True)])
    return out


def _mask(nofly: BoolArray) -> BoolArray:
    mask = np.asarray(nofly)
    if mask.ndim != 2 or mask.dtype != np.bool_:
        raise FieldError(f"a no-fly mask must be a 2-D bool grid, got {mask.dtype} {mask.shape}")
    return mask


def _without_holes(polygon: Polygon) -> list[Polygon]:
    """The polygon cut into hole-free pieces along rows of cell centres through its holes."""
    done: list[Polygon] = []
    todo = [polygon]
    while todo:
        piece = todo.pop()
        if not piece.interiors:
            done.append(piece)
            continue
        hole = piece.interiors[0]
        y = np.floor(hole.bounds[1]) + 1.0  # a row of cell centres inside the hole (edges: .5)
        x0, _, x1, _ = piece.bounds
        cut = LineString([(x0 - 1.0, y), (x1 + 1.0, y)])
        parts = [g for g in split(piece, cut).geoms if isinstance(g, Polygon)]
        todo.extend(parts)
    return done


def _grown(exact: Polygon, pad: float) -> Polygon:
    """The trace without collinear vertices, grown by ``pad`` cells (mitred: still rectilinear)."""
    exact = exact.simplify(0.0)  # drops collinear vertices only
    if pad <= 0.0:
        return exact
    grown = exact.buffer(pad, join_style="mitre").simplify(0.0)
    assert isinstance(grown, Polygon) and not grown.interiors, "a hole-free trace grows hole-free"
    return grown
