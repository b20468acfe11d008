"""The one map type every part of aoisearch exchanges: :class:`AoiMap`."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aoisearch.errors import MapFormatError
from aoisearch.types import BoolArray, FloatArray

#: A cell holds AoI when its ground truth exceeds this value (used for AoI fractions in reports).
AOI_THRESHOLD = 0.5


@dataclass(frozen=True)
class AoiMap:
    """A ground-truth AoI grid and the detector grid the drone sees over it.

    Attributes:
        truth: (H, W) float32 in [0, 1], the probability a perfect classifier would give per cell;
            every metric is computed against it.
        detector: (H, W) float32 in [0, 1], what the drone's detector reports per cell (noisy for
            generated maps, equal to ``truth`` for imported imagery); the only thing an agent sees.
        meta: JSON-able description: ``source``, ``name`` and, as they apply, ``rule``, ``window``,
            ``grid``, ``generator`` (the parameters), ``seed``; where the map lies on the ground,
            ``crs``, ``geotransform`` and ``cell_size_m`` (read with :func:`map_georef`).
        nofly: (H, W) bool, the cells a drone may not enter (no-fly zones, obstacles), or None for
            none. The camera still images the ground of a zone from outside it.

    Treat the arrays as read-only: maps are shared between missions.

    Raises:
        MapFormatError: an array is not 2-D float32, the shapes differ, a value is NaN/inf or
            outside [0, 1], or ``meta`` is not a JSON-able dict.
    """

    truth: FloatArray
    detector: FloatArray
    meta: dict[str, Any] = field(default_factory=dict)
    nofly: BoolArray | None = None

    def __post_init__(self) -> None:
        for name in ("truth", "detector"):
            _check_grid(name, getattr(self, name))
        if self.nofly is not None:
            _check_nofly(self.nofly, self.truth.shape)
        if self.truth.shape != self.detector.shape:
            raise MapFormatError(
                f"truth has shape {self.truth.shape} but detector has shape "
                f"{self.detector.shape}; both grids must have the same (H, W)"
            )
        if not isinstance(self.meta, dict):
            raise MapFormatError(f"meta must be a dict, got {type(self.meta).__name__}")
        try:
            json.dumps(self.meta)
        except (TypeError, ValueError) as exc:
            raise MapFormatError(f"meta must be JSON-serialisable: {exc}") from exc

    @property
    def height(self) -> int:
        """Number of rows H."""
        return int(self.truth.shape[0])

    @property
    def width(self) -> int:
        """Number of columns W."""
        return int(self.truth.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W)."""
        return (self.height, self.width)

    def aoi_fraction(self, threshold: float = AOI_THRESHOLD) -> float:
        """Fraction of cells whose ground truth exceeds ``threshold``."""
        return float(np.mean(self.truth > threshold))


def _check_grid(name: str, array: Any) -> None:
    if not isinstance(array, np.ndarray):
        raise MapFormatError(f"{name} must be a numpy array, got {type(array).__name__}")
    if array.ndim != 2 or min(array.shape) < 1:
        raise MapFormatError(f"{name} must be a non-empty 2-D (H, W) grid, got shape {array.shape}")
    if array.dtype != np.float32:
        raise MapFormatError(
            f"{name} must have dtype float32, got {array.dtype}; convert with .astype(np.float32)"
        )
    finite = np.isfinite(array)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        raise MapFormatError(
            f"{name} holds {int((~finite).sum())} NaN/inf value(s), first at cell "
            f"{tuple(int(i) for i in bad)}; values must be finite in [0, 1]"
        )
    low, high = float(array.min()), float(array.max())
    if low < 0.0 or high > 1.0:
        raise MapFormatError(
            f"{name} holds values out of range: min {low:g}, max {high:g}; expected [0, 1]"
        )


def _check_nofly(nofly: Any, shape: tuple[int, ...]) -> None:
    if not isinstance(nofly, np.ndarray) or nofly.dtype != np.bool_:
        got = type(nofly).__name__ if not isinstance(nofly, np.ndarray) else nofly.dtype
        raise MapFormatError(f"nofly must be a bool numpy array (True: no-fly), got {got}")
    if nofly.shape != shape:
        raise MapFormatError(
            f"nofly has shape {nofly.shape} but the map is {shape}; both grids must be (H, W)"
        )


def stack_maps(maps: Sequence[AoiMap]) -> tuple[FloatArray, FloatArray]:
    """Stack maps of one shape into batched (B, H, W) truth and detector arrays.

    Raises:
        MapFormatError: ``maps`` is empty or the shapes differ.
    """
    if not maps:
        raise MapFormatError("cannot stack an empty list of maps")
    shapes = sorted({m.shape for m in maps})
    if len(shapes) > 1:
        raise MapFormatError(f"maps have different shapes {shapes}; a batch needs one (H, W)")
    truth = np.stack([m.truth for m in maps]).astype(np.float32, copy=False)
    detector = np.stack([m.detector for m in maps]).astype(np.float32, copy=False)
    return truth, detector


@dataclass(frozen=True)
class MapGeoref:
    """Where a map lies: its CRS, the affine transform of its cells and their size on the ground.

    ``geotransform`` is rasterio's affine ``(a, b, c, d, e, f)`` from cell-edge coordinates
    (col, row) — (0, 0) is the top-left corner of cell (0, 0), (W, H) the bottom-right corner of the
    map — to CRS coordinates: ``x = a·col + b·row + c``, ``y = d·col + e·row + f``.
    """

    crs: str
    """The CRS as pyproj reads it: ``EPSG:xxxx``, a PROJ string or WKT."""
    geotransform: tuple[float, float, float, float, float, float]
    """Affine from cell-edge (col, row) to CRS (x, y)."""
    cell_size_m: tuple[float, float] | None
    """(row, col) side of a cell on the ground in metres, if known."""

    def cell_centres_xy(self, rows: Any, cols: Any) -> tuple[np.ndarray, np.ndarray]:
        """CRS (x, y) of cell coordinates (rows, cols): integers are centres, fractions between."""
        a, b, c, d, e, f = self.geotransform
        col = np.asarray(cols, dtype=np.float64) + 0.5
        row = np.asarray(rows, dtype=np.float64) + 0.5
        return a * col + b * row + c, d * col + e * row + f


def map_georef(meta: dict[str, Any]) -> MapGeoref | None:
    """The georeferencing a map's meta records, or None (generated maps, older files, photos).

    Raises:
        MapFormatError: the keys are there but malformed (the message names the key).
    """
    crs, transform = meta.get("crs"), meta.get("geotransform")
    if crs is None or transform is None:
        return None
    if not isinstance(crs, str) or not crs.strip():
        raise MapFormatError(f"meta crs must be a non-empty string (EPSG:xxxx or WKT), got {crs!r}")
    try:
        values = tuple(float(v) for v in transform)
    except (TypeError, ValueError):
        values = ()
    if (
        len(values) != 6
        or not all(np.isfinite(values))
        or values[0] * values[4] == values[1] * values[3]
    ):
        raise MapFormatError(
            f"meta geotransform must be six finite numbers a, b, c, d, e, f of an invertible "
            f"affine, got {transform!r}"
        )
    size = meta.get("cell_size_m")
    cell: tuple[float, float] | None = None
    if size is not None:
        try:
            cell = (float(size[0]), float(size[1]))
            ok = len(size) == 2 and min(cell) > 0 and all(np.isfinite(cell))
        except (TypeError, ValueError, IndexError):
            ok = False
        if not ok:
            raise MapFormatError(f"meta cell_size_m must be two positive metres, got {size!r}")
    return MapGeoref(crs=crs, geotransform=values, cell_size_m=cell)  # type: ignore[arg-type]
