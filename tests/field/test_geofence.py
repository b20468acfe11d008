"""Geofenced plans: zone polygons that cover their cells and no free centre, legs that never cross
a zone, a .plan whose geoFence loads back as QGroundControl writes it, a WPL that ends at home."""

from __future__ import annotations

import itertools
import json
from collections import deque
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink import mavwp
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.errors import FieldError
from aoisearch.field import GeoReference, plan_from_path
from aoisearch.field.flightplan import check_path_clear
from aoisearch.field.geofence import describe_zone, zone_labels, zone_polygons
from aoisearch.field.simulate import path_home
from aoisearch.scenario import AoiMap, save_map
from aoisearch.sim import WorldConfig

runner = CliRunner()
GEO = GeoReference(origin_lat=18.54, origin_lon=-72.34, cell_m=2.0, heading_deg=20.0)
GEO_PLAN = GeoReference(origin_lat=18.54, origin_lon=-72.34, cell_m=2.0)  # what _plan gives
STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def bfs_labels(mask: np.ndarray) -> list[set[tuple[int, int]]]:
    """Reference: the 4-connected components of ``mask`` by a plain flood fill, row-major order."""
    seen = np.zeros_like(mask)
    components = []
    for start in zip(*np.nonzero(mask), strict=True):
        if seen[start]:
            continue
        seen[start] = True
        queue, cells = deque([start]), set()
        while queue:
            r, c = queue.popleft()
            cells.add((int(r), int(c)))
            for dr, dc in STEPS:
                n = (r + dr, c + dc)
                inside = 0 <= n[0] < mask.shape[0] and 0 <= n[1] < mask.shape[1]
                if inside and mask[n] and not seen[n]:
                    seen[n] = True
                    queue.append(n)
        components.append(cells)
    return components


def bfs_distance(free: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """Reference: 4-neighbour BFS steps from ``source`` over ``free`` cells (-1: unreachable)."""
    dist = np.full(free.shape, -1, dtype=np.int64)
    dist[source] = 0
    queue = deque([source])
    while queue:
        r, c = queue.popleft()
        for dr, dc in STEPS:
            n = (r + dr, c + dc)
            inside = 0 <= n[0] < free.shape[0] and 0 <= n[1] < free.shape[1]
            if inside and free[n] and dist[n] < 0:
                dist[n] = dist[r, c] + 1
                queue.append(n)
    return dist


@st.composite
def zone_masks(draw: st.DrawFn) -> np.ndarray:
    height, width = draw(st.integers(3, 14)), draw(st.integers(3, 14))
    mask = np.zeros((height, width), dtype=bool)
    for _ in range(draw(st.integers(0, 4))):  # rectangles
        r0, c0 = draw(st.integers(0, height - 1)), draw(st.integers(0, width - 1))
        h, w = draw(st.integers(1, height)), draw(st.integers(1, width))
        mask[r0 : r0 + h, c0 : c0 + w] = True
    cells = draw(st.lists(st.tuples(st.integers(0, height - 1), st.integers(0, width - 1))))
    for r, c in cells:  # single cells: staircases, diagonal touches, holes
        mask[r, c] = not mask[r, c]
    return mask


@settings(max_examples=150, deadline=None)
@given(zone_masks(), st.sampled_from([0.0, 0.2, 0.45]))
def test_zone_polygons_cover_every_zone_cell_and_no_free_centre(mask, pad) -> None:
    polygons = zone_polygons(mask, pad=pad)
    labels, count = zone_labels(mask)
    reference = bfs_labels(mask)
    assert count == len(reference)
    for k, cells in enumerate(reference, start=1):  # same components, same numbering
        assert {(int(r), int(c)) for r, c in np.argwhere(labels == k)} == cells
    assert (labels > 0).sum() == mask.sum()
    for item in polygons:
        assert item.polygon.is_valid and not item.polygon.interiors
        assert len(item.polygon.exterior.coords) - 1 >= 3
    union = shapely.union_all([p.polygon for p in polygons]) if polygons else shapely.Polygon()
    for r, c in np.argwhere(mask):  # the whole cell, not only its centre
        assert union.covers(shapely.box(c - 0.5, r - 0.5, c + 0.5, r + 0.5)), (r, c)
    for item in polygons:  # each polygon covers cells of its own zone only
        rows, cols = np.argwhere(labels == item.zone).T
        boxes = [
            shapely.box(c - 0.5, r - 0.5, c + 0.5, r + 0.5) for r, c in zip(rows, cols, strict=True)
        ]
        own = shapely.union_all(boxes)
        assert own.buffer(pad + 1e-9, join_style="mitre").covers(item.polygon)
    free_r, free_c = np.nonzero(~mask)
    for item in polygons:  # not even on the boundary: a drone at a free centre is outside
        assert not shapely.intersects_xy(item.polygon, free_c, free_r).any()


def test_rectangles_are_four_vertices_and_zones_are_named() -> None:
    mask = np.zeros((12, 12), dtype=bool)
    mask[2:5, 3:9] = True
    mask[7:10, 1:3] = True
    polygons = zone_polygons(mask)
    assert [len(p.polygon.exterior.coords) - 1 for p in polygons] == [4, 4]
    assert [p.zone for p in polygons] == [1, 2]
    assert describe_zone(mask, (8, 2)) == "no-fly zone 2 of 2 (rows 7..9, cols 1..2, 6 cells)"
    assert describe_zone(mask, (0, 0)) is None
    with pytest.raises(FieldError, match="bool"):
        zone_polygons(mask.astype(np.uint8))
    with pytest.raises(FieldError, match="pad"):
        zone_polygons(mask, pad=0.5)


def _zoned_map() -> AoiMap:
    """30 x 30 cells: AoI in the right half, a wall with a gap, a block and a zone with a hole."""
    truth = np.zeros((30, 30), dtype=np.float32)
    truth[4:26, 16:28] = 1.0
    nofly = np.zeros((30, 30), dtype=bool)
    nofly[0:22, 12:14] = True  # a wall from the top; the way round is below row 21
    nofly[6:10, 4:8] = True
    nofly[14:20, 20:26] = True
    nofly[16:18, 22:24] = False  # a hole (filled by no one: a drawn map would fill it)
    return AoiMap(truth, truth.copy(), {"name": "zoned"}, nofly=nofly)


def _cells_of_leg(a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
    assert a[0] == b[0] or a[1] == b[1], f"leg {a} -> {b} is not along a row or a column"
    rows = range(min(a[0], b[0]), max(a[0], b[0]) + 1)
    cols = range(min(a[1], b[1]), max(a[1], b[1]) + 1)
    return [(r, c) for r in rows for c in cols]


@pytest.mark.parametrize("end", ["rtl", "land"])
def test_plan_with_zones_loads_back_with_its_geofence_and_ends_home(tmp_path: Path, end) -> None:
    aoi_map = _zoned_map()
    save_map(tmp_path / "zoned.npz", aoi_map)
    out = tmp_path / "zoned.plan"
    result = runner.invoke(
        app,
        ["plan", "--maps", str(tmp_path / "zoned.npz"), "--method", "greedy", "--origin",
         "18.54,-72.34", "--cell-m", "2", "--heading", "20", "--steps", "300", "--start", "3,3",
         "--out", str(out), "--end", end],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "no-fly polygons" in result.output
    doc = json.loads(out.read_text())

    fence = doc["geoFence"]
    assert set(fence) == {"circles", "polygons", "version"}
    assert fence["version"] == 2 and fence["circles"] == []
    for polygon in fence["polygons"]:
        assert set(polygon) == {"inclusion", "polygon", "version"} and polygon["version"] == 1
        assert all(len(v) == 2 and all(isinstance(x, float) for x in v) for v in polygon["polygon"])
    inclusion = [p for p in fence["polygons"] if p["inclusion"]]
    exclusion = [p for p in fence["polygons"] if not p["inclusion"]]
    assert len(inclusion) == 1 and len(exclusion) >= 3  # 3 zones, the holed one cut in two

    def lonlat_polygon(vertices: list[list[float]]) -> shapely.Polygon:
        return shapely.Polygon([(lon, lat) for lat, lon in vertices])

    rows, cols = np.indices(aoi_map.shape).reshape(2, -1)
    lat, lon = GEO.cell_to_latlon(rows, cols)
    zone = aoi_map.nofly[rows, cols]
    fences = shapely.union_all([lonlat_polygon(p["polygon"]) for p in exclusion])
    inside = shapely.intersects_xy(fences, lon, lat)
    assert inside[zone].all()  # every zone cell centre is in an exclusion polygon
    assert not inside[~zone].any()  # no free cell centre is
    assert shapely.contains_xy(lonlat_polygon(inclusion[0]["polygon"]), lon, lat).all()

    items = doc["mission"]["items"]
    home = GEO.centre_latlon(3, 3)
    assert doc["mission"]["plannedHomePosition"] == pytest.approx([*home, 0])
    assert items[0]["command"] == 22 and items[0]["params"][4:6] == pytest.approx(home)
    assert items[-1]["command"] == (20 if end == "rtl" else 21)
    if end == "land":
        assert items[-1]["params"][4:6] == pytest.approx(home)
    assert items[-2]["command"] == 16 and items[-2]["params"][4:6] == pytest.approx(home)
    # every leg, take-off point to the last waypoint, runs along a row or a column of free cells
    cells = [GEO.cell_of(*item["params"][4:6]) for item in items if item["command"] in (22, 16)]
    assert len(cells) > 10 and cells[0] == cells[-1] == (3, 3)
    for a, b in itertools.pairwise(cells):
        for cell in _cells_of_leg(a, b):
            assert not aoi_map.nofly[cell], f"leg {a} -> {b} crosses zone cell {cell}"
    assert max(c for _, c in cells) > 14  # it went round the wall to the AoI

    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out.with_suffix(".waypoints"))) == len(items) + 1
    assert (loader.wp(0).x, loader.wp(0).y) == pytest.approx(home, abs=1e-8)
    last = loader.wp(loader.count() - 1)
    assert last.command == (20 if end == "rtl" else 21)
    before = loader.wp(loader.count() - 2)
    assert before.command == 16 and (before.x, before.y) == pytest.approx(home, abs=1e-8)


def test_path_home_is_a_shortest_flyable_path() -> None:
    aoi_map = _zoned_map()
    config = WorldConfig(camera_half_size=2)
    path = path_home([aoi_map], (3, 16), (3, 3), config)
    free = ~aoi_map.nofly
    free[:2, :] = free[-2:, :] = free[:, :2] = free[:, -2:] = False  # the footprint's edge band
    assert len(path) - 1 == bfs_distance(free, (3, 3))[3, 16] > 13 + 18  # round the wall
    assert tuple(path[0]) == (3, 16) and tuple(path[-1]) == (3, 3)
    assert (np.abs(np.diff(path, axis=0)).sum(axis=1) == 1).all()
    assert free[path[:, 0], path[:, 1]].all()
    with pytest.raises(FieldError, match="no flyable path"):
        path_home([aoi_map], (3, 3), (17, 22), WorldConfig(camera_half_size=0))  # in the hole


def test_a_plan_that_would_cross_a_zone_is_refused() -> None:
    nofly = _zoned_map().nofly
    around = [(3, 3), (3, 4), (3, 3)]
    plan = plan_from_path(around, GEO, 10.0, map_shape=(30, 30), nofly=nofly)
    assert len(plan.exclusions) >= 3 and plan.waypoints[-1] == plan.home
    with pytest.raises(FieldError, match=r"cell \(6, 4\) \(step 4\) in no-fly zone 2 of 3"):
        check_path_clear([(3, 3), (4, 3), (5, 3), (6, 3), (6, 4), (7, 4)], nofly)
    with pytest.raises(FieldError, match="jumps"):
        check_path_clear([(3, 3), (3, 20), (3, 3)], nofly)
    with pytest.raises(FieldError, match="not at home"):
        plan_from_path([(3, 3), (3, 4)], GEO, 10.0, nofly=nofly)
    with pytest.raises(FieldError, match="leaves"):
        check_path_clear([(0, 0), (-1, 0), (0, 0)], nofly)
    plan_from_path([(3, 3), (3, 4)], GEO, 10.0)  # no zones: RTL flies straight home, as before


def _plan(tmp_path: Path, aoi_map: AoiMap, *extra: str):
    save_map(tmp_path / "bad.npz", aoi_map)
    return runner.invoke(
        app,
        ["plan", "--maps", str(tmp_path / "bad.npz"), "--method", "greedy", "--origin",
         "18.54,-72.34", "--cell-m", "2", "--steps", "40", "--out", str(tmp_path / "bad.plan"),
         *extra],
    )  # fmt: skip


def test_plan_and_fly_refuse_or_warn_about_bad_maps(tmp_path: Path, geo) -> None:
    from aoisearch.errors import ConfigError, MapFormatError
    from aoisearch.field import LiveMission

    zoned = _zoned_map()
    result = _plan(tmp_path, zoned, "--start", "7,5")  # the start in a zone
    assert isinstance(result.exception, ConfigError), result.output
    assert "outside no-fly zones" in str(result.exception) and "[[7, 5]]" in str(result.exception)
    assert not (tmp_path / "bad.plan").exists()

    truth = np.ones((30, 30), dtype=np.float32)
    everything = AoiMap(truth, truth.copy(), {"name": "all"}, nofly=~np.zeros((30, 30), bool))
    result = _plan(tmp_path, everything)
    assert isinstance(result.exception, MapFormatError), result.output
    assert "no flyable cell" in str(result.exception)
    with pytest.raises(MapFormatError, match="no flyable cell"):
        LiveMission((30, 30), geo, "lawnmower", nofly=everything.nofly)

    # zones that cut the start off from most of the AoI: planned, with a warning that says so
    walled = np.zeros((30, 30), dtype=bool)
    walled[:, 10:12] = True
    cut_off = AoiMap(zoned.truth, zoned.detector, {"name": "walled"}, nofly=walled)
    result = _plan(tmp_path, cut_off, "--start", "3,3")
    assert result.exit_code == 0, result.output
    assert "warning: map 0: from the start (3, 3) a drone can image only" in result.output
    doc = json.loads((tmp_path / "bad.plan").read_text())
    assert doc["mission"]["items"][-1]["command"] == 20


def test_plan_with_return_home_fits_the_budget(tmp_path: Path) -> None:
    result = _plan(tmp_path, _zoned_map(), "--start", "3,3", "--return-home", "--reserve", "5")
    assert result.exit_code == 0, result.output
    assert "the last 0 steps home" in result.output  # the rule flew it home within the budget
    items = json.loads((tmp_path / "bad.plan").read_text())["mission"]["items"]
    cells = [GEO_PLAN.cell_of(*it["params"][4:6]) for it in items if it["command"] in (22, 16)]
    assert cells[0] == cells[-1] == (3, 3)
    flown = sum(abs(a[0] - b[0]) + abs(a[1] - b[1]) for a, b in itertools.pairwise(cells))
    assert 0 < flown <= 40 - 5  # --steps 40 less the reserve


def test_a_maps_home_is_where_the_plan_takes_off_and_lands(tmp_path: Path) -> None:
    from aoisearch.errors import MapFormatError

    zoned = _zoned_map()
    homed = AoiMap(zoned.truth, zoned.detector, {"name": "h", "home": [24, 4]}, nofly=zoned.nofly)
    result = _plan(tmp_path, homed, "--start", "3,3")
    assert result.exit_code == 0, result.output
    assert "(and the first 22 from home)" in result.output  # |24-3| + |4-3| round no zone
    doc = json.loads((tmp_path / "bad.plan").read_text())
    items = doc["mission"]["items"]
    cells = [GEO_PLAN.cell_of(*it["params"][4:6]) for it in items if it["command"] in (22, 16)]
    assert cells[0] == cells[-1] == (24, 4) and (3, 3) in cells
    assert doc["mission"]["plannedHomePosition"][:2] == pytest.approx(GEO_PLAN.centre_latlon(24, 4))
    for a, b in itertools.pairwise(cells):
        assert not any(zoned.nofly[cell] for cell in _cells_of_leg(a, b))
    blocked = AoiMap(zoned.truth, zoned.detector, {"name": "b", "home": [7, 5]}, nofly=zoned.nofly)
    result = _plan(tmp_path, blocked, "--start", "3,3")  # a home in a zone
    assert isinstance(result.exception, MapFormatError), result.output
    assert "home [7, 5] is not flyable" in str(result.exception)
