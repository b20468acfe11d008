"""The report's figures, drawn with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot is imported: no display is needed

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

MAX_CURVE_POINTS = 1500
"""Curves are thinned to at most this many steps: enough for the eye, small PNGs."""

# flown once, twice, three times or more: darker where flown more often (paper Fig. 4)
_PATH_CMAP = ListedColormap(["#8c8cff", "#3a3aa8", "#0b0b40"])


def thinned_steps(num_steps: int) -> np.ndarray:
    """The steps a figure draws of a curve of ``num_steps`` (at most :data:`MAX_CURVE_POINTS`)."""
    stride = max(1, -(-num_steps // MAX_CURVE_POINTS))
    idx = np.arange(0, num_steps, stride)
    return idx if idx[-1] == num_steps - 1 else np.append(idx, num_steps - 1)


def plot_curves(
    curves: Mapping[str, np.ndarray],
    labels: Mapping[str, str],
    path: str | Path,
    *,
    ylabel: str,
    title: str,
) -> Path:
    """Mean curve over missions with a +-1 std band, one line per method.

    Args:
        curves: method -> (n, T+1) per-step curves.
        labels: method -> name shown in the legend.
        path: the PNG to write.
        ylabel: the y-axis label.
        title: the figure title.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=110)
    for method, values in curves.items():
        idx = thinned_steps(values.shape[1])
        mean = values[:, idx].mean(axis=0)
        std = values[:, idx].std(axis=0)
        (line,) = ax.plot(idx, mean, label=labels.get(method, method), lw=1.6)
        ax.fill_between(idx, mean - std, mean + std, color=line.get_color(), alpha=0.18, lw=0)
    ax.set_xlabel("step")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlim(0, max(v.shape[1] - 1 for v in curves.values()))
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_sample_paths(
    truth: np.ndarray,
    visits: Mapping[str, np.ndarray],
    labels: Mapping[str, str],
    methods: Sequence[str],
    path: str | Path,
) -> Path:
    """Each method's path over the same mission, drawn on the ground-truth AoI map.

    Cells flown once are light, twice darker, three times or more darkest (the paper's Fig. 4).
    """
    shown = [m for m in methods if m in visits]
    cols = min(3, max(len(shown), 1))
    rows = -(-max(len(shown), 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.7 * rows), dpi=110, squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for ax, method in zip(axes.ravel(), shown, strict=False):
        v = visits[method].astype(np.int64)
        ax.imshow(truth, cmap="Reds", vmin=0.0, vmax=1.0, interpolation="nearest")
        level = np.ma.masked_equal(np.minimum(v, 3), 0)
        ax.imshow(level, cmap=_PATH_CMAP, vmin=0.5, vmax=3.5, interpolation="nearest", alpha=0.85)
        flown = int((v > 0).sum())
        again = int((v > 1).sum())
        ax.set_title(f"{labels.get(method, method)}\n{flown} cells flown, {again} more than once",
                     fontsize=8)  # fmt: skip
        ax.set_axis_on()
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Sample path of mission 0 (red: ground-truth AoI)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
