"""Rasters of any size, read by windows: pixels as 8-bit RGB, their validity and georeferencing.

Everything GDAL reads goes through here (GeoTIFF/COG, JPEG, PNG, ...), with GDAL's own sidecars:
``.aux.xml`` (CRS and geotransform), world files (``.jgw``, ``.pgw``, ``.tfw``, ``.wld``) and a
``.prj`` beside the image (read here when GDAL's driver does not). Pixels are read one window at a
time (GDAL reads the blocks, or the tiles of a tiled/COG file, that the window touches; the block
cache is capped at :data:`GDAL_CACHE_MB`), so the memory needed is that of one window whatever the
size of the image — and Pillow's decompression-bomb guard (1.8·10⁸ pixels) never applies.

Channel layouts and bit depths are read at their real values and brought to 8-bit RGB for the
colour rules (whose boxes are in 8-bit units): grey (R = G = B), grey + alpha, RGB, RGBA, palette
(expanded through its colour table); 16-bit samples are scaled by 255/65535 and rounded (so 65535
is 255, not clipped garbage). Pixels that are nodata — transparent (alpha 0), the nodata value, or
outside a mask — are *invalid*: they never pass a rule. Other sample types (signed, 32-bit, float)
have no colour meaning and are refused for colour rules with a message.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.errors import ImportFailedError
from aoisearch.types import BoolArray, IntArray

#: GDAL's block cache while importing (MB): small, so that memory is bounded by the window.
GDAL_CACHE_MB = 128
#: Pixels read per window (about 12 MB of RGB): the unit of work and of memory.
WINDOW_PIXELS = 1 << 22
#: Rows of a tiled file's tiles a band of windows spans (where the window budget allows).
BLOCK_ROWS_PER_BAND = 4
#: Images larger than this are not loaded whole (:func:`read_whole_rgb`); import them instead.
MAX_WHOLE_PIXELS = 1 << 28

_COLOUR_DTYPES = ("uint8", "uint16")
_EXIF_OPS = {  # EXIF orientation -> (transpose, flip rows, flip cols) applied in that order
    2: (False, False, True),
    3: (False, True, True),
    4: (False, True, False),
    5: (True, False, False),
    6: (True, False, True),
    7: (True, True, True),
    8: (True, True, False),
}


def _rasterio() -> Any:
    try:
        import rasterio
    except ModuleNotFoundError as exc:  # pragma: no cover - rasterio is a dependency
        raise ImportFailedError("rasterio is needed to read imagery: pip install rasterio") from exc
    return rasterio


@dataclass(frozen=True)
class RasterInfo:
    """What an opened raster holds (full-resolution sizes; ``overviews`` are decimation factors)."""

    path: Path
    height: int
    width: int
    count: int
    dtype: str
    layout: str  # grey, grey_alpha, palette, rgb, rgba, or bands (anything else)
    crs: str | None  # "EPSG:xxxx" where GDAL knows the code, else WKT; None if unknown
    transform: tuple[float, float, float, float, float, float] | None  # affine a, b, c, d, e, f
    overviews: tuple[int, ...]
    exif_orientation: int  # 1 (as stored) .. 8

    @property
    def pixels(self) -> int:
        """Pixels of the full-resolution image."""
        return self.height * self.width


def _layout(dataset: Any) -> str:
    names = [ci.name for ci in dataset.colorinterp]
    if dataset.count == 1:
        return "palette" if names[0] == "palette" else "grey"
    if dataset.count == 2 and names[1] == "alpha":
        return "grey_alpha"
    if dataset.count == 3:
        return "rgb"
    if dataset.count == 4 and names[3] == "alpha":
        return "rgba"
    return "bands"


def _crs_text(dataset: Any, path: Path) -> str | None:
    if dataset.crs is not None:
        return str(dataset.crs.to_string())
    prj = path.with_suffix(".prj")
    if prj.is_file():
        from pyproj import CRS
        from pyproj.exceptions import CRSError

        try:
            crs = CRS.from_user_input(prj.read_text(encoding="utf-8", errors="replace"))
        except CRSError as exc:
            raise ImportFailedError(f"{str(prj)!r} is not a readable CRS (.prj): {exc}") from exc
        code = crs.to_epsg()
        return f"EPSG:{code}" if code is not None else crs.to_wkt()
    return None


@contextlib.contextmanager
def open_raster(path: str | Path, *, kind: str = "image") -> Iterator[tuple[Any, RasterInfo]]:
    """Open ``path`` with rasterio (bounded GDAL cache) and describe it.

    Args:
        path: the image.
        kind: the word used in messages ("image" or "GeoTIFF").

    Raises:
        ImportFailedError: the file is missing or GDAL cannot read it.
    """
    rasterio = _rasterio()
    path = Path(path)
    if not path.is_file():
        raise ImportFailedError(f"{kind} file {str(path)!r} does not exist")
    with rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB), warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        try:
            dataset = rasterio.open(path)
        except rasterio.errors.RasterioIOError as exc:
            raise ImportFailedError(f"{str(path)!r} is not a readable {kind}: {exc}") from exc
        with dataset:
            transform = dataset.transform
            georeferenced = not transform.is_identity or dataset.crs is not None
            orientation = str(dataset.tags().get("EXIF_Orientation", "1")).strip()
            info = RasterInfo(
                path=path,
                height=int(dataset.height),
                width=int(dataset.width),
                count=int(dataset.count),
                dtype=str(dataset.dtypes[0]),
                layout=_layout(dataset),
                crs=_crs_text(dataset, path),
                transform=tuple(transform)[:6] if georeferenced else None,  # type: ignore[arg-type]
                overviews=tuple(int(f) for f in dataset.overviews(1)),
                exif_orientation=int(orientation) if orientation in "12345678" else 1,
            )
            yield dataset, info


def check_colour_raster(info: RasterInfo) -> None:
    """Refuse rasters whose samples have no 8-bit colour meaning (for the colour rules)."""
    if info.dtype not in _COLOUR_DTYPES:
        raise ImportFailedError(
            f"{str(info.path)!r} has {info.count} band(s) of {info.dtype}; a colour rule needs "
            f"8-bit or 16-bit unsigned grey, RGB, RGBA or palette pixels (needs 8-bit R, G, B "
            f"or a grey band); for a probability raster give band=K instead of a rule"
        )
    if info.layout == "bands" and info.count < 3:
        raise ImportFailedError(
            f"{str(info.path)!r} has {info.count} bands that are neither grey + alpha nor RGB"
        )


def _to_8bit(samples: np.ndarray) -> np.ndarray:
    if samples.dtype == np.uint8:
        return samples
    wide = samples.astype(np.uint32)
    return ((wide * 255 + 32767) // 65535).astype(np.uint8)


def read_rgb_window(
    dataset: Any, info: RasterInfo, window: Any, out_shape: tuple[int, int] | None = None
) -> tuple[np.ndarray, BoolArray | None]:
    """One window as (3, h, w) uint8 RGB and its (h, w) validity (None: every pixel valid).

    Raises:
        ImportFailedError: GDAL fails to decode the window (a truncated or corrupt file).
    """
    rasterio = _rasterio()
    shape = None if out_shape is None else out_shape
    try:
        if info.layout in ("grey", "grey_alpha", "palette"):
            band = dataset.read(1, window=window, out_shape=shape)
            if info.layout == "palette":
                table = dataset.colormap(1)
                lut = np.zeros((max(256, max(table) + 1), 4), dtype=np.uint8)
                for index, colour in table.items():
                    lut[index] = colour[:4]
                rgba = lut[band]
                rgb = np.ascontiguousarray(np.moveaxis(rgba[..., :3], -1, 0))
                transparent = rgba[..., 3] == 0
            else:
                grey = _to_8bit(band)
                rgb = np.broadcast_to(grey, (3, *grey.shape))
                transparent = None
        else:
            rgb = _to_8bit(
                dataset.read((1, 2, 3), window=window, out_shape=(3, *shape) if shape else None)
            )
            transparent = None
        valid = None
        if not all(flag.name == "all_valid" for flag in dataset.mask_flag_enums[0]):
            mask = dataset.read_masks(1, window=window, out_shape=shape)
            valid = mask > 0
        if transparent is not None and transparent.any():
            valid = ~transparent if valid is None else valid & ~transparent
    except rasterio.errors.RasterioIOError as exc:
        raise ImportFailedError(
            f"{str(info.path)!r} cannot be decoded (truncated or corrupt?): {exc}"
        ) from exc
    return rgb, valid


def pixel_edges(num_pixels: int, cell_px: float, num_cells: int) -> IntArray:
    """Pixel boundaries of ``num_cells`` cells of ``cell_px`` (fractional) pixels each."""
    return np.rint(np.arange(num_cells + 1) * cell_px).astype(np.int64).clip(0, num_pixels)


def windows(
    row_edges: IntArray, col_edges: IntArray, budget: int = WINDOW_PIXELS, block_rows: int = 1
) -> Iterator[tuple[int, int, int, int]]:
    """(cell row 0, cell row 1, cell col 0, cell col 1): blocks of whole cells of <= ``budget`` px.

    Blocks are whole cells, so a cell is always counted inside one window. Bands of cell rows
    span at least :data:`BLOCK_ROWS_PER_BAND` rows of the file's blocks (``block_rows`` pixels
    each; a tiled file's tile height) where the budget allows, and are cut into column chunks: a
    tile is then decoded once per band it meets, not once per strip of cells.
    """
    num_rows, num_cols = len(row_edges) - 1, len(col_edges) - 1
    width = max(1, int(col_edges[-1] - col_edges[0]))
    band_px = max(budget // width, min(BLOCK_ROWS_PER_BAND * block_rows, budget // 256), 1)
    r0 = 0
    while r0 < num_rows:
        r1 = r0 + 1
        while r1 < num_rows and row_edges[r1 + 1] - row_edges[r0] <= band_px:
            r1 += 1
        height = int(row_edges[r1] - row_edges[r0])
        c0 = 0
        while c0 < num_cols:
            c1 = c0 + 1
            while c1 < num_cols and (col_edges[c1 + 1] - col_edges[c0]) * height <= budget:
                c1 += 1
            yield r0, r1, c0, c1
            c0 = c1
        r0 = r1


def apply_orientation(grid: np.ndarray, orientation: int) -> np.ndarray:
    """Turn an array in stored order (rows first) into EXIF ``orientation``'s upright view."""
    ops = _EXIF_OPS.get(orientation)
    if ops is None:
        return grid
    transpose, flip_rows, flip_cols = ops
    out = np.swapaxes(grid, 0, 1) if transpose else grid
    if flip_rows:
        out = out[::-1]
    if flip_cols:
        out = out[:, ::-1]
    return np.ascontiguousarray(out)


def read_whole_rgb(path: str | Path) -> np.ndarray:
    """A whole image as upright (H, W, 3) uint8 RGB; invalid (transparent) pixels are black.

    Raises:
        ImportFailedError: the file is missing, unreadable, has no colour meaning, or is larger
            than :data:`MAX_WHOLE_PIXELS` (import it with a colour rule instead: that reads it by
            windows).
    """
    rasterio = _rasterio()
    with open_raster(path) as (dataset, info):
        check_colour_raster(info)
        if info.pixels > MAX_WHOLE_PIXELS:
            raise ImportFailedError(
                f"{str(info.path)!r} has {info.pixels:.3g} pixels, too many to hold in memory "
                f"(limit {MAX_WHOLE_PIXELS:.3g}); `aoisearch scenario import` reads it by windows"
            )
        window = rasterio.windows.Window(0, 0, info.width, info.height)
        rgb, valid = read_rgb_window(dataset, info, window)
    rgb = np.moveaxis(rgb, 0, -1)
    if valid is not None:
        rgb = np.where(valid[..., None], rgb, np.uint8(0))
    return apply_orientation(np.ascontiguousarray(rgb, dtype=np.uint8), info.exif_orientation)


def ground_pixel_size_m(info: RasterInfo) -> tuple[float, float]:
    """(row, col) size of a pixel on the ground in metres, measured along the image's mid-lines.

    Geodesic distances on the WGS84 ellipsoid, so a projected CRS whose units are not ground
    metres (web Mercator's grow as 1/cos(latitude)) and a geographic one (degrees) both give true
    metres.

    Raises:
        ImportFailedError: the raster has no geotransform, or a geotransform without a CRS
            (its units are unknown).
    """
    from pyproj import CRS, Geod, Transformer

    if info.transform is None:
        raise ImportFailedError(
            f"{str(info.path)!r} has no georeferencing (no geotransform, world file or .aux.xml), "
            f"so its ground resolution is unknown: give --grid ROWSxCOLS instead of --cell-m"
        )
    if info.crs is None:
        raise ImportFailedError(
            f"{str(info.path)!r} has a geotransform (world file?) but no CRS, so its units are "
            f"unknown: put the CRS beside it ({info.path.with_suffix('.prj').name}) or give --grid"
        )
    a, b, c, d, e, f = info.transform
    to_lonlat = Transformer.from_crs(CRS.from_user_input(info.crs), "EPSG:4326", always_xy=True)
    geod = Geod(ellps="WGS84")

    def distance(col0: float, row0: float, col1: float, row1: float) -> float:
        xs = np.array([a * col0 + b * row0 + c, a * col1 + b * row1 + c])
        ys = np.array([d * col0 + e * row0 + f, d * col1 + e * row1 + f])
        lon, lat = to_lonlat.transform(xs, ys)
        return float(geod.inv(lon[0], lat[0], lon[1], lat[1])[2])

    h, w = info.height, info.width
    row_m = distance(w / 2, 0, w / 2, h) / h
    col_m = distance(0, h / 2, w, h / 2) / w
    if not (math.isfinite(row_m) and math.isfinite(col_m)) or min(row_m, col_m) <= 0:
        raise ImportFailedError(f"{str(info.path)!r}: cannot measure its pixels on the ground")
    return row_m, col_m
