"""Training curves as PNG (the paper's Fig. 5): evaluation return against environment steps."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from aoisearch.agents.logger import read_scalars

_TITLES = {
    "navigate": "Target-directed navigation (pi_n)",
    "exploit": "AoI exploitation (pi_r)",
}


def plot_training_curves(
    runs: Mapping[str, str | Path],
    out: str | Path,
    task: str,
    tags: tuple[str, ...] = ("eval/episode_return", "train/episode_return"),
) -> Path:
    """Draw one line per run (label -> run folder) of the first tag each run has logged.

    Evaluation returns (held-out maps, greedy or sampled policy) are drawn solid; the training
    episodes' running return, when drawn, dashed and lighter.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=120)
    for i, (label, folder) in enumerate(runs.items()):
        series = read_scalars(folder)
        colour = f"C{i}"
        for tag in tags:
            if tag not in series:
                continue
            steps, values = series[tag]
            style = "-" if tag.startswith("eval/") else "--"
            alpha = 1.0 if tag.startswith("eval/") else 0.45
            name = f"{label} ({tag.split('/')[0]})"
            ax.plot(steps, values, style, color=colour, alpha=alpha, label=name)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(_TITLES.get(task, task))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
