"""Map segmentation into regions and the information-gain region selector (paper Eq. 5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aoisearch.errors import ConfigError
from aoisearch.sim.config import SelectorConfig
from aoisearch.types import Float64Array, Int32Array, IntArray


@dataclass(frozen=True)
class Segmentation:
    """A regular grid of regions over an H x W map (``numpy.array_split`` boundaries)."""

    region_id: Int32Array  # (H, W) region index of every cell, row-major over the region grid
    row_edges: IntArray  # (region_rows + 1,) first row of each region, then H
    col_edges: IntArray  # (region_cols + 1,) first column of each region, then W
    centroids: Float64Array  # (N, 2) centroid (row, col) of each region
    num_cells: IntArray  # (N,) cells in each region

    @property
    def num_regions(self) -> int:
        """N, the number of regions."""
        return int(self.num_cells.shape[0])

    def bounds(self, region: int) -> tuple[int, int, int, int]:
        """(row0, row1, col0, col1), half-open, of one region."""
        num_cols = self.col_edges.shape[0] - 1
        i, j = divmod(int(region), num_cols)
        return (
            int(self.row_edges[i]),
            int(self.row_edges[i + 1]),
            int(self.col_edges[j]),
            int(self.col_edges[j + 1]),
        )


def _edges(size: int, parts: int) -> IntArray:
    base, extra = divmod(size, parts)
    lengths = np.full(parts, base, dtype=np.int64)
    lengths[:extra] += 1
    return np.concatenate([[0], np.cumsum(lengths)])


def segment(height: int, width: int, region_rows: int, region_cols: int) -> Segmentation:
    """Cut an H x W map into ``region_rows x region_cols`` regions."""
    if region_rows > height or region_cols > width:
        raise ConfigError(
            f"a {region_rows} x {region_cols} region grid does not fit a {height} x {width} map; "
            "use at most one region per row and column of cells"
        )
    row_edges = _edges(height, region_rows)
    col_edges = _edges(width, region_cols)
    row_of = np.repeat(np.arange(region_rows), np.diff(row_edges))
    col_of = np.repeat(np.arange(region_cols), np.diff(col_edges))
    region_id = (row_of[:, None] * region_cols + col_of[None, :]).astype(np.int32)
    row_mid = (row_edges[:-1] + row_edges[1:] - 1) / 2.0
    col_mid = (col_edges[:-1] + col_edges[1:] - 1) / 2.0
    centroids = np.stack(
        [np.repeat(row_mid, region_cols), np.tile(col_mid, region_rows)], axis=1
    ).astype(np.float64)
    num_cells = np.bincount(region_id.ravel(), minlength=region_rows * region_cols)
    return Segmentation(region_id, row_edges, col_edges, centroids, num_cells.astype(np.int64))


def region_features(
    region_flown: IntArray,
    region_aoi_seen: IntArray,
    num_cells: IntArray,
    centroids: Float64Array,
    pos: IntArray,
) -> tuple[Float64Array, Float64Array, Float64Array]:
    """alpha, beta, zeta of every region for every mission (BRIEF §2-§3).

    Args:
        region_flown: (B, N) cells of each region the drone has stood on.
        region_aoi_seen: (B, N) imaged cells of each region whose detector value was AoI.
        num_cells: (N,) cells per region.
        centroids: (N, 2) region centroids (row, col).
        pos: (B, 2) drone cells (row, col).

    Returns:
        alpha (B, N): fraction of the region flown over; beta (B, N): AoI cells seen per flown
        cell (0 where nothing was flown); zeta (B, N): Euclidean distance to the centroid in cells.
    """
    flown = region_flown.astype(np.float64)
    alpha = flown / num_cells[None, :]
    beta = region_aoi_seen / np.maximum(flown, 1.0)
    delta = pos[:, None, :].astype(np.float64) - centroids[None, :, :]
    zeta = np.sqrt((delta**2).sum(axis=-1))
    return alpha, beta, zeta


def measured_features(
    config: SelectorConfig,
    alpha: Float64Array,
    beta: Float64Array,
    region_imaged: IntArray,
    region_aoi_seen: IntArray,
    num_cells: IntArray,
) -> tuple[Float64Array, Float64Array]:
    """alpha and beta as ``config`` measures them (the paper's pass through unchanged).

    'imaged' alpha is the fraction of the region ever inside the footprint; 'remaining' beta is
    the AoI density seen in the region (AoI cells per imaged cell) times the unimaged fraction:
    how much AoI the region may still hide, as far as the drone can tell.
    """
    imaged = region_imaged / num_cells[None, :].astype(np.float64)
    if config.coverage_measure == "imaged":
        alpha = imaged
    if config.aoi_measure == "remaining":
        density = region_aoi_seen / np.maximum(region_imaged, 1).astype(np.float64)
        beta = density * (1.0 - imaged)
    return alpha, beta


def region_scores(
    alpha: Float64Array,
    beta: Float64Array,
    zeta: Float64Array,
    current_region: IntArray,
    config: SelectorConfig,
) -> Float64Array:
    """The selector's score of every region (B, N): omega1 alpha + omega2 beta + omega3 zeta."""
    scores = (
        config.coverage_weight * alpha + config.aoi_weight * beta + config.distance_weight * zeta
    )
    rows = np.arange(scores.shape[0])
    scores[rows, current_region] += config.current_region_weight
    return scores
