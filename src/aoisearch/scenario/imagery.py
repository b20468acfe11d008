"""RGB imagery (PNG/JPEG) to AoI maps by colour thresholding, as the authors' ICRS simulator does.

An image is cut into H × W cells with ``numpy.array_split`` boundaries (the first
``pixels % cells`` cells are one pixel larger, exactly the authors' ``createMap``) and each cell's
value is the fraction of its pixels that pass a colour rule:

- an **RGB box** ``((r, g, b), (r, g, b))``: a pixel passes when every channel lies inside the
  inclusive range (OpenCV's ``inRange``, but in R, G, B order);
- an **HSV box** in OpenCV's 8-bit scale (H 0–179, S and V 0–255), inclusive; a hue range whose
  low end exceeds its high end wraps around 179 → 0 (for reds).

Empty rules: a box whose low end exceeds its high end on an RGB channel, or on S or V, can never
match and is refused with :class:`~aoisearch.errors.ConfigError`. A valid rule that matches no pixel
of the image is legal (the area may hold no AoI) but dubious, so it gives a ``UserWarning``.

Imported maps have ``detector == truth``: the thresholding *is* the detector.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aoisearch.errors import ConfigError, ImportFailedError
from aoisearch.scenario.types import AoiMap
from aoisearch.types import BoolArray, Float64Array, FloatArray, IntArray

Triple = tuple[int, int, int]
Box = tuple[Triple, Triple]

#: The authors' ICRS rule for their red-ellipse maps: BGR [0,0,230]–[160,160,255], in RGB order.
AUTHORS_RED_RGB_BOX: Box = ((230, 0, 0), (255, 160, 160))
#: Blue tarps (paper Task 3) in OpenCV HSV. Tuned by eye on the packaged Haiti photo: it flags
#: 1.8 % of its pixels, the pale sun-lit tarps included, that the narrower 95–130 / S ≥ 80 / V ≥ 60
#: box (1.0 %) misses; the only other pixels it takes are blue clothes in a crowd.
BLUE_TARP_HSV_BOX: Box = ((90, 50, 50), (135, 255, 255))
#: Metal roofs (bright, grey) in OpenCV HSV: S <= 40, V >= 170, any hue. Tuned on the Zanzibar
#: orthomosaic against its OSM footprints at 2 m cells (the one scene with a real truth, so not
#: held out): precision 0.805, recall 0.683 (S <= 35 / V >= 180: 0.869 / 0.626; S <= 50 /
#: V >= 160: 0.641 / 0.730). Rusty or red roofs are missed, bright bare soil and tarmac are not.
METAL_ROOF_HSV_BOX: Box = ((0, 0, 170), (179, 40, 255))

_HSV_SHIFT = 12  # OpenCV's fixed-point precision for 8-bit RGB -> HSV


def split_sizes(num_pixels: int, num_cells: int) -> IntArray:
    """Pixels per cell along one axis: ``numpy.array_split`` sizes (larger cells first)."""
    base, extra = divmod(num_pixels, num_cells)
    sizes = np.full(num_cells, base, dtype=np.int64)
    sizes[:extra] += 1
    return sizes


def check_grid(grid: Any) -> tuple[int, int]:
    """Validate a (rows, cols) grid of positive integers and return it as a tuple of ints."""
    ok = (
        isinstance(grid, tuple | list)
        and len(grid) == 2
        and all(isinstance(n, int | np.integer) and not isinstance(n, bool) for n in grid)
    )
    if not ok or min(grid) < 1:
        raise ConfigError(f"grid must be two positive integers (rows, cols), got {grid!r}")
    return (int(grid[0]), int(grid[1]))


def cell_sums(values: NDArray[Any], grid: tuple[int, int]) -> Float64Array:
    """Sum a (Hp, Wp) pixel array over the cells of ``grid`` (``array_split`` boundaries).

    Raises:
        ImportFailedError: the array has fewer pixels than the grid has cells along an axis.
    """
    rows, cols = check_grid(grid)
    if values.ndim != 2:
        raise ImportFailedError(f"expected a 2-D pixel array, got shape {values.shape}")
    height, width = values.shape
    if height < rows or width < cols:
        raise ImportFailedError(
            f"the image is {height} x {width} pixels, smaller than the {rows} x {cols} grid; "
            f"every cell needs at least one pixel: use a smaller --grid"
        )
    row_starts = np.concatenate(([0], np.cumsum(split_sizes(height, rows))[:-1]))
    col_starts = np.concatenate(([0], np.cumsum(split_sizes(width, cols))[:-1]))
    # Two reductions over contiguous runs of pixels: one per axis, no loop over cells.
    summed = np.add.reduceat(values.astype(np.float64, copy=False), row_starts, axis=0)
    return np.add.reduceat(summed, col_starts, axis=1)


def cell_means(values: NDArray[Any], grid: tuple[int, int]) -> Float64Array:
    """Mean of a (Hp, Wp) pixel array over each cell of ``grid`` (``array_split`` boundaries)."""
    rows, cols = check_grid(grid)
    sums = cell_sums(values, (rows, cols))
    counts = np.outer(split_sizes(values.shape[0], rows), split_sizes(values.shape[1], cols))
    return sums / counts


def cell_fractions(mask: BoolArray, grid: tuple[int, int]) -> FloatArray:
    """Fraction of ``True`` pixels of a (Hp, Wp) mask in each cell of ``grid``, float32 (H, W)."""
    return cell_means(np.asarray(mask, dtype=bool), grid).astype(np.float32)


def rgb_to_hsv_opencv(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Convert (..., 3) uint8 RGB to uint8 HSV exactly as OpenCV's ``COLOR_RGB2HSV`` does.

    H is in 0–179 (degrees / 2), S and V in 0–255; OpenCV's fixed-point tables are reproduced so
    that boxes tuned with OpenCV select the same pixels here.
    """
    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8 or rgb.shape[-1] != 3:
        raise ImportFailedError(f"expected uint8 RGB pixels (..., 3), got {rgb.dtype} {rgb.shape}")
    r, g, b = (rgb[..., i].astype(np.int64) for i in range(3))
    v = np.maximum(np.maximum(r, g), b)
    diff = v - np.minimum(np.minimum(r, g), b)
    one = 1 << _HSV_SHIFT
    # OpenCV: sdiv[v] = round((255 << 12) / v), hdiv[d] = round((180 << 12) / (6 d)), 0 for 0.
    sdiv = np.where(v > 0, np.rint(255 * one / np.maximum(v, 1)), 0).astype(np.int64)
    hdiv = np.where(diff > 0, np.rint(180 * one / (6.0 * np.maximum(diff, 1))), 0).astype(np.int64)
    s = (diff * sdiv + (one >> 1)) >> _HSV_SHIFT
    h = np.where(v == r, g - b, np.where(v == g, b - r + 2 * diff, r - g + 4 * diff))
    h = (h * hdiv + (one >> 1)) >> _HSV_SHIFT
    h = np.where(h < 0, h + 180, h)
    return np.stack([h, s, v], axis=-1).clip(0, 255).astype(np.uint8)


def check_box(box: Any, kind: str) -> Box:
    """Validate an inclusive colour box for ``kind`` 'rgb' or 'hsv' and return it as int tuples.

    Raises:
        ConfigError: not two triples of integers, a value out of range (H 0–179, others 0–255), or
            an empty range (low > high on an RGB channel, or on S or V).
    """
    names = ("R", "G", "B") if kind == "rgb" else ("H", "S", "V")
    tops = (255, 255, 255) if kind == "rgb" else (179, 255, 255)
    try:
        low, high = (tuple(int(x) for x in end) for end in box)
        ok = (
            len(low) == 3 and len(high) == 3 and all(float(x) == int(x) for end in box for x in end)
        )
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ConfigError(
            f"{kind} box must be two triples ((low {','.join(names)}), (high {','.join(names)})), "
            f"got {box!r}"
        )
    for i, name in enumerate(names):
        for end, value in (("low", low[i]), ("high", high[i])):
            if not 0 <= value <= tops[i]:
                raise ConfigError(
                    f"{kind} box {end} {name} = {value} is out of range; allowed 0..{tops[i]}"
                )
        if low[i] > high[i] and not (kind == "hsv" and name == "H"):
            raise ConfigError(
                f"{kind} box is empty: low {name} = {low[i]} exceeds high {name} = {high[i]}, so "
                f"no pixel can match (only a hue range may wrap around)"
            )
    return (low, high)  # type: ignore[return-value]


def rgb_box_mask(rgb: NDArray[np.uint8], low: Triple, high: Triple) -> BoolArray:
    """Pixels of (H, W, 3) uint8 RGB whose every channel lies in the inclusive box."""
    low, high = check_box((low, high), "rgb")
    lo, hi = np.array(low, dtype=np.uint8), np.array(high, dtype=np.uint8)
    return np.all((rgb >= lo) & (rgb <= hi), axis=-1)


def hsv_box_mask(rgb: NDArray[np.uint8], low: Triple, high: Triple) -> BoolArray:
    """Pixels of (H, W, 3) uint8 RGB whose OpenCV HSV lies in the inclusive box (hue may wrap)."""
    low, high = check_box((low, high), "hsv")
    hsv = rgb_to_hsv_opencv(rgb)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    inside, outside = (h >= low[0]) & (h <= high[0]), (h >= low[0]) | (h <= high[0])
    hue_ok = inside if low[0] <= high[0] else outside  # low > high wraps: reds 170..179, 0..10
    return hue_ok & (s >= low[1]) & (s <= high[1]) & (v >= low[2]) & (v <= high[2])


def rule_mask(
    rgb: NDArray[np.uint8], *, rgb_box: Box | None, hsv_box: Box | None
) -> tuple[BoolArray, dict[str, Any]]:
    """Apply exactly one of the two rules; return the pixel mask and the rule's description."""
    if (rgb_box is None) == (hsv_box is None):
        raise ConfigError(
            "give exactly one colour rule, rgb_box or hsv_box (e.g. hsv_box="
            f"{BLUE_TARP_HSV_BOX} for blue tarps, rgb_box={AUTHORS_RED_RGB_BOX} for red)"
        )
    kind, box = ("rgb", rgb_box) if rgb_box is not None else ("hsv", hsv_box)
    low, high = check_box(box, kind)
    mask = rgb_box_mask(rgb, low, high) if kind == "rgb" else hsv_box_mask(rgb, low, high)
    return mask, {"kind": f"{kind}_box", "low": list(low), "high": list(high)}


def load_rgb(path: str | Path) -> NDArray[np.uint8]:
    """Read a whole image as upright (H, W, 3) uint8 RGB (see :mod:`aoisearch.scenario.raster`).

    Grey, palette, RGBA and 16-bit images are brought to 8-bit RGB at their real values;
    transparent pixels are black; the EXIF orientation is applied.

    Raises:
        ImportFailedError: the file is missing, not an image GDAL can read, has no colour
            meaning, or is too large to hold (import it instead: that reads it by windows).
    """
    from aoisearch.scenario.raster import read_whole_rgb

    return read_whole_rgb(path)


def import_image(
    path: str | Path,
    *,
    grid: tuple[int, int] | None = None,
    cell_m: float | None = None,
    rgb_box: Box | None = None,
    hsv_box: Box | None = None,
    min_px_per_cell: int = 0,
) -> AoiMap:
    """Turn an image into a map: each cell's value is the fraction of its pixels passing the rule.

    Any size is read in bounded memory, window by window; see
    :func:`aoisearch.scenario.raster_import.import_raster` for the details.

    Args:
        path: the image file (PNG, JPEG, GeoTIFF, ...; world files and ``.aux.xml`` are read).
        grid: (rows, cols) of the map (180 x 180 unless ``cell_m`` is given).
        cell_m: side of a cell on the ground in metres (a georeferenced image only).
        rgb_box: inclusive ((r, g, b), (r, g, b)) rule; give exactly one of the two rules.
        hsv_box: inclusive ((h, s, v), (h, s, v)) rule in OpenCV's scale; hue may wrap.
        min_px_per_cell: read an overview whose cells still span this many pixels (0: never).

    Returns:
        A map with ``detector == truth`` and meta recording source, rule, grid and, when the
        image is georeferenced, its CRS, the grid's geotransform and the cell size in metres.

    Raises:
        ImportFailedError: missing file, not an image, image smaller than the grid, ...
        ConfigError: no rule or both rules, or an invalid/empty box.
    """
    from aoisearch.scenario.raster_import import import_raster

    return import_raster(
        path,
        grid=grid,
        cell_m=cell_m,
        rgb_box=rgb_box,
        hsv_box=hsv_box,
        min_px_per_cell=min_px_per_cell,
    )


def map_from_mask(
    mask: BoolArray, grid: tuple[int, int], *, rule: dict[str, Any], source: str, path: Path
) -> AoiMap:
    """Build an imported map from a pixel mask; warn when the rule matched nothing."""
    truth = cell_fractions(mask, grid)
    pixel_fraction = float(mask.mean())
    if not mask.any():
        warnings.warn(
            f"the colour rule {rule} matches no pixel of {str(path)!r}; the map holds no AoI "
            f"(check the box, or whether the colour is really there)",
            UserWarning,
            stacklevel=3,
        )
    meta = {
        "source": source,
        "name": path.stem,
        "path": str(path),
        "rule": rule,
        "grid": list(grid),
        "pixels": list(mask.shape),
        "matched_pixel_fraction": pixel_fraction,
        "detector": "equals truth",
    }
    return AoiMap(truth=truth, detector=truth.copy(), meta=meta)
