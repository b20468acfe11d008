"""The camera detector: from a camera frame to the (2s+1)² detector values the policies consume.

A frame (the image of the camera footprint, or any crop of an aerial photo) is thresholded in HSV
with OpenCV (``cv2.cvtColor`` then ``cv2.inRange``, OpenCV's 8-bit scale: H 0–179, S and V 0–255,
bounds inclusive), cut into (2s+1) × (2s+1) sub-cells with ``numpy.array_split`` boundaries (the
first ``pixels % cells`` rows/columns of sub-cells are one pixel larger, as the scenario importer
cuts images) and each sub-cell's value is the fraction of its pixels that pass; optionally mapped
through a calibrated sigmoid ``1 / (1 + exp(-gain (f - midpoint)))``.

Frames are **RGB** by default (what Pillow and the imagery scenes give); set ``channels="bgr"``
for frames straight from ``cv2.VideoCapture``/``cv2.imread``.

The blue-tarp rule :data:`BLUE_TARP_HSV` was tuned on the packaged Haiti photo
(``haiti_2010_camp_a.jpg``, 831 × 636 px, ≈ 8 cm/px): it flags 1.47 % of the pixels; after a 5 × 5
closing its connected components of at least 150 px (≈ 1 m²) number 12, and each lies on one of the
15 blue or blue-patterned tarps counted by eye (13 of the 15 are hit; the two pale, sun-bleached
ones are missed, and two adjacent tarps merge into one component). The wider box of
:data:`aoisearch.scenario.imagery.BLUE_TARP_HSV_BOX` (V ≥ 50) flags 1.82 % but also takes the
shaded ground between the tarps, merging four of them into one blob; a field detector should report
tarp, not shade, hence V ≥ 80 here. See docs/field.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from aoisearch.config import check_int, check_range
from aoisearch.errors import ConfigError
from aoisearch.scenario.imagery import cell_fractions
from aoisearch.types import BoolArray, FloatArray

HsvTriple = tuple[int, int, int]

BLUE_TARP_HSV: tuple[HsvTriple, HsvTriple] = ((95, 50, 80), (130, 255, 255))
"""Inclusive OpenCV HSV box of blue tarps (hue 95–130, S ≥ 50, V ≥ 80); see the module notes."""

_HSV_TOPS = (179, 255, 255)


def _check_hsv(name: str, triple: HsvTriple) -> HsvTriple:
    try:
        values = tuple(int(v) for v in triple)
        ok = len(values) == 3 and all(float(v) == int(v) for v in triple)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ConfigError(f"CameraDetector.{name} must be an (H, S, V) triple, got {triple!r}")
    for value, top, channel in zip(values, _HSV_TOPS, "HSV", strict=True):
        if not 0 <= value <= top:
            raise ConfigError(
                f"CameraDetector.{name} {channel} = {value} is out of range; OpenCV's 8-bit HSV "
                f"allows {channel} in 0..{top}"
            )
    return values  # type: ignore[return-value]


@dataclass(frozen=True, kw_only=True)
class CameraDetector:
    """HSV thresholding of camera frames into per-sub-cell AoI fractions.

    Example:
        >>> detector = CameraDetector.blue_tarp()
        >>> values = detector.detect(frame)  # (5, 5) float32 in [0, 1]
    """

    hsv_low: HsvTriple = BLUE_TARP_HSV[0]
    """Inclusive lower (H, S, V) bound in OpenCV's scale (H 0–179)."""
    hsv_high: HsvTriple = BLUE_TARP_HSV[1]
    """Inclusive upper (H, S, V) bound; H, S and V must each be >= the lower bound."""
    footprint_cells: int = 5
    """2s+1: the frame is cut into this many sub-cells on a side (the camera footprint)."""
    sigmoid: tuple[float, float] | None = None
    """(gain, midpoint) of a calibrated sigmoid applied to the fractions; None keeps fractions."""
    channels: Literal["rgb", "bgr"] = "rgb"
    """Channel order of the frames given to :meth:`detect` and :meth:`mask`."""

    def __post_init__(self) -> None:
        low = _check_hsv("hsv_low", self.hsv_low)
        high = _check_hsv("hsv_high", self.hsv_high)
        object.__setattr__(self, "hsv_low", low)
        object.__setattr__(self, "hsv_high", high)
        for channel, lo, hi in zip("HSV", low, high, strict=True):
            if lo > hi:
                raise ConfigError(
                    f"CameraDetector HSV box is empty: low {channel} = {lo} exceeds high "
                    f"{channel} = {hi}; give hsv_low <= hsv_high on every channel"
                )
        check_int("CameraDetector", "footprint_cells", self.footprint_cells, 1, 101)
        if self.footprint_cells % 2 != 1:
            raise ConfigError(
                f"CameraDetector.footprint_cells must be odd (2s+1), got {self.footprint_cells}"
            )
        if self.sigmoid is not None:
            if len(self.sigmoid) != 2:
                raise ConfigError(
                    f"CameraDetector.sigmoid must be (gain, midpoint) or None, got {self.sigmoid!r}"
                )
            check_range("CameraDetector", "sigmoid gain", self.sigmoid[0], 0.0, None, low_open=True)
            check_range("CameraDetector", "sigmoid midpoint", self.sigmoid[1], 0.0, 1.0)
        if self.channels not in ("rgb", "bgr"):
            raise ConfigError(
                f"CameraDetector.channels = {self.channels!r} is not allowed; choose rgb or bgr"
            )

    @classmethod
    def blue_tarp(
        cls,
        footprint_cells: int = 5,
        *,
        sigmoid: tuple[float, float] | None = None,
        channels: Literal["rgb", "bgr"] = "rgb",
    ) -> CameraDetector:
        """The tuned blue-tarp rule :data:`BLUE_TARP_HSV` for a footprint of that many cells."""
        low, high = BLUE_TARP_HSV
        return cls(
            hsv_low=low,
            hsv_high=high,
            footprint_cells=footprint_cells,
            sigmoid=sigmoid,
            channels=channels,
        )

    def mask(self, frame: NDArray[np.uint8]) -> BoolArray:
        """(h, w) bool: the pixels of an (h, w, 3) uint8 frame that pass the HSV rule.

        Raises:
            ConfigError: the frame is not an (h, w, 3) uint8 array.
        """
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ConfigError(
                f"a camera frame must be an (h, w, 3) uint8 {self.channels.upper()} array, got "
                f"{frame.dtype} of shape {frame.shape}"
            )
        code = cv2.COLOR_RGB2HSV if self.channels == "rgb" else cv2.COLOR_BGR2HSV
        hsv = cv2.cvtColor(np.ascontiguousarray(frame), code)
        passed = cv2.inRange(
            hsv, np.array(self.hsv_low, np.uint8), np.array(self.hsv_high, np.uint8)
        )
        return passed > 0

    def calibrate(self, fractions: FloatArray) -> FloatArray:
        """Map raw pixel fractions through the sigmoid (identity when ``sigmoid`` is None)."""
        if self.sigmoid is None:
            return fractions.astype(np.float32, copy=False)
        gain, midpoint = self.sigmoid
        return (1.0 / (1.0 + np.exp(-gain * (fractions - midpoint)))).astype(np.float32)

    def grid(self, frame: NDArray[np.uint8], rows: int, cols: int) -> FloatArray:
        """(rows, cols) float32: the (calibrated) fraction of passing pixels of each cell.

        Raises:
            ConfigError: the frame is not (h, w, 3) uint8.
            ImportFailedError: the frame has fewer pixels than cells along an axis.
        """
        return self.calibrate(cell_fractions(self.mask(frame), (rows, cols)))

    def detect(self, frame: NDArray[np.uint8]) -> FloatArray:
        """(2s+1, 2s+1) float32 detector values of a footprint frame (row 0 = the frame's top)."""
        n = self.footprint_cells
        return self.grid(frame, n, n)

    def pixel_fraction(self, frame: NDArray[np.uint8]) -> float:
        """Fraction of all the frame's pixels that pass the rule."""
        return float(self.mask(frame).mean())
