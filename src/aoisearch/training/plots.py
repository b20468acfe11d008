"""Training curves as PNG (the paper's Fig. 5): held-out evaluation metrics against env steps."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from aoisearch.training.logger import read_scalars

_TITLES = {
    "navigate": "Target-directed navigation (pi_n)",
    "exploit": "AoI exploitation (pi_r)",
}
_LABELS = {
    "eval/episode_return": "episode return (held-out maps)",
    "eval/success_rate": "region reached within kappa_1",
    "eval/episode_aoi_mass": "AoI mass imaged per episode",
    "train/episode_return": "episode return (training)",
}
DEFAULT_TAGS: dict[str, tuple[str, ...]] = {
    "navigate": ("eval/success_rate", "eval/episode_aoi_mass", "eval/episode_return"),
    "exploit": ("eval/episode_aoi_mass", "eval/episode_return"),
}


def plot_training_curves(
    runs: Mapping[str, str | Path],
    out: str | Path,
    task: str,
    tags: Sequence[str] | None = None,
) -> Path:
    """One panel per tag, one line per run (label -> run folder with ``scalars.csv``).

    Returns are comparable only between runs of the same reward (the ``fast`` presets add
    shaping terms); success rate and AoI mass are comparable across presets.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tags = tuple(tags) if tags is not None else DEFAULT_TAGS.get(task, ("eval/episode_return",))
    series = {label: read_scalars(folder) for label, folder in runs.items()}
    fig, axes = plt.subplots(1, len(tags), figsize=(4.2 * len(tags), 3.4), dpi=110, squeeze=False)
    for ax, tag in zip(axes[0], tags, strict=True):
        for i, (label, data) in enumerate(series.items()):
            if tag in data:
                steps, values = data[tag]
                ax.plot(steps, values, "-o", ms=3, color=f"C{i}", label=label)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(_LABELS.get(tag, tag))
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(_TITLES.get(task, task))
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
