"""``report.md`` and its PNGs, rebuilt from the saved ``summary.json`` and ``curves.npz``.

The report shows a Table-I-style table (our numbers beside the paper's where the method matches),
a steps-to-coverage table, AoI- and flown-coverage curves with +-1 std bands and each method's
sample path over a map. Oracles are marked "(oracle)" everywhere.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.experiments.metrics import AOI_BUDGETS, COVERAGE_LEVELS
from aoisearch.experiments.plots import plot_curves, plot_sample_paths
from aoisearch.experiments.results import atomic_write, load_curves, load_summary

REPORT_FILE = "report.md"

# The paper's Table I (18,000 steps, 100 missions): our method name -> (the paper's name,
# {task: (AoI mean, AoI std, flown mean, flown std)}). "Total coverage" in the paper is our flown
# coverage. Task "simulated": generated maps; "mining": the Planet gold-mining windows.
PAPER_TABLE_I: dict[str, tuple[str, dict[str, tuple[float, float, float, float]]]] = {
    "adaptive": (
        "Our Model",
        {"simulated": (0.81385, 0.06740, 0.3051, 0.03959),
         "mining": (0.79779, 0.06462, 0.2038, 0.1394)},
    ),
    "adaptive-paper": (
        "Our Model",
        {"simulated": (0.81385, 0.06740, 0.3051, 0.03959),
         "mining": (0.79779, 0.06462, 0.2038, 0.1394)},
    ),
    "sweep": (
        "Sweeping",
        {"simulated": (0.55502, 0.07147, 0.5883, 0.1349),
         "mining": (0.6023, 0.1936, 0.40253, 0.29538)},
    ),
    "random": (
        "Random",
        {"simulated": (0.3558, 0.0653, 0.1708, 0.04045),
         "mining": (0.1043, 0.07419, 0.1213, 0.0893)},
    ),
    "curiosity": (
        "Curiosity",
        {"simulated": (0.08192, 0.0525, 0.03809, 0.01587),
         "mining": (0.07299, 0.07833, 0.02892, 0.02504)},
    ),
    "rde": (
        "RDE",
        {"simulated": (0.83807, 0.07354, 0.65466, 0.03254),
         "mining": (0.63522, 0.05159, 0.63530, 0.05145)},
    ),
}  # fmt: skip


def _pm(entry: dict[str, float], digits: int = 3) -> str:
    return f"{entry['mean']:.{digits}f} ± {entry['std']:.{digits}f}"


def _steps(entry: dict[str, float], missed: int) -> str:
    text = f"{entry['mean']:,.0f} ± {entry['std']:,.0f}"
    return text + (f" ({missed} not reached)" if missed else "")


def _label(name: str, info: dict[str, Any]) -> str:
    if info.get("uses_ground_truth"):
        return f"{name} (oracle)"
    return str(info.get("label", name))


def paper_task(source: str) -> str:
    """The paper's task whose numbers compare with a map source."""
    return "mining" if source in ("mining", "mining-dense") else "simulated"


def table_one(summary: dict[str, Any]) -> str:
    """The Table-I-style markdown table: coverage at the budget, ours beside the paper's."""
    task = paper_task(str(summary.get("source", "")))
    lines = [
        "| Method | n | AoI coverage | Flown coverage | Imaged area | Paper AoI | Paper flown |",
        "|---|---:|---|---|---|---|---|",
    ]
    for name, info in summary["methods"].items():
        paper = PAPER_TABLE_I.get(name)
        if paper is None:
            p_aoi = p_flown = "–"
        else:
            a, sa, f, sf = paper[1][task]
            p_aoi, p_flown = f"{a:.3f} ± {sa:.3f} ({paper[0]})", f"{f:.3f} ± {sf:.3f}"
        lines.append(
            f"| {_label(name, info)} | {info['n']} | {_pm(info['aoi_coverage'])} | "
            f"{_pm(info['flown_coverage'])} | {_pm(info['imaged_area'])} | {p_aoi} | {p_flown} |"
        )
    return "\n".join(lines)


def steps_table(summary: dict[str, Any]) -> str:
    """Steps to 50/70/90 % AoI coverage, AoI coverage at fixed budgets, and the AoI AUC."""
    T = int(summary["steps"])
    budgets = [b for b in AOI_BUDGETS if b <= T]
    head = ["Method", *[f"Steps to {lv} % AoI" for lv in COVERAGE_LEVELS]]
    head += [f"AoI @ {b:,}" for b in budgets] + ["AoI AUC"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for name, info in summary["methods"].items():
        missed = info.get("steps_to_aoi_not_reached", {})
        row = [_label(name, info)]
        row += [
            _steps(info["steps_to_aoi"][str(lv)], missed.get(str(lv), 0)) for lv in COVERAGE_LEVELS
        ]
        row += [_pm(info["aoi_at"][str(b)]) for b in budgets]
        row.append(_pm(info["aoi_auc"]))
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def return_home_table(summary: dict[str, Any]) -> str:
    """AoI at landing, landings and failures of each method (``--return-home``); "" without."""
    rows = [(n, i) for n, i in summary["methods"].items() if "return_home" in i]
    if not rows:
        return ""
    reserve = rows[0][1]["return_home"]["reserve_steps"]
    lines = [
        f"## Return to home (reserve {reserve:,} steps)",
        "",
        "| Method | n | AoI at landing | Landed | Failed | Steps flown | Budget left |",
        "|---|---:|---|---:|---:|---|---|",
    ]
    for name, info in rows:
        home = info["return_home"]
        lines.append(
            f"| {_label(name, info)} | {info['n']} | {_pm(info['aoi_coverage'])} | "
            f"{100 * home['landed_share']:.0f} % | {home['failed']} | "
            f"{_steps(home['steps_flown'], 0)} | {_steps(home['budget_left'], 0)} |"
        )
    lines += [
        "",
        "The world flew each drone home along its shortest flyable path once its budget came down "
        "to that path plus the reserve (`aoisearch.sim.battery`); a mission that did not land "
        "home is a failure. Every AoI figure of this report is measured at landing.",
        "",
        "",
    ]
    return "\n".join(lines)


def fleet_table(summary: dict[str, Any]) -> str:
    """Drone-steps and overlap of each method flown by K > 1 drones per mission; "" for K = 1."""
    rows = [(n, i) for n, i in summary["methods"].items() if "drones" in i]
    if not rows:
        return ""
    lines = [
        f"## Several drones per mission (K = {rows[0][1]['drones']})",
        "",
        "| Method | Steps to 90 % AoI | Drone-steps to 90 % AoI | Overlap at 90 % AoI | "
        "Overlap at the budget |",
        "|---|---|---|---|---|",
    ]
    for name, info in rows:
        missed = info["steps_to_aoi_not_reached"]["90"]
        lines.append(
            f"| {_label(name, info)} | {_steps(info['steps_to_aoi']['90'], missed)} | "
            f"{_steps(info['drone_steps_to_aoi']['90'], missed)} | "
            f"{_pm(info['overlap_at_90'])} | {_pm(info['overlap'])} |"
        )
    lines += [
        "",
        "The K drones of a mission share its map and move at once: steps are wall-clock, every "
        "curve of this report is the mission's (all its drones), drone-steps are K × steps, and "
        "the overlap is the share of the imaged cells that more than one drone imaged.",
        "",
        "",
    ]
    return "\n".join(lines)


def _no_aoi_note(summary: dict[str, Any]) -> str:
    empty = summary.get("maps_without_aoi", [])
    if not empty:
        return ""
    per_map = len(summary["seeds"])
    return (
        f"\n\n**{len(empty)} map(s) hold no AoI** ({', '.join(f'`{e}`' for e in empty)}): their "
        f"{len(empty) * per_map} missions count in flown coverage and imaged area but are left "
        "out of every AoI metric and curve (AoI coverage would be 0/0)."
    )


def build_report(out_dir: str | Path) -> Path:
    """Write ``report.md`` and its PNGs into a results folder, from its saved files."""
    out = Path(out_dir)
    summary = load_summary(out)
    arrays = load_curves(out)
    methods = list(summary["methods"])
    labels = {m: _label(m, summary["methods"][m]) for m in methods}
    empty = [summary["maps"].index(name) for name in summary.get("maps_without_aoi", [])]
    with_aoi = ~np.isin(arrays["map_index"], empty)
    for curve, ylabel, png in (
        ("aoi_coverage", "AoI coverage", "aoi_coverage.png"),
        ("flown_coverage", "flown coverage", "flown_coverage.png"),
    ):
        data = {m: arrays[f"{curve}__{m}"] for m in methods if f"{curve}__{m}" in arrays}
        if curve == "aoi_coverage":  # maps without AoI have no AoI coverage (0/0)
            data = {m: d[with_aoi] for m, d in data.items()}
        plot_curves(data, labels, out / png, ylabel=ylabel, title=f"{ylabel} over steps (±1 std)")
    visits = {m: arrays[f"sample_visits__{m}"] for m in methods if f"sample_visits__{m}" in arrays}
    plot_sample_paths(arrays["sample_truth"], visits, labels, methods, out / "sample_paths.png")
    n = max(int(info["n"]) for info in summary["methods"].values())
    T = int(summary["steps"])
    task = paper_task(str(summary.get("source", "")))
    text = f"""# Evaluation: {", ".join(labels[m] for m in methods)}

Maps: `{summary.get("source", "?")}` ({len(summary["maps"])} maps × {len(summary["seeds"])} seeds \
= {n} missions), {T:,} steps per mission; wall time {summary.get("wall_time_s", 0):,.1f} s.
Values are mean ± standard deviation over missions. "(oracle)" marks a method that knows the
ground truth: an upper reference, not a competitor.{_no_aoi_note(summary)}

{return_home_table(summary)}{fleet_table(summary)}## Coverage at the budget (Table I)

{table_one(summary)}

Paper columns: the published Table I ({task} task, 18,000 steps, 100 missions), where the method
matches; the paper's "Total Coverage" is our flown coverage. The paper's sweeping moves one row
down per pass, so its 5 × 5 camera re-images 4 of every 5 rows; a lawnmower with passes spaced by
the footprint images a whole 180 × 180 map in about 6,500 steps.

## Steps to coverage

{steps_table(summary)}

A mission that never reaches a level counts as {T:,} steps; how many did not is in brackets.

## AoI coverage over steps

![AoI coverage](aoi_coverage.png)

## Flown coverage over steps

![Flown coverage](flown_coverage.png)

## Sample paths

![Sample paths](sample_paths.png)
"""
    path = out / REPORT_FILE
    atomic_write(path, lambda f: f.write(text.encode("utf-8")))
    return path
