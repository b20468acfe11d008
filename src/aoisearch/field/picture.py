"""The sample-path picture of a mission over a real scene: the path over the photo, imaged area lit.

Matplotlib is imported inside :func:`plot_mission` (Agg backend), so importing ``aoisearch.field``
stays light.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.field.flightplan import merge_path
from aoisearch.field.imagery_world import ImageryScene
from aoisearch.types import BoolArray


def imaged_cells(path: ArrayLike, shape: tuple[int, int], half_size: int) -> BoolArray:
    """(H, W) bool: the cells ever inside the (2s+1)² footprint along ``path``."""
    seen = np.zeros(shape, dtype=bool)
    for r, c in np.asarray(path, dtype=np.int64).reshape(-1, 2):
        seen[
            max(r - half_size, 0) : r + half_size + 1, max(c - half_size, 0) : c + half_size + 1
        ] = True
    return seen


def plot_mission(
    scene: ImageryScene,
    path: ArrayLike,
    out: str | Path,
    *,
    title: str = "",
    subtitle: str = "",
    dpi: int = 110,
) -> Path:
    """Draw ``path`` (cells) over the scene's photo, the never-imaged area dimmed, and save a PNG.

    Args:
        scene: the imagery scene the mission flew.
        path: (T, 2) cells flown, the start included.
        out: the PNG to write (parent folders are created).
        title: figure title.
        subtitle: a second line (method, steps, coverage).
        dpi: resolution of the PNG.

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    p = scene.cell_px
    seen = imaged_cells(cells, scene.shape, scene.half_size)
    lit = np.repeat(np.repeat(seen, p, axis=0), p, axis=1)
    shown = scene.image.astype(np.float32) / 255.0
    shown[~lit] *= 0.35  # dim what the camera never saw
    tarps = scene.detector.mask(scene.image)

    height_px, width_px = scene.image.shape[:2]
    fig, ax = plt.subplots(figsize=(8.0, 8.0 * height_px / width_px + 0.6))
    ax.imshow(shown, interpolation="bilinear")
    overlay = np.zeros((height_px, width_px, 4), dtype=np.float32)
    overlay[tarps] = (1.0, 0.2, 0.0, 0.55)  # what the detector flags, in orange
    ax.imshow(overlay, interpolation="nearest")
    centres = cells * p + (p - 1) / 2.0
    ax.plot(centres[:, 1], centres[:, 0], color="white", lw=2.6, alpha=0.9)
    ax.plot(centres[:, 1], centres[:, 0], color="#1f77ff", lw=1.4)
    turns = merge_path(cells) * p + (p - 1) / 2.0
    ax.scatter(turns[:, 1], turns[:, 0], s=9, color="#1f77ff", zorder=3)
    s = scene.half_size
    r0, c0 = cells[0]
    ax.add_patch(
        plt.Rectangle(
            ((c0 - s) * p - 0.5, (r0 - s) * p - 0.5),
            (2 * s + 1) * p,
            (2 * s + 1) * p,
            fill=False,
            ec="yellow",
            lw=1.5,
        )
    )
    ax.scatter([centres[0, 1]], [centres[0, 0]], s=70, marker="o", color="yellow", zorder=4)
    ax.scatter([centres[-1, 1]], [centres[-1, 0]], s=90, marker="X", color="red", zorder=4)
    if scene.metres_per_px:
        bar_px = 10.0 / scene.metres_per_px  # a 10 m scale bar, bottom right
        x1, y = width_px - 0.03 * width_px, height_px - 0.04 * height_px
        ax.plot([x1 - bar_px, x1], [y, y], color="white", lw=3)
        ax.text(x1 - bar_px / 2, y - 0.015 * height_px, "10 m", color="white", ha="center")
    handles = [
        plt.Line2D([], [], color="#1f77ff", lw=1.6, marker=".", label="path (dots: waypoints)"),
        plt.Line2D([], [], color="yellow", marker="s", ls="", mfc="none", label="start footprint"),
        plt.Line2D([], [], color="red", marker="X", ls="", label="end"),
        plt.Line2D([], [], color=(1.0, 0.2, 0.0), marker="s", ls="", label="detector: tarp px"),
        plt.Line2D([], [], color="0.3", marker="s", ls="", label="never imaged (dimmed)"),
    ]
    ax.legend(handles=handles, loc="lower left", fontsize=7, framealpha=0.8)
    ax.set_axis_off()
    ax.set_title(title + (f"\n{subtitle}" if subtitle else ""), fontsize=10)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
