"""One evaluation per fleet size K, and the side-by-side table and curves of ``drones.md``.

``aoisearch evaluate --drones 1,2,4,8`` runs one evaluation per K into ``OUT/K<k>/`` (each with
its own summary, curves and report) and writes ``OUT/drones.md``: per method and K the wall-clock
steps to 50 / 70 / 90 % AoI (all drones move at once; a mission that never reaches a level counts
as T), their ratio to K = 1, the drone-steps to 90 %, the overlap (cells imaged by more than one
drone / imaged cells) at 90 % AoI and at T, and ``drones_aoi.png``: the mean AoI curve of every
K, one panel per method.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from aoisearch.errors import ConfigError
from aoisearch.experiments.results import atomic_write, load_curves, load_summary
from aoisearch.sim.fleet import check_drones

DRONES_FILE = "drones.md"
DRONES_FIGURE = "drones_aoi.png"


def parse_drones(text: str | int) -> tuple[int, ...]:
    """``"1,2,4"`` -> (1, 2, 4); each a valid K (:func:`aoisearch.sim.fleet.check_drones`)."""
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    try:
        fleet = tuple(int(p) for p in parts)
    except ValueError as exc:
        raise ConfigError(f"--drones takes integers separated by commas; got {text!r}") from exc
    if not fleet or len(set(fleet)) != len(fleet):
        raise ConfigError(f"--drones needs distinct fleet sizes; got {text!r}")
    return tuple(check_drones(k) for k in fleet)


def drones_dir(out: str | Path, drones: int) -> Path:
    """The results folder of one fleet size."""
    return Path(out) / f"K{drones}"


def _steps(entry: dict[str, Any], level: str, spread: bool = False) -> str:
    s = entry["steps_to_aoi"][level]
    missed = entry["steps_to_aoi_not_reached"][level]
    text = f"{s['mean']:,.0f}" + (f" ± {s['std']:,.0f}" if spread else "")
    return text + (f" ({missed} never)" if missed else "")


def _percent(entry: dict[str, Any], key: str) -> str:
    return "–" if key not in entry else f"{100 * entry[key]['mean']:.1f} %"


def drones_table(summaries: Sequence[dict[str, Any]]) -> str:
    """The markdown table over fleet sizes (summaries in K order, the same methods in each)."""
    lines = [
        "| method | K | steps to 50 % | 70 % | 90 % | vs K = 1 | drone-steps to 90 % "
        "| overlap at 90 % | overlap at T | AoI @ T |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in summaries[0]["methods"]:
        base = None
        for summary in summaries:
            info = summary["methods"].get(name)
            if info is None:
                continue
            K = int(info.get("drones", 1))
            s90 = info["steps_to_aoi"]["90"]
            if base is None:
                base = s90["mean"] if K == 1 else None
            ratio = "–" if not base else f"{s90['mean'] / base:.2f}"
            label = f"{name} (oracle)" if info.get("uses_ground_truth") else name
            lines.append(
                f"| {label} | {K} | {_steps(info, '50')} | {_steps(info, '70')} | "
                f"{_steps(info, '90', spread=True)} | {ratio} | "
                f"{K * s90['mean']:,.0f} | {_percent(info, 'overlap_at_90')} | "
                f"{_percent(info, 'overlap')} | {info['aoi_coverage']['mean']:.3f} |"
            )
    return "\n".join(lines)


def plot_drones(out: str | Path, fleet: Sequence[int], methods: Sequence[str]) -> Path:
    """``drones_aoi.png``: mean AoI coverage per wall-clock step, one line per K, per method."""
    import matplotlib.pyplot as plt

    from aoisearch.experiments import plots  # selects the Agg backend

    curves = [load_curves(drones_dir(out, k)) for k in fleet]
    cols = min(3, len(methods))
    rows = -(-len(methods) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), dpi=80, squeeze=False)
    for ax, name in zip(axes.flat, methods, strict=False):
        for k, data in zip(fleet, curves, strict=True):
            key = f"aoi_coverage__{name}"
            if key in data:
                idx = plots.thinned_steps(data[key].shape[1])
                ax.plot(idx, data[key][:, idx].mean(axis=0), label=f"K = {k}", lw=1.4)
        ax.set_title(name, fontsize=10)
        ax.set_ylim(0.0, 1.02)
        ax.grid(alpha=0.3)
        ax.set_xlabel("wall-clock step")
        ax.legend(loc="lower right", fontsize=7)
    for ax in list(axes.flat)[len(methods) :]:
        ax.axis("off")
    axes[0, 0].set_ylabel("AoI coverage")
    fig.tight_layout()
    path = Path(out) / DRONES_FIGURE
    fig.savefig(path)
    plt.close(fig)
    return path


def write_drones_report(out: str | Path, fleet: Sequence[int]) -> Path:
    """Write ``OUT/drones.md`` and its figure from the fleet sizes' saved summaries."""
    summaries = [load_summary(drones_dir(out, k)) for k in fleet]
    first = summaries[0]
    figure = plot_drones(out, fleet, list(first["methods"]))
    text = (
        f"# Several drones per mission\n\nMaps: `{first.get('source', '?')}` "
        f"({len(first['maps'])} maps × {len(first['seeds'])} seeds), T = {first['steps']:,} steps "
        f"per drone; one evaluation per fleet size K (folders `K<k>/`); means over missions. "
        "Steps are wall-clock (all drones move at once); a mission that never reaches a level "
        "counts as T; drone-steps = K × steps; overlap = cells imaged by more than one drone / "
        f"imaged cells.\n\n{drones_table(summaries)}\n\n![AoI per K]({figure.name})\n"
    )
    path = Path(out) / DRONES_FILE
    atomic_write(path, lambda fh: fh.write(text.encode()))
    return path
