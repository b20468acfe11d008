"""The MAVLink driver on loopback UDP against the fake vehicle of ``fake_vehicle.py``.

Every wait is bounded (timeouts of at most a few seconds), so a broken driver fails, never hangs.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from pymavlink import mavutil
from tests.field.fake_vehicle import GUIDED, LOITER, RTL, FakeVehicle, free_udp_port

from aoisearch.errors import ConfigError, FieldError
from aoisearch.field import FlyConfig, GeoReference, ImageryScene, LiveMission, fly
from aoisearch.field.simulate import simulate_mission
from aoisearch.sim import WorldConfig

FAST = FlyConfig(
    heartbeat_timeout_s=1.0,
    position_timeout_s=0.6,
    fence_timeout_s=0.4,
    mode_timeout_s=1.0,
    waypoint_timeout_s=1.0,
    link_lost_s=0.5,
    arrival_tolerance_m=0.3,
)
START = (3, 4)
STEPS = 25


@pytest.fixture
def field_geo(synthetic_scene: ImageryScene) -> GeoReference:
    return synthetic_scene.georeference(18.54, -72.34, heading_deg=25.0)


def make_mission(scene: ImageryScene, geo: GeoReference) -> LiveMission:
    return LiveMission(scene.shape, geo, "lawnmower", WorldConfig(budget_steps=STEPS))


def camera(scene: ImageryScene, geo: GeoReference):
    return lambda lat, lon: scene.frame_at(*geo.cell_of(lat, lon))


def vehicle_at(geo: GeoReference, port: int, **kwargs) -> FakeVehicle:
    lat, lon = geo.cell_to_latlon(START[0] + 0.2, START[1] - 0.3)  # near, not on, the centre
    return FakeVehicle(port, float(lat), float(lon), **kwargs)


def fly_over(scene: ImageryScene, geo: GeoReference, port: int, config: FlyConfig = FAST):
    """The driver on loopback: it listens (udpin) where the fake vehicle sends (udpout)."""
    return fly(f"udpin:127.0.0.1:{port}", make_mission(scene, geo), camera(scene, geo), config)


def run(scene, geo, port, **kwargs):
    with vehicle_at(geo, port, **kwargs) as vehicle:
        report = fly_over(scene, geo, port)
    return report, vehicle


def test_flies_the_simulators_path(synthetic_scene, field_geo) -> None:
    report, vehicle = run(synthetic_scene, field_geo, free_udp_port())
    expected = simulate_mission(
        [synthetic_scene.aoi_map()], "lawnmower", WorldConfig(budget_steps=STEPS), start=START
    ).path
    assert report.outcome == "done"
    np.testing.assert_array_equal(report.path, expected)
    assert vehicle.errors == []
    assert vehicle.modes == [GUIDED, RTL]  # guided to fly, RTL at the end of the budget
    assert len(vehicle.targets) == len(report.waypoints) == STEPS + 1  # the start cell first
    sent = np.array([t[:2] for t in vehicle.targets])
    np.testing.assert_allclose(sent, np.array(report.waypoints), atol=2e-7)  # 1e-7 deg ints
    cells = np.array([field_geo.cell_of(*w) for w in report.waypoints])
    np.testing.assert_array_equal(cells, expected)
    assert all(t[2] == FAST.altitude_m for t in vehicle.targets)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"send_heartbeat": False}, "no vehicle HEARTBEAT"),
        ({"send_position": False}, "no GLOBAL_POSITION_INT"),
        ({"fence_enable": 0.0}, "FENCE_ENABLE = 0"),
        ({"fence_enable": None, "fence_count": 0}, "no fence items"),
        ({"fence_enable": None}, "no fence item count"),
        ({"armed": False}, "not armed"),
        ({"relative_alt_m": 0.5}, "take off first"),
    ],
)
def test_refuses_to_start(synthetic_scene, field_geo, kwargs, match) -> None:
    with pytest.raises(FieldError, match=match):
        run(synthetic_scene, field_geo, free_udp_port(), **kwargs)


def test_refusals_send_no_targets(synthetic_scene, field_geo) -> None:
    port = free_udp_port()
    with vehicle_at(field_geo, port, fence_enable=0.0) as vehicle, pytest.raises(FieldError):
        fly_over(synthetic_scene, field_geo, port)
    assert vehicle.targets == [] and vehicle.modes == []


def test_a_fence_counted_over_the_mission_protocol_is_enough(synthetic_scene, field_geo) -> None:
    report, _ = run(synthetic_scene, field_geo, free_udp_port(), fence_enable=None, fence_count=5)
    assert report.outcome == "done"


def test_the_pilot_can_take_over(synthetic_scene, field_geo) -> None:
    report, vehicle = run(synthetic_scene, field_geo, free_udp_port(), takeover_after=6)
    assert report.outcome == "pilot took over"
    assert vehicle.modes == [GUIDED, LOITER]  # no RTL: the driver does not fight the pilot
    assert len(report.path) == 5 and vehicle.errors == []


def rtl_received(vehicle: FakeVehicle, within_s: float = 1.0) -> bool:
    """Whether the fake got a NAV_RETURN_TO_LAUNCH command (it handles packets asynchronously)."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        if mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH in vehicle.commands:
            return True
        time.sleep(0.01)
    return False


@pytest.mark.parametrize(
    ("kwargs", "match"), [({"move": False}, "not reached"), ({"silent_after": 4}, "link lost")]
)
def test_a_failed_flight_commands_rtl(synthetic_scene, field_geo, kwargs, match) -> None:
    port = free_udp_port()
    with vehicle_at(field_geo, port, **kwargs) as vehicle:
        with pytest.raises(FieldError, match=match):
            fly_over(synthetic_scene, field_geo, port)
        assert rtl_received(vehicle)


def test_the_arrival_tolerance_must_fit_in_a_cell(synthetic_scene, field_geo) -> None:
    config = FlyConfig(arrival_tolerance_m=1.5)  # cells are 3 m
    with pytest.raises(ConfigError, match="half a cell"):
        fly(
            "udpin:127.0.0.1:1", make_mission(synthetic_scene, field_geo), lambda a, b: None, config
        )
