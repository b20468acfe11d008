"""``aoisearch reproduce``: the paper's Table I (both tasks), Table II and figures, regenerated.

Runs the evaluation harness three times, each into its own folder with its own full report, then
writes one ``report.md`` above them with our numbers beside the paper's, the lawnmower and oracle
rows the paper lacks, and the wall time of the whole run:

- ``table1_paper``: every method on the ``paper`` preset (20 maps x 5 seeds), 18,000 steps;
- ``table1_mining``: every method on the ``mining`` preset (5 maps x 20 seeds), 18,000 steps;
- ``table2_ablations``: the four ablations against the full model (10 maps x 5 seeds).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aoisearch.errors import AoiSearchError
from aoisearch.experiments.report import build_report, steps_table, table_one
from aoisearch.experiments.results import atomic_write, load_summary, save_results
from aoisearch.experiments.runner import EvalConfig, evaluate

TABLE_I_METHODS = (
    "adaptive", "adaptive-paper", "sweep", "random", "curiosity", "rde", "lawnmower", "frontier",
    "greedy", "viewplan", "viewplan-local", "oracle",
)  # fmt: skip
ABLATION_METHODS = (
    "adaptive", "adaptive-no-V", "adaptive-binary-V", "adaptive-no-m", "adaptive-no-LSTM",
)  # fmt: skip

# The paper's Table II (18,000 steps, 50 missions): method -> (AoI mean, std, flown mean, std).
PAPER_TABLE_II: dict[str, tuple[float, float, float, float]] = {
    "adaptive-no-V": (0.3214, 0.0543, 0.1671, 0.0169),
    "adaptive-no-m": (0.3449, 0.0648, 0.1401, 0.0185),
    "adaptive-no-LSTM": (0.2723, 0.0861, 0.0802, 0.0261),
    "adaptive": (0.8135, 0.0674, 0.3051, 0.0396),
}


@dataclass(frozen=True)
class Part:
    """One evaluation of the reproduction."""

    folder: str
    title: str
    maps: str
    num_maps: int
    num_seeds: int
    methods: tuple[str, ...]


PARTS: tuple[Part, ...] = (
    Part("table1_paper", "Table I — simulated AoI maps", "paper", 20, 5, TABLE_I_METHODS),
    Part("table1_mining", "Table I — gold-mining maps", "mining", 5, 20, TABLE_I_METHODS),
    Part("table2_ablations", "Table II — ablations", "paper", 10, 5, ABLATION_METHODS),
)


def _ablation_table(summary: dict[str, Any]) -> str:
    lines = [
        "| Model | n | AoI coverage | Flown coverage | Paper AoI | Paper flown |",
        "|---|---:|---|---|---|---|",
    ]
    for name, info in summary["methods"].items():
        paper = PAPER_TABLE_II.get(name)
        p = (
            ("–", "–")
            if paper is None
            else (f"{paper[0]:.3f} ± {paper[1]:.3f}", f"{paper[2]:.3f} ± {paper[3]:.3f}")
        )
        a, f = info["aoi_coverage"], info["flown_coverage"]
        lines.append(
            f"| {name} | {info['n']} | {a['mean']:.3f} ± {a['std']:.3f} | "
            f"{f['mean']:.3f} ± {f['std']:.3f} | {p[0]} | {p[1]} |"
        )
    return "\n".join(lines)


def available_methods(methods: Sequence[str], log: Callable[[str], None]) -> tuple[str, ...]:
    """The methods that can be built here; a learned one without its weights is skipped, loudly."""
    from aoisearch.errors import CheckpointError
    from aoisearch.policies import make_policy

    kept = []
    for name in methods:
        try:
            make_policy(name)
        except CheckpointError as exc:
            log(f"skipped {name}: {str(exc).splitlines()[0]}")
            continue
        kept.append(name)
    return tuple(kept)


def _same_part(folder: Path, config: EvalConfig) -> bool:
    """Whether ``folder`` holds finished results of exactly this evaluation."""
    if not (folder / "summary.json").is_file() or not (folder / "report.md").is_file():
        return False
    try:
        done = load_summary(folder)["config"]
    except (OSError, ValueError, KeyError, AoiSearchError):  # unreadable: redo, do not trust
        return False
    keys = ("maps", "num_maps", "num_seeds", "budget_steps", "seed", "map_seed")
    return list(done.get("methods", [])) == list(config.methods) and all(
        done.get(k) == getattr(config, k) for k in keys
    )


def reproduce(
    out: str | Path,
    *,
    steps: int = 18_000,
    parts: Sequence[Part] = PARTS,
    scale: float = 1.0,
    backend: str = "local",
    progress: bool = True,
    resume: bool = True,
    log: Callable[[str], None] = print,
) -> Path:
    """Run every part and write the combined report; returns its path.

    Args:
        out: the folder of the whole reproduction.
        steps: the budget of every mission (the paper's 18,000).
        parts: which evaluations to run.
        scale: multiply the number of seeds (e.g. 0.2 for a quick look; at least one seed).
        backend: 'local' or 'ray'.
        progress: show progress bars.
        resume: reuse a part whose results already lie in ``out`` from the same methods, maps,
            seeds and budget (a run cut short goes on where it stopped).
        log: where to print what is running.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    sections = []
    part_seconds = 0.0
    for part in parts:
        seeds = max(1, round(part.num_seeds * scale))
        methods = available_methods(part.methods, log)
        log(f"{part.title}: {', '.join(methods)} on {part.maps} ({part.num_maps} x {seeds})")
        config = EvalConfig(
            methods=methods,
            maps=part.maps,
            num_maps=part.num_maps,
            num_seeds=seeds,
            budget_steps=steps,
            backend=backend,
        )
        folder = out / part.folder
        if resume and _same_part(folder, config):
            log(f"{part.title}: reusing the results in {folder}")
        else:
            save_results(evaluate(config, progress=progress), folder)
            build_report(folder)
        summary = load_summary(folder)
        part_seconds += summary["wall_time_s"]
        table = _ablation_table(summary) if part.folder.startswith("table2") else table_one(summary)
        sections.append(
            f"## {part.title}\n\n`{part.maps}` preset, {part.num_maps} maps × {seeds} seeds, "
            f"{steps:,} steps; wall time {summary['wall_time_s']:.0f} s. Full report: "
            f"[{part.folder}/report.md]({part.folder}/report.md).\n\n{table}\n\n"
            f"{steps_table(summary)}\n\n![AoI coverage]({part.folder}/aoi_coverage.png)\n\n"
            f"![Sample paths]({part.folder}/sample_paths.png)\n"
        )
    wall = time.perf_counter() - t0
    text = (
        "# The paper's results, regenerated\n\n"
        f"`aoisearch reproduce` — wall time of this run: {wall:.0f} s; of the parts' "
        f"evaluations together: {part_seconds:.0f} s.\n"
        "Values are mean ± standard deviation over missions; the paper's published numbers "
        "stand beside ours where the method matches. `lawnmower` (passes spaced by the "
        "footprint) and `oracle` (knows the ground truth: an upper reference) are rows the paper "
        "lacks.\n\n" + "\n".join(sections)
    )
    path = out / "report.md"
    atomic_write(path, lambda f: f.write(text.encode()))
    return path
