"""Flight plans: merged waypoints, a QGroundControl .plan, and a WPL that pymavlink reads back."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavwp

from aoisearch.errors import FieldError
from aoisearch.field import GeoReference, merge_path, plan_from_path, write_plan

PATH = [(2, 2), (2, 3), (2, 4), (2, 4), (3, 4), (4, 4), (4, 3), (4, 3), (4, 2), (5, 2)]


@pytest.fixture
def plan_geo() -> GeoReference:
    return GeoReference(origin_lat=18.54, origin_lon=-72.34, cell_m=2.0, heading_deg=12.0)


def test_straight_runs_and_hovers_are_merged() -> None:
    np.testing.assert_array_equal(merge_path(PATH), [(2, 2), (2, 4), (4, 4), (4, 2), (5, 2)])
    np.testing.assert_array_equal(merge_path([(3, 3)] * 4), [(3, 3)])
    np.testing.assert_array_equal(merge_path([(3, 3), (3, 4), (3, 3)]), [(3, 3), (3, 4), (3, 3)])
    with pytest.raises(FieldError, match=r"\(T, 2\)"):
        merge_path(np.zeros((0, 2), dtype=int))
    with pytest.raises(FieldError):
        merge_path([[1.5, 2.0]])


def test_qgc_plan_has_the_fields_qgroundcontrol_requires(tmp_path: Path, plan_geo) -> None:
    flight = plan_from_path(PATH, plan_geo, 10.0, map_shape=(25, 33), fence_margin_m=4.0)
    written = write_plan(tmp_path / "mission.plan", flight)
    assert [p.name for p in written] == ["mission.plan", "mission.waypoints"]
    doc = json.loads((tmp_path / "mission.plan").read_text())
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["groundStation"] == "QGroundControl"
    mission = doc["mission"]
    for key in ("cruiseSpeed", "hoverSpeed", "firmwareType", "vehicleType", "version"):
        assert isinstance(mission[key], int | float), key
    home = plan_geo.centre_latlon(2, 2)
    assert mission["plannedHomePosition"] == pytest.approx([*home, 0])
    items = mission["items"]
    assert [i["command"] for i in items] == [22, 16, 16, 16, 16, 20]
    assert [i["doJumpId"] for i in items] == list(range(1, 7))
    for item in items:
        assert item["type"] == "SimpleItem" and item["frame"] == 3
        assert item["autoContinue"] is True and len(item["params"]) == 7
    for item, cell in zip(items[1:5], [(2, 4), (4, 4), (4, 2), (5, 2)], strict=True):
        assert item["params"][4:6] == pytest.approx(plan_geo.centre_latlon(*cell), abs=1e-12)
        assert item["params"][6] == 10.0 and item["Altitude"] == 10.0
    assert items[0]["params"][4:7] == pytest.approx([*home, 10.0])
    assert items[0]["params"][3] is None  # NaN yaw is written as JSON null, as QGC does
    fence = doc["geoFence"]["polygons"]
    assert len(fence) == 1 and fence[0]["inclusion"] is True and len(fence[0]["polygon"]) == 4
    assert doc["rallyPoints"] == {"points": [], "version": 2}


def test_wpl_loads_with_pymavlinks_loader(tmp_path: Path, plan_geo) -> None:
    flight = plan_from_path(PATH, plan_geo, 12.5)
    write_plan(tmp_path / "m.plan", flight)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(tmp_path / "m.waypoints")) == 1 + 6  # home + items
    home = loader.wp(0)
    assert (home.seq, home.current, home.command) == (0, 1, 16)
    assert (home.x, home.y) == pytest.approx(flight.home, abs=1e-8)
    for seq, (command, frame, params) in enumerate(flight.items(), start=1):
        w = loader.wp(seq)
        assert (w.seq, w.command, w.frame, w.autocontinue) == (seq, command, frame, 1)
        want = [0.0 if math.isnan(p) else p for p in params]
        got = [w.param1, w.param2, w.param3, w.param4, w.x, w.y, w.z]
        assert got == pytest.approx(want, abs=1e-8)


def test_writes_are_atomic_and_checked(tmp_path: Path, plan_geo) -> None:
    target = tmp_path / "sub" / "m.plan"
    write_plan(target, plan_from_path(PATH, plan_geo, 10.0))
    first = target.read_text()
    write_plan(target, plan_from_path(PATH[:3], plan_geo, 10.0))  # replaces in place
    assert target.read_text() != first and json.loads(target.read_text())
    assert sorted(p.name for p in target.parent.iterdir()) == ["m.plan", "m.waypoints"]
    with pytest.raises(FieldError, match=r"\.plan"):
        write_plan(tmp_path / "m.json", plan_from_path(PATH, plan_geo, 10.0))
