"""Flight plans: a path of cells → waypoints → a QGroundControl ``.plan`` and a ``QGC WPL 110``.

The path (T, 2) of (row, col) cells is reduced to its turning points: hovers (repeated cells) are
dropped and each straight run of moves in one direction becomes one waypoint at its end. The plan
is take-off at the first cell (MAV_CMD_NAV_TAKEOFF, 22), one MAV_CMD_NAV_WAYPOINT (16) per turning
point, and MAV_CMD_NAV_RETURN_TO_LAUNCH (20), all at one altitude relative to home
(MAV_FRAME_GLOBAL_RELATIVE_ALT, 3). The ``.plan`` also carries an inclusion geofence around the
map (its outline grown by a margin), which ``aoisearch fly`` expects the vehicle to enforce.

Both files are written atomically (a temporary file beside the target, then ``os.replace``).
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
from aoisearch.field.geo import GeoReference
from aoisearch.fileio import atomic_write_text
from aoisearch.types import IntArray

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2
QGC_ALTITUDE_RELATIVE = 1  # QGroundControl's AltitudeMode "relative to launch"


def merge_path(path: ArrayLike) -> IntArray:
    """The turning points of a path of cells: first cell, the end of each straight run, last cell.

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
        out.append((MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0.0] * 7))
        return [(cmd, frame, [float(p) for p in params]) for cmd, frame, params in out]


def plan_from_path(
    path: ArrayLike,
    geo: GeoReference,
    altitude_m: float,
    *,
    map_shape: tuple[int, int] | None = None,
    fence_margin_m: float = 5.0,
    **kwargs: Any,
) -> FlightPlan:
    """Geo-reference a path of cells into a :class:`FlightPlan`.

    Args:
        path: (T, 2) (row, col) cells of the mission.
        geo: where the map lies.
        altitude_m: flight altitude relative to home.
        map_shape: (H, W) of the map; when given, the plan carries its outline, grown by
            ``fence_margin_m``, as an inclusion geofence.
        fence_margin_m: margin of the geofence around the map, metres.
        **kwargs: other :class:`FlightPlan` fields (speeds, firmware and vehicle types).
    """
    turns = merge_path(path)
    lat, lon = geo.cell_to_latlon(turns[:, 0], turns[:, 1])
    points = [(float(a), float(b)) for a, b in zip(lat, lon, strict=True)]
    fence = geo.outline(map_shape, fence_margin_m) if map_shape is not None else []
    return FlightPlan(
        home=points[0], waypoints=points[1:], altitude_m=altitude_m, fence=fence, **kwargs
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
