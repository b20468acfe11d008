"""``aoisearch plan`` and ``aoisearch fly``: flight plans from simulated missions; on-board flight.

Bad values raise our own errors (``ConfigError``, ``FieldError``, ...); the root ``main()`` prints
them as ``error: ...`` and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import numpy as np
import typer

from aoisearch.errors import ConfigError

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from aoisearch.field.geo import GeoReference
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
) -> tuple[AoiMap, ImageryScene | None, float]:
    """The map to fly, the scene it came from (if any) and the cell size in metres."""
    if (maps is None) == (scene is None):
        raise ConfigError("give exactly one of --maps FILE.npz or --scene IMAGE")
    if scene is None:
        from aoisearch.scenario.io import load_map

        if cell_m is None:
            raise ConfigError("--cell-m is required with --maps (the side of a cell in metres)")
        return load_map(maps), None, cell_m  # type: ignore[arg-type]
    if mpp is None and cell_m is not None:
        mpp = cell_m / cell_px
    if mpp is None:
        raise ConfigError("with --scene give --metres-per-px (ground resolution) or --cell-m")
    imagery = _scene(scene, cell_px, mpp)
    return imagery.aoi_map(), imagery, cell_px * mpp


def _geo(origin: str, cell_m: float, heading: float) -> GeoReference:
    from aoisearch.field.geo import GeoReference

    lat, lon = parse_pair(origin, "--origin")
    return GeoReference(origin_lat=lat, origin_lon=lon, cell_m=cell_m, heading_deg=heading)


def _world_config(steps: int, camera_half_size: int) -> WorldConfig:
    from aoisearch.sim import WorldConfig

    return WorldConfig(budget_steps=steps, camera_half_size=camera_half_size)


def plan(
    out: Annotated[Path, typer.Option("--out", help="The QGroundControl plan to write (.plan).")],
    origin: Annotated[
        str, typer.Option("--origin", help="LAT,LON (WGS84 degrees) of the centre of cell (0, 0).")
    ],
    method: Annotated[str, typer.Option("--method", help="Policy name (aoisearch.policies).")],
    maps: Annotated[Path | None, typer.Option("--maps", help="A map file (.npz).")] = None,
    scene: Annotated[
        Path | None, typer.Option("--scene", help="An aerial photo instead of --maps.")
    ] = None,
    cell_m: Annotated[
        float | None, typer.Option("--cell-m", help="Side of a cell on the ground, metres.")
    ] = None,
    cell_px: Annotated[int, typer.Option("--cell-px", help="--scene: pixels per cell.")] = 25,
    metres_per_px: Annotated[
        float | None, typer.Option("--metres-per-px", help="--scene: ground resolution.")
    ] = None,
    heading: Annotated[
        float, typer.Option("--heading", help="Bearing of the map's top edge, deg from north.")
    ] = 0.0,
    steps: Annotated[int, typer.Option("--steps", help="Mission budget T (actions).")] = 500,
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
    picture: Annotated[
        Path | None, typer.Option("--picture", help="--scene: also draw the path (PNG).")
    ] = None,
) -> None:
    """Fly a mission in the simulator and write its flight plan (.plan and .waypoints)."""
    from aoisearch.field.flightplan import (
        MAV_AUTOPILOT_ARDUPILOTMEGA,
        MAV_AUTOPILOT_PX4,
        plan_from_path,
        write_plan,
    )
    from aoisearch.field.geo import altitude_for_footprint
    from aoisearch.field.simulate import simulate_mission
    from aoisearch.fileio import check_out_file

    check_out_file(out)
    if picture is not None:
        check_out_file(picture, "--picture")

    firmwares = {"ardupilot": MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": MAV_AUTOPILOT_PX4}
    if firmware not in firmwares:
        raise ConfigError(f"--firmware must be ardupilot or px4, got {firmware!r}")
    if picture is not None and scene is None:
        raise ConfigError("--picture draws the path over a photo: it needs --scene")
    aoi_map, imagery, cell_size = _load(maps, scene, cell_px, cell_m, metres_per_px)
    geo = _geo(origin, cell_size, heading)
    config = _world_config(steps, camera_half_size)
    start_cell = None if start is None else parse_pair(start, "--start", int)
    mission = simulate_mission([aoi_map], method, config, seed=seed, start=start_cell)
    side_m = config.footprint_side * cell_size
    alt = altitude if altitude is not None else round(altitude_for_footprint(side_m, fov), 2)
    flight = plan_from_path(
        mission.path,
        geo,
        alt,
        map_shape=aoi_map.shape,
        fence_margin_m=fence_margin,
        firmware_type=firmwares[firmware],
    )
    written = write_plan(out, flight)
    typer.echo(
        f"{method}: {mission.steps} steps, AoI coverage {mission.aoi_coverage:.3f}, imaged area "
        f"{mission.imaged_area:.3f}; {len(flight.waypoints)} waypoints at {alt:.1f} m "
        f"({side_m:.1f} m footprint)"
    )
    for path in written:
        typer.echo(f"wrote {path}")
    if picture is not None and imagery is not None:
        from aoisearch.field.picture import plot_mission

        subtitle = (
            f"{method}, {mission.steps} steps of {cell_size:g} m, {config.footprint_side}x"
            f"{config.footprint_side}-cell footprint: AoI coverage {mission.aoi_coverage:.0%}, "
            f"imaged area {mission.imaged_area:.0%}"
        )
        rows, cols = imagery.shape
        title = f"{imagery.name}: {rows} x {cols} cells of {cell_size:g} m"
        plot_mission(imagery, mission.path, picture, title=title, subtitle=subtitle)
        typer.echo(f"wrote {picture}")


def fly(
    connect: Annotated[
        str, typer.Option("--connect", help="pymavlink URL, e.g. udpin:0.0.0.0:14550.")
    ],
    origin: Annotated[
        str, typer.Option("--origin", help="LAT,LON (WGS84 degrees) of the centre of cell (0, 0).")
    ],
    cell_m: Annotated[float, typer.Option("--cell-m", help="Side of a cell on the ground, m.")],
    method: Annotated[str, typer.Option("--method", help="Policy name (aoisearch.policies).")],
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
) -> None:
    """Fly a policy on a MAVLink vehicle (guided mode), deciding each step from the camera."""
    from aoisearch.cli.scenario import parse_grid
    from aoisearch.field.live import LiveMission
    from aoisearch.field.mavlink import fly as fly_vehicle
    from aoisearch.field.vehicle import FlyConfig

    geo = _geo(origin, cell_m, heading)
    config = _world_config(steps, camera_half_size)
    if scene is not None:
        imagery = _scene(scene, cell_px, cell_m / cell_px)
        shape = imagery.shape
        frames = _scene_camera(imagery, geo)
    elif grid is not None:
        shape = parse_grid(grid)
        frames = _opencv_camera(camera)
    else:
        raise ConfigError("give --grid ROWSxCOLS (the field's size in cells) or --scene IMAGE")
    mission = LiveMission(shape, geo, method, config)
    cfg = FlyConfig(altitude_m=altitude, heartbeat_timeout_s=heartbeat_timeout)
    report = fly_vehicle(connect, mission, frames, cfg)
    typer.echo(f"{report.outcome}: {len(report.path)} cells flown, {len(report.waypoints)} targets")


def _scene_camera(imagery: ImageryScene, geo: GeoReference) -> FrameSource:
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
