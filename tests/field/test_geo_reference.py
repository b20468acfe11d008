"""GeoReference: cell <-> WGS84 round trips within a centimetre, axes, altitude <-> footprint."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod

from aoisearch.errors import ConfigError
from aoisearch.field import GeoReference, altitude_for_footprint, footprint_for_altitude

WGS84 = Geod(ellps="WGS84")


@settings(max_examples=60, deadline=None)
@given(
    lat=st.floats(-85.0, 85.0),
    lon=st.floats(-180.0, 180.0),
    heading=st.floats(0.0, 360.0, exclude_max=True),
    cell_m=st.floats(0.05, 100.0),
    rows=st.lists(st.floats(-10.0, 600.0), min_size=1, max_size=8),
    cols=st.lists(st.floats(-10.0, 600.0), min_size=1, max_size=8),
)
def test_round_trips_within_a_centimetre(lat, lon, heading, cell_m, rows, cols) -> None:
    n = min(len(rows), len(cols))
    r, c = np.array(rows[:n]), np.array(cols[:n])
    geo = GeoReference(origin_lat=lat, origin_lon=lon, cell_m=cell_m, heading_deg=heading)
    lats, lons = geo.cell_to_latlon(r, c)
    r2, c2 = geo.latlon_to_cell(lats, lons)
    assert np.hypot(r2 - r, c2 - c).max() * cell_m < 0.01
    lats2, lons2 = geo.cell_to_latlon(r2, c2)
    _, _, dist = WGS84.inv(lons, lats, lons2, lats2)
    assert np.max(dist) < 0.01
    # and the grid is metric: distance from the origin = cells x cell_m (aeqd is exact there)
    _, _, from_origin = WGS84.inv(np.full(n, lon), np.full(n, lat), lons, lats)
    np.testing.assert_allclose(from_origin, np.hypot(r, c) * cell_m, atol=0.01)


@pytest.mark.parametrize(
    ("heading", "row_bearing", "col_bearing"),
    [(0.0, 180.0, 90.0), (90.0, -90.0, 180.0), (-45.0, 135.0, 45.0)],
)
def test_axes_follow_the_heading(heading, row_bearing, col_bearing) -> None:
    geo = GeoReference(origin_lat=-12.9, origin_lon=-70.4, cell_m=44.0, heading_deg=heading)
    lat, lon = geo.cell_to_latlon([1, 0], [0, 1])
    az, _, dist = WGS84.inv([-70.4, -70.4], [-12.9, -12.9], lon, lat)
    np.testing.assert_allclose(dist, 44.0, atol=1e-6)
    for got, want in zip(az, (row_bearing, col_bearing), strict=True):
        assert math.isclose((got - want + 180) % 360 - 180, 0.0, abs_tol=1e-6)


def test_cell_of_rounds_to_the_nearest_centre() -> None:
    geo = GeoReference(origin_lat=18.54, origin_lon=-72.34, cell_m=2.0, heading_deg=20.0)
    lat, lon = geo.cell_to_latlon(7.45, 3.55)
    assert geo.cell_of(float(lat), float(lon)) == (7, 4)
    assert geo.cell_of(*geo.centre_latlon(12, 30)) == (12, 30)
    corners = geo.outline((25, 33), margin_m=5.0)
    assert len(corners) == 4
    r, c = geo.latlon_to_cell(*np.array(corners).T)
    np.testing.assert_allclose(r, [-3.0, -3.0, 27.0, 27.0], atol=1e-6)
    np.testing.assert_allclose(c, [-3.0, 35.0, 35.0, -3.0], atol=1e-6)


def test_altitude_and_footprint() -> None:
    paper_fov = math.degrees(2 * math.atan(0.5))
    assert altitude_for_footprint(10.0, paper_fov) == pytest.approx(10.0)
    assert footprint_for_altitude(10.0, paper_fov) == pytest.approx(10.0)
    for fov in (30.0, 62.2, 120.0):
        assert footprint_for_altitude(altitude_for_footprint(7.5, fov), fov) == pytest.approx(7.5)
    with pytest.raises(ConfigError, match="fov_deg"):
        altitude_for_footprint(10.0, 180.0)
    with pytest.raises(ConfigError, match="footprint_m"):
        altitude_for_footprint(0.0, 60.0)


@pytest.mark.parametrize(
    "kwargs", [{"origin_lat": 91.0}, {"cell_m": 0.0}, {"origin_lon": 200.0}, {"heading_deg": 400}]
)
def test_bad_references_are_refused(kwargs) -> None:
    base = {"origin_lat": 0.0, "origin_lon": 0.0, "cell_m": 1.0} | kwargs
    with pytest.raises(ConfigError):
        GeoReference(**base)
