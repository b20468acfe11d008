"""Geo-referencing: a map's cells ↔ WGS84 latitude/longitude, and camera altitude ↔ footprint.

A :class:`GeoReference` places the map on the ground: the centre of cell (0, 0) is at
(``origin_lat``, ``origin_lon``), cells are ``cell_m`` metres on a side, and the map's top edge
(the −row direction, the top of a north-up image) points at compass bearing ``heading_deg``
(clockwise from true north; 0 = north-up, +col = east, +row = south). The cell grid is laid on a
local **azimuthal equidistant** projection centred on the origin (PROJ ``aeqd`` on the WGS84
ellipsoid, computed with geodesics), so distances and bearings from the origin are exact and the
grid is a flat metric plane over the few kilometres a mission spans (the transverse scale error
is about 10⁻⁷ at 5 km from the origin). Round trips cell → lat/lon → cell agree to nanometres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike
from pyproj import Proj

from aoisearch.config import check_range
from aoisearch.errors import FieldError
from aoisearch.types import Float64Array


class Placement(Protocol):
    """What flight plans and live missions need of a map's place on the earth: a
    :class:`GeoReference` (origin, cell size, heading) or a map's own CRS grid
    (:class:`aoisearch.field.map_geo.GridGeoReference`)."""

    @property
    def cell_m(self) -> float:
        """Side of a cell on the ground, metres."""
        ...

    def cell_to_latlon(
        self, rows: ArrayLike, cols: ArrayLike
    ) -> tuple[Float64Array, Float64Array]: ...
    def cell_of(self, lat: float, lon: float) -> tuple[int, int]: ...
    def centre_latlon(self, row: int, col: int) -> tuple[float, float]: ...
    def outline(
        self, shape: tuple[int, int], margin_m: float = 0.0
    ) -> list[tuple[float, float]]: ...


class CellLookups:
    """The point lookups every placement derives from its two conversions (written once)."""

    def cell_to_latlon(self, rows: ArrayLike, cols: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """(lat, lon) of fractional (row, col) cell coordinates."""
        raise NotImplementedError

    def latlon_to_cell(self, lat: ArrayLike, lon: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """Fractional (row, col) of the given latitudes/longitudes."""
        raise NotImplementedError

    def cell_of(self, lat: float, lon: float) -> tuple[int, int]:
        """The (row, col) of the cell containing a point (nearest cell centre)."""
        r, c = self.latlon_to_cell(lat, lon)
        return int(np.floor(float(r) + 0.5)), int(np.floor(float(c) + 0.5))

    def centre_latlon(self, row: int, col: int) -> tuple[float, float]:
        """(lat, lon) of the centre of one cell."""
        lat, lon = self.cell_to_latlon(row, col)
        return float(lat), float(lon)


@dataclass(frozen=True, kw_only=True)
class GeoReference(CellLookups):
    """Where a map lies on the earth (see the module notes for the conventions)."""

    origin_lat: float
    """Latitude (degrees, WGS84) of the centre of cell (0, 0)."""
    origin_lon: float
    """Longitude (degrees, WGS84) of the centre of cell (0, 0)."""
    cell_m: float
    """Side of a cell on the ground, in metres."""
    heading_deg: float = 0.0
    """Compass bearing of the map's top edge direction (−row), clockwise from north."""

    def __post_init__(self) -> None:
        owner = "GeoReference"
        check_range(owner, "origin_lat", self.origin_lat, -89.0, 89.0)
        check_range(owner, "origin_lon", self.origin_lon, -180.0, 180.0)
        check_range(owner, "cell_m", self.cell_m, 0.0, 10_000.0, low_open=True)
        check_range(owner, "heading_deg", self.heading_deg, -360.0, 360.0)

    @cached_property
    def _aeqd(self) -> Proj:
        """The local azimuthal equidistant projection: WGS84 (lon, lat) <-> (east, north) m."""
        return Proj(
            f"+proj=aeqd +lat_0={self.origin_lat!r} +lon_0={self.origin_lon!r} "
            "+x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"
        )

    def _axes(self) -> tuple[float, float, float, float]:
        """(east, north) unit vectors of the +row and +col axes."""
        h = math.radians(self.heading_deg)
        # −row points at the heading, so +row points at heading + 180°; +col at heading + 90°.
        return -math.sin(h), -math.cos(h), math.cos(h), -math.sin(h)

    # ------------------------------------------------------------------ metric plane
    def cell_to_local(self, rows: ArrayLike, cols: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """(east_m, north_m) of (fractional) cell coordinates from the origin cell's centre."""
        r = np.asarray(rows, dtype=np.float64) * self.cell_m
        c = np.asarray(cols, dtype=np.float64) * self.cell_m
        re, rn, ce, cn = self._axes()
        return r * re + c * ce, r * rn + c * cn

    def local_to_cell(self, east: ArrayLike, north: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """Fractional (row, col) of local (east_m, north_m) offsets (the axes are orthonormal)."""
        e = np.asarray(east, dtype=np.float64)
        n = np.asarray(north, dtype=np.float64)
        re, rn, ce, cn = self._axes()
        return (e * re + n * rn) / self.cell_m, (e * ce + n * cn) / self.cell_m

    # ------------------------------------------------------------------ WGS84
    def cell_to_latlon(self, rows: ArrayLike, cols: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """(lat, lon) in degrees of the given (fractional) cell coordinates; integers = centres."""
        east, north = self.cell_to_local(rows, cols)
        lon, lat = self._aeqd(east, north, inverse=True, errcheck=True)
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    def latlon_to_cell(self, lat: ArrayLike, lon: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """Fractional (row, col) of the given latitudes/longitudes (round to get the cell)."""
        east, north = self._aeqd(
            np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64), errcheck=True
        )
        return self.local_to_cell(east, north)

    def outline(self, shape: tuple[int, int], margin_m: float = 0.0) -> list[tuple[float, float]]:
        """(lat, lon) corners of a map of ``shape`` cells (cell edges), grown by ``margin_m``.

        Returns the four corners clockwise from the top-left (a closed polygon without the repeat).
        """
        height, width = shape
        if height < 1 or width < 1:
            raise FieldError(f"a map outline needs a positive shape, got {shape}")
        pad = margin_m / self.cell_m
        rows = np.array([-0.5 - pad, -0.5 - pad, height - 0.5 + pad, height - 0.5 + pad])
        cols = np.array([-0.5 - pad, width - 0.5 + pad, width - 0.5 + pad, -0.5 - pad])
        lat, lon = self.cell_to_latlon(rows, cols)
        return [(float(a), float(b)) for a, b in zip(lat, lon, strict=True)]


def altitude_for_footprint(footprint_m: float, fov_deg: float) -> float:
    """Height above ground (m) at which a nadir camera of field of view ``fov_deg`` sees
    ``footprint_m`` metres across: ``footprint / (2 tan(fov / 2))``.

    The paper's field test (10 m altitude, ≈ 10 m footprint) implies fov ≈ 53.1° (2 atan ½).
    """
    check_range("altitude_for_footprint", "footprint_m", footprint_m, 0.0, None, low_open=True)
    check_range(
        "altitude_for_footprint", "fov_deg", fov_deg, 0.0, 180.0, low_open=True, high_open=True
    )
    return footprint_m / (2.0 * math.tan(math.radians(fov_deg) / 2.0))


def footprint_for_altitude(altitude_m: float, fov_deg: float) -> float:
    """Ground width (m) a nadir camera of field of view ``fov_deg`` sees from ``altitude_m``."""
    check_range("footprint_for_altitude", "altitude_m", altitude_m, 0.0, None, low_open=True)
    check_range(
        "footprint_for_altitude", "fov_deg", fov_deg, 0.0, 180.0, low_open=True, high_open=True
    )
    return 2.0 * altitude_m * math.tan(math.radians(fov_deg) / 2.0)
