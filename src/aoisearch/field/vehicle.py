"""The MAVLink link to one vehicle (pymavlink) and the limits of a flight: :class:`FlyConfig`.

:class:`Vehicle` wraps a ``mavutil`` connection with the few requests :func:`aoisearch.field.fly`
needs: wait for the vehicle's HEARTBEAT, request GLOBAL_POSITION_INT, read FENCE_ENABLE or count
the fence items, change mode and confirm it from the HEARTBEAT, send position targets, RTL. It
sends its own HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER) once a second so the autopilot sees the
companion computer alive. pymavlink is imported when a :class:`Vehicle` is made.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from aoisearch.config import check_range
from aoisearch.errors import FieldError

MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
POSITION_ONLY_MASK = 0b0000_1101_1111_1000  # ignore velocity, acceleration, yaw and yaw rate
MAV_MISSION_TYPE_FENCE = 1
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
_OWN_HEARTBEAT_S = 1.0


@dataclass(frozen=True, kw_only=True)
class FlyConfig:
    """Limits and safety checks of :func:`aoisearch.field.fly`."""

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


class Vehicle:
    """A pymavlink link to one vehicle, with the few requests :func:`~aoisearch.field.fly` needs."""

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
        self._own_heartbeat = 0.0

    def close(self) -> None:
        """Close the link."""
        self.link.close()

    # ------------------------------------------------------------------ receiving
    def poll(self, timeout_s: float) -> Any:
        """Receive and record at most one message (None when nothing arrived in time)."""
        now = time.monotonic()
        if self.heartbeat is not None and now - self._own_heartbeat > _OWN_HEARTBEAT_S:
            self._own_heartbeat = now
            self.link.mav.heartbeat_send(
                MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, 0
            )
        if timeout_s > 0:
            msg = self.link.recv_match(blocking=True, timeout=timeout_s)
        else:
            msg = self.link.recv_match(blocking=False)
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

    def drain(self, limit: int = 10_000) -> None:
        """Record every message already received (so stale state is never judged)."""
        for _ in range(limit):
            if self.poll(0.0) is None:
                return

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
