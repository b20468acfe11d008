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
at the end of the mission (the budget spent, or the drone landed home by the return-to-home rule of
``WorldConfig.return_home``) it commands RTL.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from aoisearch.errors import ConfigError, FieldError
from aoisearch.field.live import LiveMission
from aoisearch.field.vehicle import FlyConfig, Vehicle

FrameSource = Callable[[float, float], NDArray[np.uint8]]
"""Returns the current RGB camera frame; given the vehicle's (lat, lon) for simulated cameras."""

_EARTH_M_PER_DEG = 111_320.0


@dataclass
class FlightReport:
    """What :func:`fly` did."""

    path: list[tuple[int, int]] = field(default_factory=list)
    """Cells flown, the start included."""
    waypoints: list[tuple[float, float]] = field(default_factory=list)
    """(lat, lon) position targets sent, in order."""
    outcome: str = "not started"
    """'done' (budget spent, RTL sent) or 'pilot took over' (mode left guided)."""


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
        vehicle.drain()  # the mission may have computed for a while: catch up first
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
