"""Flight plans: a path of cells → waypoints → a QGroundControl ``.plan`` and a ``QGC WPL 110``.

The path (T, 2) of (row, col) cells is reduced to its turning points: hovers (repeated cells) are
dropped and each straight run of moves in one direction becomes one waypoint at its end. The plan
is take-off at the first cell (MAV_CMD_NAV_TAKEOFF, 22), one MAV_CMD_NAV_WAYPOINT (16) per turning
point, and at the end MAV_CMD_NAV_RETURN_TO_LAUNCH (20) or MAV_CMD_NAV_LAND (21) at home, all at
one altitude relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT, 3).

The ``.plan`` also carries a geofence as QGroundControl writes it (``geoFence``: version 2,
``circles``, ``polygons`` of ``{"inclusion", "polygon": [[lat, lon], ...], "version": 1}``): an
inclusion polygon around the map (its outline grown by a margin), which ``aoisearch fly`` expects
the vehicle to enforce, and one exclusion polygon per piece of each no-fly zone
(:mod:`aoisearch.field.geofence`). A plan over a map with zones must fly only flyable cells, one
cell move at a time, and end at home, so no leg (nor the return to launch) crosses a zone: checked
in :func:`plan_from_path`.

Both files are written atomically (a temporary file beside the target, then ``os.replace``) and
are readable by others (:mod:`aoisearch.fileio`: 0644 under the usual umask), as a ground
station on another account needs.

Autopilots hold a bounded number of mission items: :data:`MISSION_ITEMS_LIMIT` (700) is the
figure issue 15 gives for ArduPilot boards without SD storage, which keep the mission in a 16 KB
FRAM/EEPROM (ArduPilot stores each command in 15 bytes); boards with an SD card (most current
Pixhawks, ArduPilot or PX4) hold thousands. :func:`waypoint_warning` says when a plan exceeds it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.config import check_range
from aoisearch.errors import FieldError
from aoisearch.field.geo import Placement
from aoisearch.fileio import atomic_write_text
from aoisearch.types import BoolArray, IntArray

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2
QGC_ALTITUDE_RELATIVE = 1  # QGroundControl's AltitudeMode "relative to launch"
#: Mission items an ArduPilot board without SD storage holds (issue 15's figure; see the notes).
MISSION_ITEMS_LIMIT = 700
#: How a plan ends: the last mission command at home.
PLAN_ENDS = {"rtl": MAV_CMD_NAV_RETURN_TO_LAUNCH, "land": MAV_CMD_NAV_LAND}


def merge_path(path: ArrayLike) -> IntArray:
    """The turning points of a path of cells: first cell, the end of each straight run, last cell.

    Waypoints collinear with their neighbours (inside one straight run, hovers included) are
    merged away, so a lawnmower pass is two waypoints whatever its length.

    Args:
        path: (T, 2) (row, col) cells, consecutive cells equal (hover) or 4-neighbours.

    Returns:
        (K, 2) int64 cells, K >= 1; consecutive rows differ.

    Raises:
        FieldError: the path is empty or not (T, 2) integers.
    """
    cells = np.asarray(path)
    if cells.ndim != 2 or cells.shape[1] != 2 or len(cells) == 0 or cells.dtype.kind not in "iu":
        raise FieldError(f"a path must be a non-empty (T, 2) integer array, got {cells.shape}")
    cells = cells.astype(np.int64)
    keep = np.ones(len(cells), dtype=bool)
    keep[1:] = np.any(cells[1:] != cells[:-1], axis=1)
    cells = cells[keep]  # hovers dropped
    if len(cells) <= 2:
        return cells
    steps = np.diff(cells, axis=0)
    turn = np.any(steps[1:] != steps[:-1], axis=1)  # the direction changes after cell i+1
    keep = np.concatenate(([True], turn, [True]))
    return cells[keep]


@dataclass(frozen=True, kw_only=True)
class FlightPlan:
    """A geo-referenced mission: home, take-off, waypoints (lat, lon), return to launch."""

    home: tuple[float, float]
    """(lat, lon) of the launch point (the path's first cell)."""
    waypoints: list[tuple[float, float]]
    """(lat, lon) of each turning point after the launch cell."""
    altitude_m: float
    """Flight altitude relative to home, metres."""
    fence: list[tuple[float, float]] = field(default_factory=list)
    """(lat, lon) vertices of the inclusion geofence; empty for none."""
    exclusions: list[list[tuple[float, float]]] = field(default_factory=list)
    """(lat, lon) vertices of each exclusion geofence polygon (the no-fly zones)."""
    end: str = "rtl"
    """The last command: 'rtl' (return to launch) or 'land' (land at home)."""
    cruise_speed_m_s: float = 5.0
    """Cruise speed written in the .plan (m/s)."""
    hover_speed_m_s: float = 3.0
    """Multicopter speed written in the .plan (m/s)."""
    firmware_type: int = MAV_AUTOPILOT_ARDUPILOTMEGA
    """MAV_AUTOPILOT of the vehicle (3 ArduPilot, 12 PX4)."""
    vehicle_type: int = MAV_TYPE_QUADROTOR
    """MAV_TYPE of the vehicle (2 quadrotor)."""

    def __post_init__(self) -> None:
        check_range("FlightPlan", "altitude_m", self.altitude_m, 0.0, 500.0, low_open=True)
        check_range("FlightPlan", "cruise_speed_m_s", self.cruise_speed_m_s, 0.0, 100.0)
        check_range("FlightPlan", "hover_speed_m_s", self.hover_speed_m_s, 0.0, 100.0)
        if self.end not in PLAN_ENDS:
            raise FieldError(f"FlightPlan.end must be one of {sorted(PLAN_ENDS)}, got {self.end!r}")
        for k, polygon in enumerate(self.exclusions):
            if len(polygon) < 3:
                raise FieldError(f"exclusion polygon {k} has {len(polygon)} vertices; at least 3")

    def items(self) -> list[tuple[int, int, list[float]]]:
        """(command, frame, [param1..4, lat, lon, alt]) of every mission item, in order."""
        nan, alt = math.nan, float(self.altitude_m)
        lat0, lon0 = self.home
        out = [
            (MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0, 0, 0, nan, lat0, lon0, alt])
        ]
        for lat, lon in self.waypoints:
            out.append(
                (MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0, 0, 0, nan, lat, lon, alt])
            )
        if self.end == "rtl":
            out.append((MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0.0] * 7))
        else:  # land at home: abort altitude 0, normal landing, yaw unchanged
            out.append(
                (MAV_CMD_NAV_LAND, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0, 0, 0, nan, lat0, lon0, 0])
            )
        return [(cmd, frame, [float(p) for p in params]) for cmd, frame, params in out]

    def length_m(self) -> float:
        """Horizontal length of the flight (home, the waypoints, back home), geodesic metres."""
        from pyproj import Geod

        points = [self.home, *self.waypoints, self.home]
        lats = [p[0] for p in points]
        lons = [p[1] for p in points]
        return float(Geod(ellps="WGS84").line_length(lons, lats))

    def flight_time_s(self, speed_m_s: float | None = None) -> float:
        """Seconds to fly :meth:`length_m` at ``speed_m_s`` (default the cruise speed), plus the
        climb to and descent from the altitude at the same speed; no acceleration or turns."""
        speed = self.cruise_speed_m_s if speed_m_s is None else speed_m_s
        check_range("flight_time_s", "speed_m_s", speed, 0.0, 100.0, low_open=True)
        return (self.length_m() + 2.0 * self.altitude_m) / speed


def waypoint_warning(plan: FlightPlan, limit: int = MISSION_ITEMS_LIMIT) -> str | None:
    """A warning when the plan has more mission items than ``limit`` (None when it fits)."""
    num_items = len(plan.items())
    if num_items <= limit:
        return None
    return (
        f"the plan has {num_items} mission items, more than the {limit} an ArduPilot board "
        f"without SD storage holds (16 KB FRAM/EEPROM; figure from issue 15); load it on a "
        f"board with an SD card, or shorten the mission (--steps)"
    )


def plan_from_path(
    path: ArrayLike,
    geo: Placement,
    altitude_m: float,
    *,
    map_shape: tuple[int, int] | None = None,
    fence_margin_m: float = 5.0,
    nofly: BoolArray | None = None,
    end: str = "rtl",
    **kwargs: Any,
) -> FlightPlan:
    """Geo-reference a path of cells into a :class:`FlightPlan`.

    Args:
        path: (T, 2) (row, col) cells of the mission; home is its first cell.
        geo: where the map lies.
        altitude_m: flight altitude relative to home.
        map_shape: (H, W) of the map; when given, the plan carries its outline, grown by
            ``fence_margin_m``, as an inclusion geofence.
        fence_margin_m: margin of the geofence around the map, metres.
        nofly: (H, W) no-fly cells of the map; when any, the plan carries them as exclusion
            polygons and the path is checked: one cell move (or hover) at a time, never on a
            no-fly cell, and back at home at the end (so the return to launch is no leg at all).
        end: 'rtl' (return to launch) or 'land' (land at home).
        **kwargs: other :class:`FlightPlan` fields (speeds, firmware and vehicle types).

    Raises:
        FieldError: the path crosses a no-fly zone (the message names the cell and the zone),
            jumps, or does not end at home on a map with zones.
    """
    cells = merge_path(path)  # validates the path
    exclusions: list[list[tuple[float, float]]] = []
    if nofly is not None and np.asarray(nofly).any():
        check_path_clear(path, nofly)
        from aoisearch.field.geofence import fence_polygons, zone_polygons

        exclusions = fence_polygons(zone_polygons(np.asarray(nofly)), geo)
    lat, lon = geo.cell_to_latlon(cells[:, 0], cells[:, 1])
    points = [(float(a), float(b)) for a, b in zip(lat, lon, strict=True)]
    fence = geo.outline(map_shape, fence_margin_m) if map_shape is not None else []
    return FlightPlan(
        home=points[0],
        waypoints=points[1:],
        altitude_m=altitude_m,
        fence=fence,
        exclusions=exclusions,
        end=end,
        **kwargs,
    )


def check_path_clear(path: ArrayLike, nofly: BoolArray) -> None:
    """Refuse a path that a plan with exclusion fences could not fly safely.

    Every leg of a plan is a straight run of the path's cells (:func:`merge_path`), so the path
    is safe when it moves one cell at a time (or hovers), never stands on a no-fly cell, and ends
    at its first cell (home: the return to launch is then no leg at all).

    Raises:
        FieldError: naming the first offending move or cell (and its zone).
    """
    cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    mask = np.asarray(nofly, dtype=np.bool_)
    jumps = np.flatnonzero(np.abs(np.diff(cells, axis=0)).sum(axis=1) > 1)
    if jumps.size:
        k = int(jumps[0])
        raise FieldError(
            f"the path jumps from cell {tuple(cells[k].tolist())} to "
            f"{tuple(cells[k + 1].tolist())} (step {k + 1}); a plan over a map with no-fly zones "
            "needs one cell move at a time, so no straight leg can cut a zone"
        )
    height, width = mask.shape
    inside = (
        (cells[:, 0] >= 0) & (cells[:, 0] < height) & (cells[:, 1] >= 0) & (cells[:, 1] < width)
    )
    if not inside.all():
        raise FieldError(
            f"the path leaves the {height} x {width} map at cell "
            f"{tuple(cells[np.argmin(inside)].tolist())}"
        )
    blocked = np.flatnonzero(mask[cells[:, 0], cells[:, 1]])
    if blocked.size:
        from aoisearch.field.geofence import describe_zone

        cell = (int(cells[blocked[0], 0]), int(cells[blocked[0], 1]))
        raise FieldError(
            f"the path enters cell {cell} (step {int(blocked[0])}) in "
            f"{describe_zone(mask, cell)}; plans must route around no-fly zones"
        )
    if np.any(cells[-1] != cells[0]):
        raise FieldError(
            f"the path ends at cell {tuple(cells[-1].tolist())}, not at home "
            f"{tuple(cells[0].tolist())}: on a map with no-fly zones the return to launch would "
            "fly straight home across them; end the path at home (`aoisearch plan` appends the "
            "shortest flyable path home)"
        )


def _json_number(value: float) -> float | None:
    return None if math.isnan(value) else value


def qgc_plan(plan: FlightPlan) -> dict[str, Any]:
    """The QGroundControl ``.plan`` document (fileType Plan, version 1, mission version 2)."""
    items = []
    for seq, (command, frame, params) in enumerate(plan.items(), start=1):
        item: dict[str, Any] = {
            "autoContinue": True,
            "command": command,
            "doJumpId": seq,
            "frame": frame,
            "params": [_json_number(p) for p in params],
            "type": "SimpleItem",
        }
        if command != MAV_CMD_NAV_RETURN_TO_LAUNCH:
            item.update({"AMSLAltAboveTerrain": None, "Altitude": params[6], "AltitudeMode": 1})
        items.append(item)
    polygons = []
    if plan.fence:
        polygons.append(
            {"inclusion": True, "polygon": [[a, b] for a, b in plan.fence], "version": 1}
        )
    for polygon in plan.exclusions:
        polygons.append({"inclusion": False, "polygon": [[a, b] for a, b in polygon], "version": 1})
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": plan.cruise_speed_m_s,
            "hoverSpeed": plan.hover_speed_m_s,
            "firmwareType": plan.firmware_type,
            "vehicleType": plan.vehicle_type,
            "globalPlanAltitudeMode": QGC_ALTITUDE_RELATIVE,
            "plannedHomePosition": [plan.home[0], plan.home[1], 0],
            "items": items,
            "version": 2,
        },
        "geoFence": {"circles": [], "polygons": polygons, "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def wpl_text(plan: FlightPlan) -> str:
    """The plan as a MAVLink ``QGC WPL 110`` file: item 0 is home, then the mission items."""
    lines = ["QGC WPL 110"]
    home = [0.0, 0.0, 0.0, 0.0, plan.home[0], plan.home[1], 0.0]
    rows = [(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, home), *plan.items()]
    for seq, (command, frame, params) in enumerate(rows):
        p = [0.0 if math.isnan(v) else v for v in params]
        current = 1 if seq == 0 else 0
        lines.append(
            f"{seq}\t{current}\t{frame}\t{command}\t"
            + "\t".join(f"{v:.8f}" for v in p[:4])
            + f"\t{p[4]:.8f}\t{p[5]:.8f}\t{p[6]:.6f}\t1"
        )
    return "\n".join(lines) + "\n"


def write_plan(path: str | Path, plan: FlightPlan, *, waypoints: bool = True) -> list[Path]:
    """Write the ``.plan`` (and, by default, the ``.waypoints`` WPL file beside it).

    Returns:
        The paths written.

    Raises:
        FieldError: ``path`` does not end in ``.plan``.
    """
    path = Path(path)
    if path.suffix != ".plan":
        raise FieldError(f"a QGroundControl plan file must end in .plan, got {str(path)!r}")
    written = [atomic_write_text(path, json.dumps(qgc_plan(plan), indent=2) + "\n")]
    if waypoints:
        written.append(atomic_write_text(path.with_suffix(".waypoints"), wpl_text(plan)))
    return written
