"""Drive a MAVLink vehicle with a :class:`~aoisearch.field.live.LiveMission` through pymavlink.

:func:`fly` connects (``udpin:``, ``udpout:``, ``tcp:``, a serial device: any pymavlink URL), and
refuses to start, with a :class:`~aoisearch.errors.FieldError` naming what is missing, unless

- a vehicle HEARTBEAT arrives within ``heartbeat_timeout_s``;
- a GLOBAL_POSITION_INT arrives within ``position_timeout_s`` (requested at 5 Hz);
- a geofence is in force: the parameter FENCE_ENABLE (ArduPilot) reads 1, or, where the vehicle
  has no such parameter (PX4) and the link speaks MAVLink 2, the fence mission holds items;
- the vehicle is armed and at least ``min_altitude_m`` above home (the pilot, or a take-off
  mission, gets it airborne: :func:`fly` never arms nor takes off);
- the vehicle accepts the guided mode within ``mode_timeout_s``.

It then flies each waypoint with SET_POSITION_TARGET_GLOBAL_INT (relative altitude, position only),
waits until the reported position is within ``arrival_tolerance_m`` of the cell centre, takes a
frame and asks the mission for the next waypoint. It stops early, without fighting the pilot, if
the mode leaves guided; on a lost link or a waypoint not reached in time it commands RTL and raises;
at the end of the budget it commands RTL.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aoisearch.config import check_range
from aoisearch.errors import ConfigError, FieldError
from aoisearch.field.live import LiveMission

FrameSource = Callable[[float, float], NDArray[np.uint8]]
"""Returns the current RGB camera frame; given the vehicle's (lat, lon) for simulated cameras."""

MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
POSITION_ONLY_MASK = 0b0000_1101_1111_1000  # ignore velocity, acceleration, yaw and yaw rate
MAV_MISSION_TYPE_FENCE = 1
MAV_TYPE_GCS = 6
_EARTH_M_PER_DEG = 111_320.0


@dataclass(frozen=True, kw_only=True)
class FlyConfig:
    """Limits and safety checks of :func:`fly`."""

    altitude_m: float = 10.0
    """Flight altitude relative to home, metres (10 m: the paper's 10 m footprint)."""
    heartbeat_timeout_s: float = 10.0
    """Refuse to start when no vehicle HEARTBEAT arrives within this time."""
    position_timeout_s: float = 5.0
    """Refuse to start when no GLOBAL_POSITION_INT arrives within this time."""
    fence_timeout_s: float = 3.0
    """Time to wait for the FENCE_ENABLE parameter (and for the fence item count)."""
    mode_timeout_s: float = 5.0
    """Refuse to start when the vehicle does not report the guided mode within this time."""
    waypoint_timeout_s: float = 60.0
    """RTL and raise when a waypoint is not reached within this time."""
    link_lost_s: float = 3.0
    """RTL and raise when no HEARTBEAT has arrived for this long during the flight."""
    arrival_tolerance_m: float = 0.5
    """A waypoint is reached when the reported position is this close (horizontally)."""
    min_altitude_m: float = 2.0
    """Refuse to start below this altitude above home (take off first)."""
    require_armed: bool = True
    """Refuse to start unless the HEARTBEAT says the vehicle is armed."""
    guided_mode: str = "GUIDED"
    """Name of the mode that follows position targets (pymavlink's mode mapping)."""

    def __post_init__(self) -> None:
        for name in (
            "altitude_m",
            "heartbeat_timeout_s",
            "position_timeout_s",
            "fence_timeout_s",
            "mode_timeout_s",
            "waypoint_timeout_s",
            "link_lost_s",
            "arrival_tolerance_m",
        ):
            check_range("FlyConfig", name, getattr(self, name), 0.0, None, low_open=True)
        check_range("FlyConfig", "min_altitude_m", self.min_altitude_m, 0.0, None)


@dataclass
class FlightReport:
    """What :func:`fly` did."""

    path: list[tuple[int, int]] = field(default_factory=list)
    """Cells flown, the start included."""
    waypoints: list[tuple[float, float]] = field(default_factory=list)
    """(lat, lon) position targets sent, in order."""
    outcome: str = "not started"
    """'done' (budget spent, RTL sent) or 'pilot took over' (mode left guided)."""


class Vehicle:
    """A pymavlink link to one vehicle, with the few requests :func:`fly` needs."""

    def __init__(self, url: str, config: FlyConfig, *, source_system: int = 255) -> None:
        from pymavlink import mavutil

        self.config = config
        self._mavutil = mavutil
        try:
            self.link: Any = mavutil.mavlink_connection(url, source_system=source_system)
        except Exception as exc:  # pymavlink raises bare OSError/ValueError/SerialException
            raise FieldError(f"cannot open the MAVLink connection {url!r}: {exc}") from exc
        self.url = url
        self.target = (0, 0)
        self.last_heartbeat = 0.0
        self.heartbeat: Any = None
        self.position: Any = None

    def close(self) -> None:
        """Close the link."""
        self.link.close()

    # ------------------------------------------------------------------ receiving
    def poll(self, timeout_s: float) -> Any:
        """Receive and record at most one message (None when nothing arrived in time)."""
        msg = self.link.recv_match(blocking=True, timeout=timeout_s)
        if msg is None:
            return None
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.type != MAV_TYPE_GCS:
            if self.heartbeat is None:
                self.target = (msg.get_srcSystem(), msg.get_srcComponent())
            if msg.get_srcSystem() == self.target[0]:
                self.heartbeat, self.last_heartbeat = msg, time.monotonic()
        elif kind == "GLOBAL_POSITION_INT" and msg.get_srcSystem() == self.target[0]:
            self.position = msg
        return msg

    def wait_for(self, predicate: Callable[[Any], bool], timeout_s: float) -> Any:
        """Poll until a message satisfies ``predicate``; None after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            msg = self.poll(min(left, 0.05))
            if msg is not None and predicate(msg):
                return msg
        return None

    @property
    def mode(self) -> str:
        """The vehicle's flight mode name, from its last HEARTBEAT."""
        return str(self._mavutil.mode_string_v10(self.heartbeat)) if self.heartbeat else "UNKNOWN"

    @property
    def armed(self) -> bool:
        """Whether the last HEARTBEAT says armed."""
        flag = self._mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return bool(self.heartbeat is not None and self.heartbeat.base_mode & flag)

    @property
    def latlon_alt(self) -> tuple[float, float, float]:
        """(lat, lon, altitude above home in m) of the last GLOBAL_POSITION_INT."""
        p = self.position
        return p.lat * 1e-7, p.lon * 1e-7, p.relative_alt * 1e-3

    # ------------------------------------------------------------------ pre-flight checks
    def wait_heartbeat(self) -> None:
        """Raises FieldError when no vehicle HEARTBEAT arrives in time."""
        timeout = self.config.heartbeat_timeout_s
        if self.wait_for(lambda m: self.heartbeat is not None, timeout) is None:
            raise FieldError(
                f"no vehicle HEARTBEAT on {self.url!r} within {timeout:g} s; check the URL (udpin:"
                "HOST:PORT listens, udpout:HOST:PORT sends), the cable/radio and the baud rate"
            )

    def wait_position(self) -> None:
        """Request GLOBAL_POSITION_INT at 5 Hz; raises FieldError when none arrives in time."""
        mav = self._mavutil.mavlink
        self.link.mav.command_long_send(
            *self.target, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 200_000, 0, 0, 0, 0, 0,
        )  # fmt: skip
        self.link.mav.request_data_stream_send(*self.target, mav.MAV_DATA_STREAM_POSITION, 5, 1)
        timeout = self.config.position_timeout_s
        if self.wait_for(lambda m: self.position is not None, timeout) is None:
            raise FieldError(
                f"no GLOBAL_POSITION_INT from the vehicle within {timeout:g} s; it needs a "
                "position estimate (GPS fix / EKF origin) before a mission can be flown"
            )

    def check_fence(self) -> str:
        """Return how the geofence was found; raises FieldError when none is in force."""
        timeout = self.config.fence_timeout_s
        self.link.mav.param_request_read_send(*self.target, b"FENCE_ENABLE", -1)

        def is_fence_param(m: Any) -> bool:
            return m.get_type() == "PARAM_VALUE" and _param_id(m) == "FENCE_ENABLE"

        reply = self.wait_for(is_fence_param, timeout)
        if reply is not None:
            if reply.param_value >= 0.5:
                return "FENCE_ENABLE = 1"
            raise FieldError(
                "the vehicle's geofence is disabled (FENCE_ENABLE = 0); upload a fence (e.g. the "
                "polygon of the .plan written by `aoisearch plan`) and set FENCE_ENABLE = 1"
            )
        if not self.link.mavlink20():
            raise FieldError(
                f"no FENCE_ENABLE parameter within {timeout:g} s and the link is MAVLink 1, so the "
                "fence items cannot be counted; refusing to fly without a known geofence"
            )
        self.link.mav.mission_request_list_send(*self.target, MAV_MISSION_TYPE_FENCE)

        def is_fence_count(m: Any) -> bool:
            return m.get_type() == "MISSION_COUNT" and m.mission_type == MAV_MISSION_TYPE_FENCE

        count = self.wait_for(is_fence_count, timeout)
        if count is None or count.count == 0:
            found = "no fence items" if count is not None else "no fence item count"
            raise FieldError(
                f"no geofence: no FENCE_ENABLE parameter and {found} within {timeout:g} s; "
                "upload an inclusion fence around the field before flying"
            )
        return f"{count.count} fence items"

    def set_mode(self, name: str) -> None:
        """Ask for a flight mode and wait for the HEARTBEAT to report it."""
        mapping = self.link.mode_mapping() or {}
        if name not in mapping:
            raise FieldError(
                f"the vehicle has no mode {name!r}; its modes: {', '.join(sorted(mapping))}"
            )
        self.link.set_mode(name)
        timeout = self.config.mode_timeout_s
        if self.wait_for(lambda m: self.mode == name, timeout) is None:
            raise FieldError(f"the vehicle did not enter {name} within {timeout:g} s")

    def goto(self, lat: float, lon: float, altitude_m: float) -> None:
        """Send one SET_POSITION_TARGET_GLOBAL_INT (relative altitude, position only)."""
        self.link.mav.set_position_target_global_int_send(
            0, *self.target, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POSITION_ONLY_MASK,
            round(lat * 1e7), round(lon * 1e7), altitude_m, 0, 0, 0, 0, 0, 0, 0, 0,
        )  # fmt: skip

    def rtl(self) -> None:
        """Command return to launch (best effort: no wait)."""
        self.link.set_mode_rtl()


def _param_id(msg: Any) -> str:
    pid = msg.param_id
    return (pid.decode("ascii", "ignore") if isinstance(pid, bytes) else str(pid)).rstrip("\x00")


def _distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Horizontal distance on a local flat earth (fine for the metres of an arrival test)."""
    dn = (lat2 - lat1) * _EARTH_M_PER_DEG
    de = (lon2 - lon1) * _EARTH_M_PER_DEG * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


def preflight(vehicle: Vehicle) -> str:
    """Every refusal check before the vehicle is taken over; returns the fence description."""
    vehicle.wait_heartbeat()
    vehicle.wait_position()
    fence = vehicle.check_fence()
    if vehicle.config.require_armed and not vehicle.armed:
        raise FieldError("the vehicle is not armed; arm it and take off before `aoisearch fly`")
    altitude = vehicle.latlon_alt[2]
    if altitude < vehicle.config.min_altitude_m:
        raise FieldError(
            f"the vehicle is {altitude:.1f} m above home, below min_altitude_m = "
            f"{vehicle.config.min_altitude_m:g}; take off first"
        )
    return fence


def _fly_to(vehicle: Vehicle, lat: float, lon: float) -> bool:
    """Go to a waypoint; False if the pilot changed mode; FieldError on a lost link or timeout."""
    cfg = vehicle.config
    vehicle.goto(lat, lon, cfg.altitude_m)
    deadline = time.monotonic() + cfg.waypoint_timeout_s
    while True:
        now = time.monotonic()
        if vehicle.mode != cfg.guided_mode:
            return False
        if now - vehicle.last_heartbeat > cfg.link_lost_s:
            raise FieldError(f"link lost: no HEARTBEAT for {cfg.link_lost_s:g} s; RTL commanded")
        if now > deadline:
            raise FieldError(
                f"waypoint ({lat:.7f}, {lon:.7f}) not reached within {cfg.waypoint_timeout_s:g} s;"
                " RTL commanded"
            )
        here = vehicle.latlon_alt
        if _distance_m(here[0], here[1], lat, lon) <= cfg.arrival_tolerance_m:
            return True
        vehicle.poll(0.05)


def _fly_mission(
    vehicle: Vehicle,
    mission: LiveMission,
    frames: FrameSource,
    start: tuple[float, float],
    report: FlightReport,
) -> None:
    target: tuple[float, float] | None = start
    first = True
    while target is not None:
        report.waypoints.append(target)
        if not _fly_to(vehicle, *target):
            report.outcome = "pilot took over"
            return
        lat, lon, _ = vehicle.latlon_alt
        frame = frames(lat, lon)
        target = mission.start(lat, lon, frame) if first else mission.update(lat, lon, frame)
        first = False
    vehicle.rtl()
    report.outcome = "done"


def fly(
    url: str, mission: LiveMission, frames: FrameSource, config: FlyConfig | None = None
) -> FlightReport:
    """Fly ``mission`` on the vehicle at ``url``; see the module notes for the checks.

    Raises:
        ConfigError: the arrival tolerance is not below half a cell.
        FieldError: a pre-flight check failed (nothing was sent but requests), or the flight
            failed (RTL was commanded).
    """
    cfg = config if config is not None else FlyConfig()
    if cfg.arrival_tolerance_m >= mission.geo.cell_m / 2:
        raise ConfigError(
            f"FlyConfig.arrival_tolerance_m = {cfg.arrival_tolerance_m:g} must be below half a "
            f"cell ({mission.geo.cell_m / 2:g} m), or an arrival could be counted in the wrong cell"
        )
    vehicle = Vehicle(url, cfg)
    report = FlightReport()
    try:
        preflight(vehicle)
        start_cell = mission.check_cell(mission.geo.cell_of(*vehicle.latlon_alt[:2]))
        vehicle.set_mode(cfg.guided_mode)
        try:
            _fly_mission(vehicle, mission, frames, mission.geo.centre_latlon(*start_cell), report)
        except BaseException:
            vehicle.rtl()  # never leave the vehicle holding position in guided mode on an error
            raise
        report.path = [(int(r), int(c)) for r, c in mission.path]
        return report
    finally:
        vehicle.close()
