"""Geospatial imports: GeoTIFF rasters (rasterio) and GeoJSON polygons (shapely, pyproj).

These need the ``geo`` extra (``pip install aoisearch[geo]``); the libraries are imported when a
function is called, so the rest of :mod:`aoisearch.scenario` works without them.

GeoJSON windows are square in a local **azimuthal equidistant** projection centred on the
window's centre (``+proj=aeqd``), so a window of ``km`` kilometres is ``km`` × ``km`` on the
ground wherever it lies; row 0 of the map is the window's northern edge, column 0 its western one.
A cell's value is the fraction of its area covered by the polygons, measured by rasterising them
on a grid ``supersample`` times finer than the map and averaging each block (overlapping polygons
count once). Imported maps have ``detector == truth``.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.config import check_int, check_range
from aoisearch.errors import ConfigError, ImportFailedError
from aoisearch.scenario.imagery import Box, check_grid
from aoisearch.scenario.types import AoiMap

#: Metres per degree of latitude (mean); used only to pre-select polygons and check bounds.
METRES_PER_DEGREE = 111_320.0


def _require(module: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise ImportFailedError(
            f"{module} is needed for geospatial imports: pip install 'aoisearch[geo]'"
        ) from exc


def check_window(window: Any) -> tuple[float, float, float]:
    """Validate a (lon, lat, km) window: centre in degrees, side in kilometres."""
    try:
        lon, lat, km = (float(v) for v in window)
    except (TypeError, ValueError):
        raise ConfigError(f"window must be (lon, lat, km), got {window!r}") from None
    check_range("window", "lon", lon, -180.0, 180.0)
    check_range("window", "lat", lat, -85.0, 85.0)
    check_range("window", "km", km, 0.0, 2000.0, low_open=True)
    return (lon, lat, km)


def window_lonlat_bounds(window: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """Approximate (west, south, east, north) in degrees of a (lon, lat, km) window."""
    lon, lat, km = window
    half_lat = 500.0 * km / METRES_PER_DEGREE
    half_lon = half_lat / max(math.cos(math.radians(lat)), 1e-6)
    return (lon - half_lon, lat - half_lat, lon + half_lon, lat + half_lat)


def local_projection(lon: float, lat: float) -> str:
    """The PROJ string of the azimuthal equidistant projection centred on (lon, lat), in metres."""
    return f"+proj=aeqd +lat_0={lat:.10f} +lon_0={lon:.10f} +x_0=0 +y_0=0 +datum=WGS84 +units=m"


def read_geojson_polygons(path: str | Path) -> list[Any]:
    """Every Polygon/MultiPolygon of a GeoJSON file (lon/lat, WGS84) as shapely geometries.

    Degenerate geometry is handled feature by feature (the messages name the feature's index):
    coordinates that are not finite or lie outside WGS84's ranges (lon -180..180, lat -90..90:
    projected metres, or swapped lat/lon beyond 90) are refused; a self-intersecting polygon is
    repaired (``shapely.make_valid``) with a warning; a polygon of zero area is left out with a
    warning (it would otherwise mark the cells its outline touches).

    Raises:
        ImportFailedError: missing file, invalid JSON, malformed or out-of-range geometry, or no
            polygon of positive area in it.
    """
    shapely = _require("shapely")
    shapely_geometry = _require("shapely.geometry")
    path = Path(path)
    if not path.is_file():
        raise ImportFailedError(f"GeoJSON file {str(path)!r} does not exist")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise ImportFailedError(f"{str(path)!r} is not valid GeoJSON: {exc}") from exc
    if not isinstance(data, dict):
        raise ImportFailedError(f"{str(path)!r} is not a GeoJSON object")
    if data.get("type") == "FeatureCollection":
        features = data.get("features", [])
        if not isinstance(features, list):
            raise ImportFailedError(
                f"{str(path)!r}: 'features' must be a list, got {type(features).__name__}"
            )
        geometries = [f.get("geometry") if isinstance(f, dict) else None for f in features]
    elif data.get("type") == "Feature":
        geometries = [data.get("geometry")]
    else:
        geometries = [data]
    polygons = []
    for index, geometry in enumerate(geometries):
        if isinstance(geometry, dict) and geometry.get("type") in ("Polygon", "MultiPolygon"):
            where = f"{str(path)!r} feature {index}"
            try:
                polygon = shapely_geometry.shape(geometry)
                coords = shapely.get_coordinates(polygon)
            except Exception as exc:  # shapely/GEOS raise many kinds on malformed coordinates
                raise ImportFailedError(f"{where} is a malformed polygon: {exc}") from exc
            _check_lonlat(where, coords)
            checked = _usable_polygon(where, shapely, polygon)
            if checked is not None:
                polygons.append(checked)
    if not polygons:
        raise ImportFailedError(
            f"{str(path)!r} holds no Polygon or MultiPolygon geometry of positive area"
        )
    return polygons


def _check_lonlat(where: str, coords: np.ndarray) -> None:
    """Refuse coordinates that are not finite WGS84 lon/lat degrees."""
    if coords.size == 0:
        return
    finite = np.isfinite(coords).all(axis=1)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise ImportFailedError(f"{where}: vertex {k} is not a finite number: {coords[k].tolist()}")
    lon, lat = coords[:, 0], coords[:, 1]
    bad = (np.abs(lon) > 180.0) | (np.abs(lat) > 90.0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ImportFailedError(
            f"{where}: vertex {k} (lon {lon[k]:g}, lat {lat[k]:g}) lies outside WGS84's ranges "
            "(lon -180..180, lat -90..90); GeoJSON holds lon/lat degrees (RFC 7946): reproject "
            "projected coordinates to EPSG:4326 and write lon before lat"
        )


def _usable_polygon(where: str, shapely: Any, polygon: Any) -> Any | None:
    """The polygon, repaired if self-intersecting; None (with a warning) if of zero area."""
    if not polygon.is_empty and not polygon.is_valid:
        reason = shapely.is_valid_reason(polygon)
        repaired = shapely.make_valid(polygon)
        parts = [g for g in getattr(repaired, "geoms", [repaired]) if g.area > 0]
        warnings.warn(
            f"{where} is not a valid polygon ({reason}); repaired with make_valid",
            UserWarning,
            stacklevel=3,
        )
        polygon = shapely.union_all(parts) if parts else shapely.Polygon()
    if polygon.is_empty or not polygon.area > 0:
        warnings.warn(
            f"{where} has zero area (collinear or repeated vertices); left out",
            UserWarning,
            stacklevel=3,
        )
        return None
    return polygon


def rasterise_coverage(
    polygons: list[Any], bounds_m: tuple[float, float, float, float], shape: tuple[int, int]
) -> np.ndarray:
    """A (rows, cols) uint8 mask: 1 where a pixel centre lies inside a polygon (metric coords).

    ``bounds_m`` is (west, south, east, north); row 0 is the northern edge.
    """
    features = _require("rasterio.features")
    transform_mod = _require("rasterio.transform")
    if not polygons:
        return np.zeros(shape, dtype=np.uint8)
    west, south, east, north = bounds_m
    # Built directly: rasterio's from_bounds multiplies Affines with the deprecated `*`.
    transform = transform_mod.Affine(
        (east - west) / shape[1], 0.0, west, 0.0, -(north - south) / shape[0], north
    )
    return features.rasterize(
        ((p, 1) for p in polygons), out_shape=shape, transform=transform, fill=0, dtype="uint8"
    )


def import_geojson(
    path: str | Path,
    *,
    window: tuple[float, float, float],
    grid: tuple[int, int] = (180, 180),
    supersample: int = 8,
) -> AoiMap:
    """Rasterise the polygons inside a square window into a map of covered-area fractions.

    Args:
        path: a GeoJSON file of polygons in lon/lat (WGS84).
        window: (lon, lat, km): the window's centre in degrees and its side in kilometres.
        grid: (rows, cols) of the map.
        supersample: sub-pixels per cell side used to measure the covered fraction.

    Returns:
        A map whose cells hold the covered fraction, ``detector == truth``; meta records the
        source, window, grid, projection and cell size.

    Raises:
        ImportFailedError: missing/invalid file, or a window that lies outside the data's bounds.
        ConfigError: a bad window, grid or supersample.
    """
    shapely = _require("shapely")
    pyproj = _require("pyproj")
    lon, lat, km = check_window(window)
    rows, cols = check_grid(grid)
    check_int("import_geojson", "supersample", supersample, 1, 64)
    polygons = read_geojson_polygons(path)

    data_bounds = shapely.total_bounds(np.array(polygons, dtype=object))
    west, south, east, north = window_lonlat_bounds((lon, lat, km))
    if (
        west > data_bounds[2]
        or east < data_bounds[0]
        or south > data_bounds[3]
        or north < data_bounds[1]
    ):
        raise ImportFailedError(
            f"window centred at lon {lon:g}, lat {lat:g} ({km:g} km) lies outside the data's "
            f"bounds lon {data_bounds[0]:.4f}..{data_bounds[2]:.4f}, lat {data_bounds[1]:.4f}.."
            f"{data_bounds[3]:.4f} of {str(path)!r}"
        )
    # Keep only polygons near the window (a generous lon/lat box) before projecting them.
    margin = 0.5 * (east - west)
    near_box = shapely.box(west - margin, south - margin, east + margin, north + margin)
    near = [p for p in polygons if p.intersects(near_box)]
    projection = local_projection(lon, lat)
    to_local = pyproj.Transformer.from_crs("EPSG:4326", projection, always_xy=True)
    local = [
        shapely.transform(p, lambda xy: np.column_stack(to_local.transform(xy[:, 0], xy[:, 1])))
        for p in near
    ]

    half = 500.0 * km
    fine = rasterise_coverage(
        local, (-half, -half, half, half), (rows * supersample, cols * supersample)
    )
    truth = fine.reshape(rows, supersample, cols, supersample).mean(axis=(1, 3)).astype(np.float32)
    if not truth.any():
        warnings.warn(
            f"no polygon of {str(path)!r} covers the window at lon {lon:g}, lat {lat:g} "
            f"({km:g} km); the map holds no AoI",
            UserWarning,
            stacklevel=2,
        )
    meta = {
        "source": "geojson",
        "name": f"{Path(path).stem}_{lon:.4f}_{lat:.4f}_{km:g}km",
        "path": str(path),
        "rule": {"kind": "polygon_coverage", "supersample": supersample},
        "window": {"lon": lon, "lat": lat, "km": km},
        "grid": [rows, cols],
        "projection": projection,
        "crs": projection,
        "geotransform": [2 * half / cols, 0.0, -half, 0.0, -2 * half / rows, half],
        "cell_size_m": [1000.0 * km / rows, 1000.0 * km / cols],
        "detector": "equals truth",
    }
    return AoiMap(truth=truth, detector=truth.copy(), meta=meta)


def import_geotiff(
    path: str | Path,
    *,
    grid: tuple[int, int] | None = None,
    cell_m: float | None = None,
    rgb_box: Box | None = None,
    hsv_box: Box | None = None,
    band: int | None = None,
    min_px_per_cell: int = 0,
) -> AoiMap:
    """Turn a GeoTIFF (or COG) of any size into a map, reading it window by window.

    A single band (or the 1-based ``band``) holding values in [0, 1] is taken as a probability
    and each cell gets the mean of its pixels (nodata pixels count as 0, with a warning). An RGB
    (grey, palette, RGBA; 8 or 16-bit) raster goes through the colour rule, as
    :func:`~aoisearch.scenario.imagery.import_image` does. ``grid`` or ``cell_m`` (a cell side
    on the ground, metres) sets the cells; the meta keeps the CRS, the grid's geotransform and
    the cell size.

    Raises:
        ImportFailedError: missing or unreadable file, raster smaller than the grid, a
            probability band with values outside [0, 1], or a rule on a non-colour raster.
        ConfigError: an ambiguous choice (several bands and neither a rule nor ``band``), both a
            rule and ``band``, or a bad box or grid.
    """
    from aoisearch.scenario.raster_import import import_raster

    has_rule = rgb_box is not None or hsv_box is not None
    if has_rule and band is not None:
        raise ConfigError("give either a colour rule (RGB raster) or band (probability), not both")
    if has_rule:
        return import_raster(
            path,
            grid=grid,
            cell_m=cell_m,
            rgb_box=rgb_box,
            hsv_box=hsv_box,
            min_px_per_cell=min_px_per_cell,
            source="geotiff",
        )
    from aoisearch.scenario.raster_probability import import_probability

    return import_probability(path, grid=grid, cell_m=cell_m, band=band)
