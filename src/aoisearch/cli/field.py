"""``aoisearch plan`` and ``aoisearch fly``: flight plans from simulated missions; on-board flight.

Bad values raise our own errors (``ConfigError``, ``FieldError``, ...); the root ``main()`` prints
them as ``error: ...`` and exits with status 2.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import numpy as np
import typer

from aoisearch.errors import ConfigError

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from aoisearch.field.geo import GeoReference, Placement
    from aoisearch.field.imagery_world import ImageryScene
    from aoisearch.field.mavlink import FrameSource
    from aoisearch.scenario.types import AoiMap
    from aoisearch.sim import WorldConfig

PAPER_FOV_DEG = 53.13010235415598
"""2 atan(1/2): the field of view for which 10 m altitude gives the paper's 10 m footprint."""


def parse_pair(text: str, option: str, kind: type = float) -> tuple[float, float]:
    """Parse ``A,B`` (two numbers) for ``--origin LAT,LON`` or ``--start ROW,COL``."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = (kind(p.strip()) for p in parts)
    except ValueError:
        example = "18.54,-72.34" if kind is float else "2,2"
        raise ConfigError(f"{option} must look like A,B (e.g. {example}); got {text!r}") from None
    return a, b


def _scene(path: Path, cell_px: int, metres_per_px: float | None) -> ImageryScene:
    from aoisearch.field.imagery_world import ImageryScene

    return ImageryScene.from_file(path, cell_px, metres_per_px=metres_per_px)


def _load(
    maps: Path | None, scene: Path | None, cell_px: int, cell_m: float | None, mpp: float | None
) -> tuple[AoiMap, ImageryScene | None, float | None]:
    """The map to fly, the scene it came from (if any) and the cell size in metres (if known)."""
    if (maps is None) == (scene is None):
        raise ConfigError("give exactly one of --maps FILE.npz or --scene IMAGE")
    if scene is None:
        from aoisearch.scenario.io import load_map

        return load_map(maps), None, cell_m  # type: ignore[arg-type]
    if mpp is None and cell_m is not None:
        mpp = cell_m / cell_px
    if mpp is None:
        raise ConfigError("with --scene give --metres-per-px (ground resolution) or --cell-m")
    imagery = _scene(scene, cell_px, mpp)
    return imagery.aoi_map(), imagery, cell_px * mpp


def _placement(
    aoi_map: AoiMap | None, origin: str | None, cell_m: float | None, heading: float
) -> Placement:
    """Where the map lies: ``--origin``/``--cell-m`` when given, else the map's own CRS grid.

    Raises:
        ConfigError: no ``--origin`` and a map that does not know where it lies, or ``--origin``
            without a cell size.
    """
    from aoisearch.scenario.types import map_georef

    georef = None if aoi_map is None else map_georef(aoi_map.meta)
    if origin is None:
        if georef is None:
            raise ConfigError(
                "the map does not know where it lies (no crs/geotransform in its meta: a generated "
                "map, a photo without georeferencing, or an older file): give --origin LAT,LON "
                "(the centre of cell (0, 0)) and --cell-m"
            )
        from aoisearch.field.map_geo import GridGeoReference

        if georef.cell_size_m is None and cell_m is not None:
            georef = dataclasses.replace(georef, cell_size_m=(cell_m, cell_m))
        if heading != 0.0:
            raise ConfigError("--heading applies with --origin; the map's CRS fixes its heading")
        return GridGeoReference(georef)
    if cell_m is None and georef is not None and georef.cell_size_m is not None:
        cell_m = float(np.sqrt(georef.cell_size_m[0] * georef.cell_size_m[1]))
    if cell_m is None:
        raise ConfigError("--cell-m is required with --origin (the side of a cell in metres)")
    return _geo(origin, cell_m, heading)


def _photo_of(aoi_map: AoiMap) -> Path | None:
    """The georeferenced photo a map was imported from, if it is still there."""
    from aoisearch.scenario.types import map_georef

    path = aoi_map.meta.get("path")
    if aoi_map.meta.get("source") not in ("image", "geotiff") or not isinstance(path, str):
        return None
    if map_georef(aoi_map.meta) is None or not Path(path).is_file():
        return None
    return Path(path)


def _geo(origin: str, cell_m: float, heading: float) -> GeoReference:
    from aoisearch.field.geo import GeoReference

    lat, lon = parse_pair(origin, "--origin")
    return GeoReference(origin_lat=lat, origin_lon=lon, cell_m=cell_m, heading_deg=heading)


def _world_config(
    steps: int | None, camera_half_size: int, return_home: bool = False, reserve: int = 0
) -> WorldConfig:
    from aoisearch.sim import WorldConfig

    options = {"camera_half_size": camera_half_size, "return_home": return_home}
    if return_home:
        options["reserve_steps"] = reserve
    if steps is not None:
        options["budget_steps"] = steps
    return WorldConfig(**options)  # type: ignore[arg-type]


def plan(
    out: Annotated[Path, typer.Option("--out", help="The QGroundControl plan to write (.plan).")],
    method: Annotated[str, typer.Option("--method", help="Policy name (aoisearch.policies).")],
    origin: Annotated[
        str | None,
        typer.Option(
            "--origin",
            help="LAT,LON (WGS84) of the centre of cell (0, 0) [default: from the map's CRS].",
        ),
    ] = None,
    maps: Annotated[Path | None, typer.Option("--maps", help="A map file (.npz).")] = None,
    scene: Annotated[
        Path | None, typer.Option("--scene", help="An aerial photo instead of --maps.")
    ] = None,
    cell_m: Annotated[
        float | None,
        typer.Option("--cell-m", help="Side of a cell on the ground, m [default: from the map]."),
    ] = None,
    cell_px: Annotated[int, typer.Option("--cell-px", help="--scene: pixels per cell.")] = 25,
    metres_per_px: Annotated[
        float | None, typer.Option("--metres-per-px", help="--scene: ground resolution.")
    ] = None,
    heading: Annotated[
        float, typer.Option("--heading", help="Bearing of the map's top edge, deg from north.")
    ] = 0.0,
    steps: Annotated[
        int | None,
        typer.Option(
            "--steps",
            help="Mission budget T (actions) [default: the full mission budget, 18,000; the plan "
            "ends where the method hovers for good].",
        ),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Mission seed (start cell).")] = 0,
    start: Annotated[
        str | None, typer.Option("--start", help="ROW,COL start cell instead of the seeded draw.")
    ] = None,
    camera_half_size: Annotated[int, typer.Option("--camera-half-size", help="s.")] = 2,
    altitude: Annotated[
        float | None, typer.Option("--altitude", help="Metres above home [default: from --fov].")
    ] = None,
    fov: Annotated[float, typer.Option("--fov", help="Camera field of view, deg.")] = PAPER_FOV_DEG,
    fence_margin: Annotated[
        float, typer.Option("--fence-margin", help="Geofence margin around the map, m.")
    ] = 5.0,
    firmware: Annotated[str, typer.Option("--firmware", help="ardupilot or px4.")] = "ardupilot",
    speed: Annotated[
        float, typer.Option("--speed", help="Cruise speed (m/s): written in the plan, and timed.")
    ] = 5.0,
    picture: Annotated[
        Path | None, typer.Option("--picture", help="--scene: also draw the path (PNG).")
    ] = None,
    end: Annotated[
        str,
        typer.Option("--end", help="Last command, at home: rtl (return to launch) or land."),
    ] = "rtl",
    return_home: Annotated[
        bool,
        typer.Option(
            "--return-home",
            help="Fly home within --steps (the simulator's return-to-home rule, a battery of "
            "--steps); without it the way home is flown after the --steps of the mission.",
        ),
    ] = False,
    reserve: Annotated[
        int, typer.Option("--reserve", help="--return-home: steps still held on landing.")
    ] = 0,
    drones: Annotated[
        int,
        typer.Option(
            "--drones",
            help="Vehicles sharing the mission: K > 1 writes OUT_vehicle1.plan .. "
            "OUT_vehicleK.plan "
            "(and .waypoints), vehicle ids 1..K.",
        ),
    ] = 1,
    starts: Annotated[
        str | None,
        typer.Option("--starts", help="--drones: ROW,COL;ROW,COL;... one start per vehicle."),
    ] = None,
) -> None:
    """Fly a mission in the simulator and write its flight plan (.plan and .waypoints).

    The plan flies the mission's path, then the shortest flyable path home, and ends with
    return-to-launch (or a landing) at home; its geofence is the map's outline (inclusion) and
    each no-fly zone (exclusion polygons).
    """
    from aoisearch.field.flightplan import (
        MAV_AUTOPILOT_ARDUPILOTMEGA,
        MAV_AUTOPILOT_PX4,
        PLAN_ENDS,
        plan_from_path,
        waypoint_warning,
        write_plan,
    )
    from aoisearch.field.geo import altitude_for_footprint
    from aoisearch.field.simulate import path_home, simulate_mission
    from aoisearch.fileio import check_out_file
    from aoisearch.policies import check_policy_names

    check_out_file(out)
    if picture is not None:
        check_out_file(picture, "--picture")
    check_policy_names((method,))  # before the map: an unknown name is the first thing to say

    firmwares = {"ardupilot": MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": MAV_AUTOPILOT_PX4}
    if firmware not in firmwares:
        raise ConfigError(f"--firmware must be ardupilot or px4, got {firmware!r}")
    if end not in PLAN_ENDS:
        raise ConfigError(f"--end must be one of {', '.join(PLAN_ENDS)}, got {end!r}")
    aoi_map, imagery, cell_size = _load(maps, scene, cell_px, cell_m, metres_per_px)
    if picture is not None and imagery is None and _photo_of(aoi_map) is None:
        raise ConfigError(
            "--picture draws the path over a photo: it needs --scene, or --maps of a map imported "
            "from a georeferenced photo that is still at the path in its meta"
        )
    geo = _placement(aoi_map, origin, cell_size, heading)
    config = _world_config(steps, camera_half_size, return_home, reserve)
    if drones != 1 or starts is not None:
        if start is not None or picture is not None:
            raise ConfigError(
                "--drones flies several vehicles: give their starts with --starts (not --start); "
                "--picture draws one vehicle's path"
            )
        from aoisearch.field.fleet_plans import parse_starts, simulate_fleet, write_fleet_plans
        from aoisearch.sim.fleet import check_drones

        K = check_drones(drones)
        fleet = simulate_fleet([aoi_map], method, config, drones=K, seed=seed,
                               starts=parse_starts(starts, K))  # fmt: skip
        side_m = config.footprint_side * geo.cell_m
        alt = altitude if altitude is not None else round(altitude_for_footprint(side_m, fov), 2)
        plans = write_fleet_plans(
            out, fleet, [aoi_map], config, geo, alt, map_shape=aoi_map.shape,
            fence_margin_m=fence_margin, nofly=aoi_map.nofly, end=end,
            firmware_type=firmwares[firmware], cruise_speed_m_s=speed,
        )  # fmt: skip
        typer.echo(
            f"{method}, {K} vehicles: {fleet.steps} steps each, AoI coverage "
            f"{fleet.aoi_coverage:.3f}, imaged area {fleet.imaged_area:.3f}, overlap "
            f"{fleet.overlap:.3f}; {alt:.1f} m altitude"
        )
        for vehicle, flight, written in plans:
            typer.echo(
                f"  vehicle {vehicle}: {len(flight.waypoints)} waypoints, "
                f"{flight.length_m() / 1000:.2f} km, {flight.flight_time_s() / 60:.1f} min"
            )
            warning = waypoint_warning(flight)
            if warning is not None:
                typer.echo(f"warning: vehicle {vehicle}: {warning}", err=True)
            for path in written:
                typer.echo(f"wrote {path}")
        return
    start_cell = None if start is None else parse_pair(start, "--start", int)
    with warnings.catch_warnings(record=True) as caught:  # e.g. zones cut the start off the AoI
        warnings.simplefilter("always", UserWarning)
        mission = simulate_mission([aoi_map], method, config, seed=seed, start=start_cell)
    for warning_message in caught:
        typer.echo(f"warning: {warning_message.message}", err=True)
    moved = np.flatnonzero(np.any(mission.path[1:] != mission.path[:-1], axis=1))
    flown_steps = int(moved[-1]) + 1 if moved.size else 0  # then it hovers for good
    side_m = config.footprint_side * geo.cell_m
    alt = altitude if altitude is not None else round(altitude_for_footprint(side_m, fov), 2)
    flown = mission.path[: flown_steps + 1]
    out_path = path_home([aoi_map], mission.home, flown[0], config)  # a map's home: to the start
    home = path_home([aoi_map], flown[-1], mission.home, config)
    flight = plan_from_path(
        np.concatenate([out_path, flown[1:], home[1:]]),
        geo,
        alt,
        map_shape=aoi_map.shape,
        fence_margin_m=fence_margin,
        nofly=aoi_map.nofly,
        end=end,
        firmware_type=firmwares[firmware],
        cruise_speed_m_s=speed,
    )
    written = write_plan(out, flight)
    typer.echo(
        f"{method}: {mission.steps} steps ({flown_steps} before it hovers for good), AoI "
        f"coverage {mission.aoi_coverage:.3f}, imaged area {mission.imaged_area:.3f}; "
        f"{len(flight.waypoints)} waypoints at {alt:.1f} m ({side_m:.1f} m footprint), "
        f"the last {len(home) - 1} steps home"
        + (f" (and the first {len(out_path) - 1} from home)" if len(out_path) > 1 else "")
        + f"; {flight.length_m() / 1000:.2f} km, "
        f"{flight.flight_time_s() / 60:.1f} min at {speed:g} m/s; geofence: the map "
        f"(inclusion) and {len(flight.exclusions)} no-fly polygons "
        f"({sum(len(p) for p in flight.exclusions)} vertices)"
    )
    warning = waypoint_warning(flight)
    if warning is not None:
        typer.echo(f"warning: {warning}", err=True)
    for path in written:
        typer.echo(f"wrote {path}")
    photo = _photo_of(aoi_map) if picture is not None and imagery is None else None
    if picture is not None and photo is not None:
        from aoisearch.field.raster_picture import plot_paths_over_photo

        name = aoi_map.meta.get("name", "map")
        plot_paths_over_photo(
            photo,
            aoi_map,
            {f"{method}: {len(flight.waypoints)} waypoints, AoI {mission.aoi_coverage:.0%}, "
             f"imaged {mission.imaged_area:.0%}": mission.path[: flown_steps + 1]},
            picture,
            half_size=camera_half_size,
            title=f"{name}: {aoi_map.height} x {aoi_map.width} cells of {geo.cell_m:.3g} m",
        )  # fmt: skip
        typer.echo(f"wrote {picture}")
    if picture is not None and imagery is not None:
        from aoisearch.field.picture import plot_mission

        subtitle = (
            f"{method}, {flown_steps} steps of {geo.cell_m:g} m, {config.footprint_side}x"
            f"{config.footprint_side}-cell footprint: AoI coverage {mission.aoi_coverage:.0%}, "
            f"imaged area {mission.imaged_area:.0%}"
        )
        rows, cols = imagery.shape
        title = f"{imagery.name}: {rows} x {cols} cells of {geo.cell_m:g} m"
        plot_mission(imagery, mission.path, picture, title=title, subtitle=subtitle)
        typer.echo(f"wrote {picture}")


def fly(
    connect: Annotated[
        str, typer.Option("--connect", help="pymavlink URL, e.g. udpin:0.0.0.0:14550.")
    ],
    method: Annotated[str, typer.Option("--method", help="Policy name (aoisearch.policies).")],
    origin: Annotated[
        str | None,
        typer.Option(
            "--origin",
            help="LAT,LON (WGS84) of the centre of cell (0, 0) [default: from --maps' CRS].",
        ),
    ] = None,
    cell_m: Annotated[
        float | None,
        typer.Option("--cell-m", help="Side of a cell on the ground, m [default: from --maps]."),
    ] = None,
    maps: Annotated[
        Path | None,
        typer.Option(
            "--maps", help="A map file (.npz) of the field: its size, place and no-fly zones."
        ),
    ] = None,
    grid: Annotated[
        str | None, typer.Option("--grid", help="ROWSxCOLS of the field [or from --scene].")
    ] = None,
    scene: Annotated[
        Path | None,
        typer.Option("--scene", help="Simulated camera over this photo (SITL tests)."),
    ] = None,
    cell_px: Annotated[int, typer.Option("--cell-px", help="--scene: pixels per cell.")] = 25,
    camera: Annotated[int, typer.Option("--camera", help="OpenCV camera index.")] = 0,
    heading: Annotated[float, typer.Option("--heading", help="Bearing of the top edge.")] = 0.0,
    steps: Annotated[int, typer.Option("--steps", help="Mission budget T (actions).")] = 500,
    altitude: Annotated[float, typer.Option("--altitude", help="Metres above home.")] = 10.0,
    heartbeat_timeout: Annotated[
        float, typer.Option("--heartbeat-timeout", help="Seconds to wait for a HEARTBEAT.")
    ] = 10.0,
    camera_half_size: Annotated[int, typer.Option("--camera-half-size", help="s.")] = 2,
    return_home: Annotated[
        bool,
        typer.Option(
            "--return-home/--no-return-home",
            help="Turn home when the remaining --steps come down to the way home plus --reserve "
            "(the simulator's rule), and end on landing there.",
        ),
    ] = True,
    reserve: Annotated[
        int, typer.Option("--reserve", help="Steps still held on landing home.")
    ] = 0,
) -> None:
    """Fly a policy on a MAVLink vehicle (guided mode), deciding each step from the camera."""
    from aoisearch.cli.scenario import parse_grid
    from aoisearch.field.live import LiveMission
    from aoisearch.field.mavlink import fly as fly_vehicle
    from aoisearch.field.vehicle import FlyConfig
    from aoisearch.scenario.io import load_map

    if sum(x is not None for x in (maps, grid, scene)) != 1:
        raise ConfigError(
            "give one of --maps FILE.npz (the field's map), --grid ROWSxCOLS (the field's size in "
            "cells) or --scene IMAGE"
        )
    field_map = None if maps is None else load_map(maps)
    geo = _placement(field_map, origin, cell_m, heading)
    config = _world_config(steps, camera_half_size, return_home, reserve)
    if scene is not None:
        if cell_m is None:
            raise ConfigError("--scene needs --cell-m (the side of a cell in metres)")
        imagery = _scene(scene, cell_px, cell_m / cell_px)
        shape = imagery.shape
        frames = _scene_camera(imagery, geo)
    else:
        shape = field_map.shape if field_map is not None else parse_grid(grid)  # type: ignore[arg-type]
        frames = _opencv_camera(camera)
    nofly = None if field_map is None else field_map.nofly
    mission = LiveMission(shape, geo, method, config, nofly=nofly)
    cfg = FlyConfig(altitude_m=altitude, heartbeat_timeout_s=heartbeat_timeout)
    report = fly_vehicle(connect, mission, frames, cfg)
    typer.echo(
        f"{report.outcome}: {len(report.path)} cells flown, {len(report.waypoints)} targets"
        + (", landed home" if mission.landed else "")
    )


def _scene_camera(imagery: ImageryScene, geo: Placement) -> FrameSource:
    """A simulated camera: the crop of the photo under the footprint at the reported position."""

    def frames(lat: float, lon: float) -> NDArray[np.uint8]:
        return imagery.frame_at(*geo.cell_of(lat, lon))

    return frames


def _opencv_camera(index: int) -> FrameSource:
    """The on-board camera through OpenCV: the centre square of each frame, as RGB."""
    import cv2

    from aoisearch.errors import FieldError

    capture = cv2.VideoCapture(index)
    if not capture.isOpened():
        raise FieldError(f"cannot open camera {index} with OpenCV; check --camera")

    def frames(lat: float, lon: float) -> NDArray[np.uint8]:
        ok, bgr = capture.read()
        if not ok:
            raise FieldError(f"camera {index} returned no frame")
        h, w = bgr.shape[:2]
        side = min(h, w)  # the footprint is square: keep the centre of the frame
        y0, x0 = (h - side) // 2, (w - side) // 2
        rgb = cv2.cvtColor(bgr[y0 : y0 + side, x0 : x0 + side], cv2.COLOR_BGR2RGB)
        return np.asarray(rgb, dtype=np.uint8)

    return frames


def register(app: typer.Typer) -> None:
    """Add ``plan`` and ``fly`` to the root command line."""
    app.command("plan")(plan)
    app.command("fly")(fly)
