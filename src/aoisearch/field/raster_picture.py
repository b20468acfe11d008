"""Mission paths over a georeferenced photo of any size, drawn on the map's CRS axes.

The photo is read once, decimated to at most ``max_px`` pixels a side (GDAL picks an overview
where the file has them), so a 10⁹-pixel orthomosaic costs no more than a small one. Paths are
drawn through their turning points at cell centres (the map's geotransform), the never-imaged
ground dimmed, and the truth's cells outlined when asked.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.errors import FieldError
from aoisearch.field.flightplan import merge_path
from aoisearch.field.picture import imaged_cells
from aoisearch.scenario.types import AoiMap, map_georef

_COLOURS = ("#ffd21f", "#2ee6ff", "#ff4fd8", "#7dff5a")


def read_preview(image: str | Path, max_px: int = 1600) -> tuple[np.ndarray, tuple[float, ...]]:
    """(h, w, 3) uint8 RGB of the whole photo at most ``max_px`` a side, and its CRS extent
    (left, right, bottom, top)."""
    import rasterio

    from aoisearch.scenario import raster

    with raster.open_raster(image) as (dataset, info):
        if info.transform is None:
            raise FieldError(f"{str(image)!r} is not georeferenced: no CRS axes to draw it on")
        scale = max(info.height, info.width) / max_px
        shape = (
            max(1, round(info.height / max(scale, 1))),
            max(1, round(info.width / max(scale, 1))),
        )
        window = rasterio.windows.Window(0, 0, info.width, info.height)
        rgb, valid = raster.read_rgb_window(dataset, info, window, out_shape=shape)
    a, _, c, _, e, f = info.transform
    extent = (c, c + a * info.width, f + e * info.height, f)
    picture = np.moveaxis(np.asarray(rgb), 0, -1)
    if valid is not None:
        picture = np.where(valid[..., None], picture, 255).astype(np.uint8)
    return picture, extent


def plot_paths_over_photo(
    image: str | Path,
    aoi_map: AoiMap,
    paths: Mapping[str, ArrayLike],
    out: str | Path,
    *,
    half_size: int = 2,
    title: str = "",
    show_truth: bool = True,
    dpi: int = 110,
) -> Path:
    """Draw each named path (cells) over the photo; panels side by side, one per path.

    Raises:
        FieldError: the map or the photo does not know where it lies.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    georef = map_georef(aoi_map.meta)
    if georef is None or georef.geotransform[1] != 0 or georef.geotransform[3] != 0:
        raise FieldError("the map needs a north-up CRS grid (crs and geotransform in its meta)")
    picture, extent = read_preview(image)
    a, _, c, _, e, f = georef.geotransform
    height, width = aoi_map.shape
    grid_extent = (c, c + a * width, f + e * height, f)
    aspect_ratio = (extent[1] - extent[0]) / (extent[3] - extent[2])
    panels = max(1, len(paths))
    figure = Figure(
        figsize=(6.4 * aspect_ratio / 2 + 0.8, 3.6 * panels + 0.6), layout="constrained"
    )
    FigureCanvasAgg(figure)
    axes = np.atleast_1d(figure.subplots(panels, 1))
    for k, (ax, (name, path)) in enumerate(zip(axes, paths.items(), strict=False)):
        cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        ax.imshow(picture, extent=extent, interpolation="bilinear")
        unseen = ~imaged_cells(cells, aoi_map.shape, half_size)
        shade = np.zeros((height, width, 4), dtype=np.float32)
        shade[unseen, 3] = 0.45
        ax.imshow(shade, extent=grid_extent, interpolation="nearest")
        if show_truth:
            ax.contour(
                np.linspace(grid_extent[0], grid_extent[1], width),
                np.linspace(grid_extent[3], grid_extent[2], height),
                aoi_map.truth,
                levels=[0.5],
                colors="#ff3b30",
                linewidths=0.5,
            )
        turns = merge_path(cells)
        x, y = georef.cell_centres_xy(turns[:, 0], turns[:, 1])
        colour = _COLOURS[k % len(_COLOURS)]
        ax.plot(x, y, color=colour, linewidth=0.9)
        ax.plot(x[:1], y[:1], "o", color=colour, markersize=5, markeredgecolor="black")
        ax.set_title(name, fontsize=10)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_xlabel(f"easting ({georef.crs}, m)")
        ax.set_ylabel("northing (m)")
        ax.ticklabel_format(useOffset=False, style="plain")
    if title:
        figure.suptitle(title, fontsize=11)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=dpi)
    return out
