"""A fake ArduCopter on a loopback UDP port, speaking MAVLink 2 through pymavlink's own codec.

It is deliberately small. It sends HEARTBEAT (quadrotor, ArduPilot, armed or not, its custom mode)
and GLOBAL_POSITION_INT at 20 Hz; answers PARAM_REQUEST_READ for FENCE_ENABLE, MISSION_REQUEST_LIST
for the fence mission type, COMMAND_LONG DO_SET_MODE / NAV_RETURN_TO_LAUNCH / SET_MESSAGE_INTERVAL
(with COMMAND_ACK) and SET_MODE; and in GUIDED mode it *teleports* to each
SET_POSITION_TARGET_GLOBAL_INT it accepts, reporting the new position at once.

It checks (into ``errors``): that commands and targets are addressed to it (system 1, component
1), that position targets use MAV_FRAME_GLOBAL_RELATIVE_ALT_INT with a position-only type mask,
and that no target arrives outside GUIDED mode. It does not model flight dynamics, timing, fence
enforcement, arming, mission upload, GPS quality, packet loss or MAVLink signing.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav2

GUIDED, LOITER, RTL = 4, 5, 6
POSITION_ONLY_MASK = 0b0000_1101_1111_1000


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class _Sender:
    def __init__(self, sock: socket.socket, dest: tuple[str, int]) -> None:
        self.sock, self.dest = sock, dest

    def write(self, buf: bytes) -> None:
        with contextlib.suppress(OSError):  # nobody listening yet
            self.sock.sendto(buf, self.dest)


@dataclass
class FakeVehicle:
    """Scripted behaviour of the fake; start() runs it on a daemon thread until stop()."""

    port: int
    lat: float
    lon: float
    relative_alt_m: float = 10.0
    armed: bool = True
    mode: int = LOITER
    send_heartbeat: bool = True
    send_position: bool = True
    fence_enable: float | None = 1.0
    fence_count: int | None = None
    move: bool = True
    takeover_after: int | None = None
    silent_after: int | None = None
    targets: list[tuple[float, float, float]] = field(default_factory=list)
    modes: list[int] = field(default_factory=list)
    commands: list[int] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.01)
        self._mav = mav2.MAVLink(_Sender(self._sock, ("127.0.0.1", self.port)), 1, 1)
        self._parser = mav2.MAVLink(None)
        self._parser.robust_parsing = True
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._t0 = time.monotonic()

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> FakeVehicle:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def __enter__(self) -> FakeVehicle:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        next_tick = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_tick:
                next_tick = now + 0.05
                self._tick()
            try:
                data = self._sock.recv(4096)
            except (TimeoutError, OSError):
                continue
            for msg in self._parser.parse_buffer(data) or []:
                self._handle(msg)

    @property
    def silent(self) -> bool:
        """The radio link is lost: the vehicle still hears, but nothing it sends arrives."""
        return self.silent_after is not None and len(self.targets) >= self.silent_after

    def _tick(self) -> None:
        if self.silent:
            return
        if self.send_heartbeat:
            base = mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            if self.armed:
                base |= mav2.MAV_MODE_FLAG_SAFETY_ARMED
            self._mav.heartbeat_send(
                mav2.MAV_TYPE_QUADROTOR,
                mav2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                base,
                self.mode,
                mav2.MAV_STATE_ACTIVE,
            )
        self._send_position()

    def _send_position(self) -> None:
        if self.send_position and not self.silent:
            self._mav.global_position_int_send(
                int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF,
                round(self.lat * 1e7),
                round(self.lon * 1e7),
                int((100.0 + self.relative_alt_m) * 1000),
                int(self.relative_alt_m * 1000),
                0,
                0,
                0,
                0,
            )

    def _addressed(self, msg: Any) -> bool:
        ok = msg.target_system == 1 and msg.target_component in (0, 1)
        if not ok:
            self.errors.append(f"{msg.get_type()} addressed to {msg.target_system}")
        return ok

    def _set_mode(self, mode: int) -> None:
        self.mode = mode
        self.modes.append(mode)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_READ" and self._addressed(msg):
            if msg.param_id == "FENCE_ENABLE" and self.fence_enable is not None:
                self._mav.param_value_send(
                    b"FENCE_ENABLE", self.fence_enable, mav2.MAV_PARAM_TYPE_INT8, 1, 0
                )
        elif kind == "MISSION_REQUEST_LIST" and self._addressed(msg):
            if msg.mission_type == mav2.MAV_MISSION_TYPE_FENCE and self.fence_count is not None:
                self._mav.mission_count_send(
                    msg.get_srcSystem(), msg.get_srcComponent(), self.fence_count, msg.mission_type
                )
        elif kind == "COMMAND_LONG" and self._addressed(msg):
            self.commands.append(msg.command)
            if msg.command == mav2.MAV_CMD_DO_SET_MODE:
                self._set_mode(int(msg.param2))
            elif msg.command == mav2.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                self._set_mode(RTL)
            self._mav.command_ack_send(msg.command, mav2.MAV_RESULT_ACCEPTED)
        elif kind == "SET_MODE" and msg.target_system == 1:
            self._set_mode(int(msg.custom_mode))
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT" and self._addressed(msg):
            self._target(msg)

    def _target(self, msg: Any) -> None:
        if msg.coordinate_frame != mav2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
            self.errors.append(f"position target in frame {msg.coordinate_frame}")
        if msg.type_mask != POSITION_ONLY_MASK:
            self.errors.append(f"position target with type mask {msg.type_mask:#b}")
        if self.mode != GUIDED:
            self.errors.append(f"position target received in mode {self.mode}")
            return
        self.targets.append((msg.lat_int * 1e-7, msg.lon_int * 1e-7, msg.alt))
        if self.takeover_after is not None and len(self.targets) >= self.takeover_after:
            self._set_mode(LOITER)  # the pilot flips the mode switch: the vehicle stays put
            return
        if self.move:
            self.lat, self.lon, self.relative_alt_m = self.targets[-1]
            self._send_position()
