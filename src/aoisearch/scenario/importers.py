"""One entry point that picks the importer from a file's extension (used by the CLI)."""

from __future__ import annotations

from pathlib import Path

from aoisearch.errors import ConfigError
from aoisearch.scenario.geo import import_geojson, import_geotiff
from aoisearch.scenario.imagery import Box, import_image
from aoisearch.scenario.types import AoiMap

#: Importer kind by lower-case file extension.
EXTENSIONS: dict[str, str] = {
    ".png": "image",
    ".jpg": "image",
    ".jpeg": "image",
    ".tif": "geotiff",
    ".tiff": "geotiff",
    ".geojson": "geojson",
    ".json": "geojson",
}


def import_file(
    path: str | Path,
    *,
    grid: tuple[int, int] | None = None,
    cell_m: float | None = None,
    rgb_box: Box | None = None,
    hsv_box: Box | None = None,
    window: tuple[float, float, float] | None = None,
    band: int | None = None,
    supersample: int = 8,
    min_px_per_cell: int = 0,
) -> AoiMap:
    """Import an image (png/jpg/jpeg), a GeoTIFF (tif/tiff) or GeoJSON polygons (geojson/json).

    Options that do not apply to the file's kind are refused rather than silently ignored. The
    grid is ``grid`` (rows, cols; 180 x 180 by default) or, for a georeferenced image, ``cell_m``
    (a cell side on the ground in metres: the grid follows the image's extent).

    Raises:
        ConfigError: an unsupported extension, or an option that does not apply to the kind
            (``window`` is for GeoJSON only and required there; colour rules are not for GeoJSON;
            ``band`` is for GeoTIFF only).
        ImportFailedError: the importer cannot read the file.
    """
    path = Path(path)
    kind = EXTENSIONS.get(path.suffix.lower())
    if kind is None:
        raise ConfigError(
            f"cannot tell how to import {str(path)!r}: supported extensions are "
            f"{', '.join(EXTENSIONS)}"
        )
    has_rule = rgb_box is not None or hsv_box is not None
    if rgb_box is not None and hsv_box is not None:
        raise ConfigError("give one colour rule, --rgb-box or --hsv-box, not both")
    if window is not None and kind != "geojson":
        raise ConfigError(f"--window applies to GeoJSON files only, not to a {kind} file")
    if band is not None and kind != "geotiff":
        raise ConfigError(f"--band applies to GeoTIFF files only, not to a {kind} file")
    if min_px_per_cell and kind == "geojson":
        raise ConfigError("--min-px-per-cell applies to images and GeoTIFFs, not to GeoJSON")
    if kind == "image":
        return import_image(
            path,
            grid=grid,
            cell_m=cell_m,
            rgb_box=rgb_box,
            hsv_box=hsv_box,
            min_px_per_cell=min_px_per_cell,
        )
    if kind == "geotiff":
        return import_geotiff(
            path,
            grid=grid,
            cell_m=cell_m,
            rgb_box=rgb_box,
            hsv_box=hsv_box,
            band=band,
            min_px_per_cell=min_px_per_cell,
        )
    if has_rule:
        raise ConfigError("colour rules do not apply to GeoJSON: cell values are covered areas")
    if window is None:
        raise ConfigError("GeoJSON needs --window LON,LAT,KM (the window's centre and side)")
    if cell_m is not None:
        if grid is not None:
            raise ConfigError("give the grid as --grid ROWSxCOLS or as --cell-m METRES, not both")
        side = round(1000.0 * window[2] / cell_m)
        if side < 1:
            raise ConfigError(f"--cell-m {cell_m:g} is larger than the {window[2]:g} km window")
        grid = (side, side)
    grid = grid if grid is not None else (180, 180)
    return import_geojson(path, window=window, grid=grid, supersample=supersample)
