"""Towards the field: camera-frame detections, real imagery as a world, geo-referencing, flight
plans and an on-board mode that flies the simulator's policies on a MAVLink vehicle.

Example:
    >>> from aoisearch.field import CameraDetector, ImageryScene, GeoReference
    >>> scene = ImageryScene.from_file("camp.jpg", cell_px=25, metres_per_px=0.08)
    >>> aoi_map = scene.aoi_map()                      # the World flies it unchanged
    >>> geo = scene.georeference(18.54, -72.34)        # cells <-> WGS84

Importing this package needs OpenCV and pyproj (``pip install aoisearch[field]``); pymavlink and
matplotlib are imported only by :func:`fly` and :func:`plot_mission`.
"""

from aoisearch.field.detector import BLUE_TARP_HSV, CameraDetector
from aoisearch.field.flightplan import (
    FlightPlan,
    merge_path,
    plan_from_path,
    qgc_plan,
    wpl_text,
    write_plan,
)
from aoisearch.field.geo import GeoReference, altitude_for_footprint, footprint_for_altitude
from aoisearch.field.imagery_world import ImageryScene, cell_px_for_footprint
from aoisearch.field.live import LiveMission, PolicyLike, resolve_policy
from aoisearch.field.mavlink import FlightReport, FrameSource, fly
from aoisearch.field.picture import imaged_cells, plot_mission
from aoisearch.field.simulate import SimulatedMission, simulate_mission
from aoisearch.field.vehicle import FlyConfig, Vehicle

__all__ = [
    "BLUE_TARP_HSV",
    "CameraDetector",
    "FlightPlan",
    "FlightReport",
    "FlyConfig",
    "FrameSource",
    "GeoReference",
    "ImageryScene",
    "LiveMission",
    "PolicyLike",
    "SimulatedMission",
    "Vehicle",
    "altitude_for_footprint",
    "cell_px_for_footprint",
    "fly",
    "footprint_for_altitude",
    "imaged_cells",
    "merge_path",
    "plan_from_path",
    "plot_mission",
    "qgc_plan",
    "resolve_policy",
    "simulate_mission",
    "wpl_text",
    "write_plan",
]
