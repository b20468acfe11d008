"""Real imagery as a world: an aerial photo cut into cells, seen through the camera detector.

An :class:`ImageryScene` crops an RGB photo (or the pixels of an orthomosaic) to a whole number of
``cell_px``-pixel cells and builds the :class:`~aoisearch.scenario.AoiMap` the batched
:class:`~aoisearch.sim.World` flies unchanged:

- ``detector`` grid: the :class:`~aoisearch.field.detector.CameraDetector` applied to the whole
  photo with one sub-cell per map cell (the fraction of each cell's pixels passing the HSV rule,
  through the detector's sigmoid if it has one). Because every cell has exactly ``cell_px`` pixels,
  the footprint values the drone gets at cell (r, c) — ``detector.detect(scene.frame_at(r, c))``,
  the crop of the photo under its (2s+1) × (2s+1) footprint — equal ``detector[r-s:r+s+1,
  c-s:c+s+1]`` exactly: the simulator's view *is* the camera's view.
- ``truth`` grid: the raw (uncalibrated) pixel fraction of ``truth_detector``'s rule, by default the
  detector's own rule (the colour rule is the "perfect classifier" of the scene); give a stricter
  detector to score against a stricter rule.

Georeferencing is given, not read: pass the photo's ground resolution (``metres_per_px``) and
:meth:`ImageryScene.georeference` builds the :class:`~aoisearch.field.geo.GeoReference` of the grid
(GeoTIFF tags are not parsed; rasterio is not a dependency of ``aoisearch[field]``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aoisearch.config import check_int, check_range
from aoisearch.errors import ConfigError, FieldError
from aoisearch.field.detector import CameraDetector
from aoisearch.field.geo import GeoReference
from aoisearch.scenario.imagery import load_rgb
from aoisearch.scenario.types import AoiMap
from aoisearch.sim.flight import allowed_box


def cell_px_for_footprint(footprint_m: float, metres_per_px: float, footprint_cells: int) -> int:
    """Pixels per cell so that ``footprint_cells`` cells span ``footprint_m`` metres on the ground.

    For the Haiti photo (≈ 0.08 m/px) and the paper's 10 m footprint of 5 cells: 25 px (2 m cells).
    """
    check_range("cell_px_for_footprint", "footprint_m", footprint_m, 0.0, None, low_open=True)
    check_range("cell_px_for_footprint", "metres_per_px", metres_per_px, 0.0, None, low_open=True)
    return max(1, round(footprint_m / footprint_cells / metres_per_px))


@dataclass(frozen=True, eq=False)
class ImageryScene:
    """A photo cut into whole cells, with the detector that sees it.

    Attributes:
        image: (H·cell_px, W·cell_px, 3) uint8 RGB, the photo cropped (centred) to whole cells.
        cell_px: pixels per cell side.
        detector: the camera detector; its ``footprint_cells`` is the world's 2s+1.
        truth_detector: the rule of the ground truth; None = the detector's own rule.
        name: a label for the map's meta.
        metres_per_px: ground resolution of the photo, if known.
        crop_offset_px: (y, x) of the cropped image's top-left pixel in the original photo.
    """

    image: NDArray[np.uint8]
    cell_px: int
    detector: CameraDetector
    truth_detector: CameraDetector | None = None
    name: str = "imagery"
    metres_per_px: float | None = None
    crop_offset_px: tuple[int, int] = (0, 0)

    @classmethod
    def from_array(
        cls,
        rgb: NDArray[np.uint8],
        cell_px: int,
        detector: CameraDetector | None = None,
        **kwargs: Any,
    ) -> ImageryScene:
        """Crop an (h, w, 3) uint8 RGB photo to whole cells (centred) and wrap it.

        Args:
            rgb: the photo.
            cell_px: pixels per cell side.
            detector: the camera detector; default :meth:`CameraDetector.blue_tarp`.
            **kwargs: ``truth_detector``, ``name``, ``metres_per_px``.

        Raises:
            ConfigError: not uint8 RGB, ``cell_px`` not a positive integer, or a photo smaller
                than the camera footprint.
        """
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ConfigError(f"a scene needs (h, w, 3) uint8 RGB, got {rgb.dtype} {rgb.shape}")
        check_int("ImageryScene", "cell_px", cell_px, 1)
        detector = detector if detector is not None else CameraDetector.blue_tarp()
        rows, cols = rgb.shape[0] // cell_px, rgb.shape[1] // cell_px
        n = detector.footprint_cells
        if rows < n or cols < n:
            raise ConfigError(
                f"a {rgb.shape[0]} x {rgb.shape[1]} px photo with cell_px = {cell_px} gives "
                f"{rows} x {cols} cells, fewer than the {n} x {n} footprint; use a smaller cell_px"
            )
        y0 = (rgb.shape[0] - rows * cell_px) // 2
        x0 = (rgb.shape[1] - cols * cell_px) // 2
        image = np.ascontiguousarray(rgb[y0 : y0 + rows * cell_px, x0 : x0 + cols * cell_px])
        image.setflags(write=False)
        return cls(image, cell_px, detector, crop_offset_px=(y0, x0), **kwargs)

    @classmethod
    def from_file(
        cls, path: str | Path, cell_px: int, detector: CameraDetector | None = None, **kwargs: Any
    ) -> ImageryScene:
        """Read a photo (PNG/JPEG/TIFF pixels) and wrap it; see :meth:`from_array`.

        Raises:
            ImportFailedError: the file is missing or not an image.
        """
        kwargs.setdefault("name", Path(path).stem)
        return cls.from_array(load_rgb(path), cell_px, detector, **kwargs)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) cells."""
        return self.image.shape[0] // self.cell_px, self.image.shape[1] // self.cell_px

    @property
    def half_size(self) -> int:
        """s, the camera half size in cells."""
        return self.detector.footprint_cells // 2

    def aoi_map(self) -> AoiMap:
        """The map the World flies: detector grid from the camera detector, truth from the rule."""
        rows, cols = self.shape
        detector_grid = self.detector.grid(self.image, rows, cols)
        raw_rule = self.truth_detector if self.truth_detector is not None else self.detector
        raw_rule = dataclasses.replace(raw_rule, sigmoid=None)
        truth = raw_rule.grid(self.image, rows, cols)
        meta = {
            "source": "imagery",
            "name": self.name,
            "grid": [rows, cols],
            "cell_px": self.cell_px,
            "crop_offset_px": list(self.crop_offset_px),
            "metres_per_px": self.metres_per_px,
            "rule": {
                "kind": "hsv_box",
                "low": list(raw_rule.hsv_low),
                "high": list(raw_rule.hsv_high),
            },
            "detector": {
                "low": list(self.detector.hsv_low),
                "high": list(self.detector.hsv_high),
                "sigmoid": None if self.detector.sigmoid is None else list(self.detector.sigmoid),
            },
            "matched_pixel_fraction": raw_rule.pixel_fraction(self.image),
        }
        return AoiMap(truth=truth, detector=detector_grid, meta=meta)

    def pixel_box(self, row: int, col: int) -> tuple[int, int, int, int]:
        """(y0, y1, x0, x1) pixels of the camera footprint centred on cell (row, col).

        Raises:
            FieldError: the footprint would leave the photo.
        """
        s, (height, width) = self.half_size, self.shape
        r0, r1, c0, c1 = allowed_box(height, width, s)
        if not (r0 <= row <= r1 and c0 <= col <= c1):
            raise FieldError(
                f"cell ({row}, {col}) is too close to the edge of the {height} x {width} scene for "
                f"a {2 * s + 1} x {2 * s + 1} footprint; allowed rows {r0}..{r1}, cols {c0}..{c1}"
            )
        p = self.cell_px
        return (row - s) * p, (row + s + 1) * p, (col - s) * p, (col + s + 1) * p

    def frame_at(self, row: int, col: int) -> NDArray[np.uint8]:
        """The RGB crop of the photo under the camera footprint at cell (row, col)."""
        y0, y1, x0, x1 = self.pixel_box(row, col)
        return self.image[y0:y1, x0:x1]

    def georeference(
        self, origin_lat: float, origin_lon: float, heading_deg: float = 0.0
    ) -> GeoReference:
        """The grid's :class:`GeoReference` (cell (0, 0)'s centre at the origin).

        Raises:
            FieldError: the scene's ``metres_per_px`` is unknown.
        """
        if self.metres_per_px is None:
            raise FieldError(
                "the scene has no ground resolution; build it with metres_per_px= to georeference"
            )
        return GeoReference(
            origin_lat=origin_lat,
            origin_lon=origin_lon,
            cell_m=self.cell_px * self.metres_per_px,
            heading_deg=heading_deg,
        )
