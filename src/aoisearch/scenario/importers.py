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
    grid: tuple[int, int] = (180, 180),
    rgb_box: Box | None = None,
    hsv_box: Box | None = None,
    window: tuple[float, float, float] | None = None,
    band: int | None = None,
    supersample: int = 8,
) -> AoiMap:
    """Import an image (png/jpg/jpeg), a GeoTIFF (tif/tiff) or GeoJSON polygons (geojson/json).

    Options that do not apply to the file's kind are refused rather than silently ignored.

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
    if kind == "image":
        return import_image(path, grid=grid, rgb_box=rgb_box, hsv_box=hsv_box)
    if kind == "geotiff":
        return import_geotiff(path, grid=grid, rgb_box=rgb_box, hsv_box=hsv_box, band=band)
    if has_rule:
        raise ConfigError("colour rules do not apply to GeoJSON: cell values are covered areas")
    if window is None:
        raise ConfigError("GeoJSON needs --window LON,LAT,KM (the window's centre and side)")
    return import_geojson(path, window=window, grid=grid, supersample=supersample)
