"""A map's own georeferencing as a flight-plan reference: cells ↔ WGS84 through the map's CRS.

Maps imported from georeferenced imagery or GeoJSON record their CRS and the affine transform of
their cells (:func:`aoisearch.scenario.types.map_georef`). :class:`GridGeoReference` turns cell
coordinates into CRS coordinates with that transform and into WGS84 with pyproj, exactly, in any
CRS (UTM, web Mercator, a local azimuthal projection, degrees): no origin or cell size to type
again. It offers the methods of :class:`~aoisearch.field.geo.GeoReference` that the flight plan
and the live mission use.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.errors import FieldError
from aoisearch.field.geo import CellLookups
from aoisearch.scenario.types import MapGeoref
from aoisearch.types import Float64Array


@dataclass(frozen=True)
class GridGeoReference(CellLookups):
    """Where a map lies, from its meta: cell (row, col) ↔ (lat, lon) through its CRS."""

    georef: MapGeoref

    def __post_init__(self) -> None:
        if self.georef.cell_size_m is None:
            raise FieldError(
                "the map's meta has a CRS and geotransform but no cell_size_m; give --cell-m"
            )

    @property
    def cell_m(self) -> float:
        """Mean side of a cell on the ground (metres)."""
        size = self.georef.cell_size_m
        assert size is not None  # checked in __post_init__
        return float(np.sqrt(size[0] * size[1]))

    @cached_property
    def _transformers(self) -> tuple[Any, Any]:
        from pyproj import CRS, Transformer
        from pyproj.exceptions import CRSError

        try:
            crs = CRS.from_user_input(self.georef.crs)
        except CRSError as exc:
            raise FieldError(f"the map's CRS cannot be read: {exc}") from exc
        forward = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
        inverse = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        return forward, inverse

    def cell_to_latlon(self, rows: ArrayLike, cols: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """(lat, lon) in degrees of (fractional) cell coordinates; integers are cell centres."""
        x, y = self.georef.cell_centres_xy(rows, cols)
        lon, lat = self._transformers[0].transform(x, y, errcheck=True)
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    def latlon_to_cell(self, lat: ArrayLike, lon: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """Fractional (row, col) of latitudes/longitudes (round to get the cell)."""
        x, y = self._transformers[1].transform(
            np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64), errcheck=True
        )
        a, b, c, d, e, f = self.georef.geotransform
        det = a * e - b * d
        dx, dy = np.asarray(x) - c, np.asarray(y) - f
        col = (e * dx - b * dy) / det
        row = (-d * dx + a * dy) / det
        return row - 0.5, col - 0.5

    def outline(self, shape: tuple[int, int], margin_m: float = 0.0) -> list[tuple[float, float]]:
        """(lat, lon) corners of a map of ``shape`` cells, grown by ``margin_m`` (clockwise from
        the top-left; a closed polygon without the repeat)."""
        height, width = shape
        if height < 1 or width < 1:
            raise FieldError(f"a map outline needs a positive shape, got {shape}")
        size = self.georef.cell_size_m
        assert size is not None
        pad_r, pad_c = margin_m / size[0], margin_m / size[1]
        rows = np.array([-0.5 - pad_r, -0.5 - pad_r, height - 0.5 + pad_r, height - 0.5 + pad_r])
        cols = np.array([-0.5 - pad_c, width - 0.5 + pad_c, width - 0.5 + pad_c, -0.5 - pad_c])
        lat, lon = self.cell_to_latlon(rows, cols)
        return [(float(a), float(b)) for a, b in zip(lat, lon, strict=True)]
