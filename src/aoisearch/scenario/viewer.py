"""Pictures of maps: truth and detector side by side (matplotlib, Agg, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aoisearch.errors import ConfigError
from aoisearch.scenario.types import AoiMap

#: Picture formats :func:`render_map` writes.
FORMATS: tuple[str, ...] = (".png", ".pdf", ".svg")


def render_map(aoi_map: AoiMap, out: str | Path, *, dpi: int = 120) -> Path:
    """Write ``truth`` and ``detector`` side by side with one shared colour bar over [0, 1].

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
    for ax, (_, grid, title) in zip(axes, panels, strict=True):
        images.append(ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="magma", interpolation="nearest"))
        if aoi_map.nofly is not None and aoi_map.nofly.any():  # zones: cyan, outlined
            ax.imshow(np.ma.masked_where(~aoi_map.nofly, aoi_map.nofly), cmap=_ZONE, alpha=0.45,
                      vmin=0, vmax=1, interpolation="nearest")  # fmt: skip
            ax.contour(aoi_map.nofly.astype(float), levels=[0.5], colors="cyan", linewidths=0.8)
            title += f", no-fly {100 * aoi_map.nofly.mean():.1f} %"
        ax.set_title(title)
        ax.set_xlabel("column")
        ax.set_ylabel("row")
    figure.colorbar(images[0], ax=list(axes), label="AoI probability", shrink=0.9)
    name = aoi_map.meta.get("name", "map")
    source = aoi_map.meta.get("source", "?")
    figure.suptitle(f"{name} ({source}, {aoi_map.height} x {aoi_map.width})")
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=dpi)
    return out
