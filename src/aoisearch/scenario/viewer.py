"""Pictures of maps: truth and detector side by side (matplotlib, Agg, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aoisearch.errors import ConfigError
from aoisearch.scenario.types import AoiMap, map_georef

#: Picture formats :func:`render_map` writes.
FORMATS: tuple[str, ...] = (".png", ".pdf", ".svg")


def render_map(aoi_map: AoiMap, out: str | Path, *, dpi: int = 120) -> Path:
    """Write ``truth`` and ``detector`` side by side with one shared colour bar over [0, 1].

    A map that knows where it lies (a north-up geotransform in its meta) is drawn on its CRS's
    axes, in metres or degrees; any other map on rows and columns.
    No-fly zones, if the map has any, are drawn over both in translucent cyan with an outline.

    Raises:
        ConfigError: ``out`` does not end in .png, .pdf or .svg.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    _ZONE = ListedColormap(["cyan"])

    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out must end in one of {', '.join(FORMATS)}, got {str(out)!r}")
    # A bare Figure with its own Agg canvas: no pyplot state, no display, safe in threads.
    figure = Figure(figsize=(10.5, 4.8), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, 2)
    images = []
    panels = (
        ("truth", aoi_map.truth, f"truth (AoI cells {100 * aoi_map.aoi_fraction():.1f} %)"),
        ("detector", aoi_map.detector, "detector (what the drone sees)"),
    )
    extent, labels = _ground_axes(aoi_map)
    for ax, (_, grid, title) in zip(axes, panels, strict=True):
        images.append(
            ax.imshow(
                grid, vmin=0.0, vmax=1.0, cmap="magma", interpolation="nearest", extent=extent
            )
        )
        if aoi_map.nofly is not None and aoi_map.nofly.any():  # zones: cyan, outlined
            zones = np.ma.masked_where(~aoi_map.nofly, aoi_map.nofly)
            ax.imshow(zones, cmap=_ZONE, alpha=0.45, vmin=0, vmax=1, interpolation="nearest",
                      extent=extent)  # fmt: skip
            ax.contour(aoi_map.nofly.astype(float), levels=[0.5], colors="cyan",
                       linewidths=0.8, extent=extent, origin="upper")  # fmt: skip
            title += f", no-fly {100 * aoi_map.nofly.mean():.1f} %"
        ax.set_title(title)
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
    figure.colorbar(images[0], ax=list(axes), label="AoI probability", shrink=0.9)
    name = aoi_map.meta.get("name", "map")
    source = aoi_map.meta.get("source", "?")
    figure.suptitle(f"{name} ({source}, {aoi_map.height} x {aoi_map.width})")
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=dpi)
    return out


def _ground_axes(aoi_map: AoiMap) -> tuple[tuple[float, ...] | None, tuple[str, str]]:
    """imshow's extent and the axis labels: CRS coordinates when known and north-up."""
    georef = map_georef(aoi_map.meta)
    if georef is None or georef.geotransform[1] != 0 or georef.geotransform[3] != 0:
        return None, ("column", "row")
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    a, _, c, _, e, f = georef.geotransform
    try:
        crs = CRS.from_user_input(georef.crs)
        units = [axis.unit_name for axis in crs.axis_info[:2]] or ["?", "?"]
        name = crs.to_string() if crs.to_epsg() is not None else crs.name
    except CRSError:
        return None, ("column", "row")
    short = {"metre": "m", "degree": "°"}
    if crs.is_geographic:
        labels = (f"longitude ({short.get(units[-1], units[-1])})", "latitude (°)")
    else:
        unit = short.get(units[0], units[0])
        labels = (f"easting ({unit}, {name})", f"northing ({unit})")
    extent = (c, c + a * aoi_map.width, f + e * aoi_map.height, f)
    return extent, labels
