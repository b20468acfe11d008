"""One evaluation per battery budget T, and a table per budget (the method knows T).

A budget-aware method plans differently for another T, so a budget is its own evaluation (its
own folder ``OUT/T<budget>``), not a prefix of a longer one; ``budgets.md`` puts the tables side by
side: AoI coverage at T, the AoI AUC over T, steps to 90 % AoI and the flown coverage.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from aoisearch.config import check_int
from aoisearch.errors import ConfigError
from aoisearch.experiments.results import atomic_write, load_summary

BUDGETS_FILE = "budgets.md"


def parse_budgets(text: str | int) -> tuple[int, ...]:
    """``"1000,3000"`` -> (1000, 3000); every budget a positive integer, none repeated."""
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    try:
        budgets = tuple(int(p) for p in parts)
    except ValueError as exc:
        raise ConfigError(f"--steps takes integers separated by commas; got {text!r}") from exc
    if not budgets or len(set(budgets)) != len(budgets):
        raise ConfigError(f"--steps needs distinct budgets; got {text!r}")
    for b in budgets:
        check_int("EvalConfig", "budget_steps", b, 1, 10_000_000)
    return budgets


def budget_dir(out: str | Path, budget: int) -> Path:
    """The results folder of one budget."""
    return Path(out) / f"T{budget}"


def _cell(entry: dict[str, float]) -> str:
    return f"{entry['mean']:.3f} ± {entry['std']:.3f}"


def budget_table(summary: dict[str, Any]) -> str:
    """The markdown table of one budget's summary."""
    T = int(summary["steps"])
    home = any("return_home" in info for info in summary["methods"].values())
    lines = [
        f"### T = {T:,} steps" + (" (return to home: AoI at landing)" if home else ""),
        "",
        f"| method | n | AoI @ {T:,} | AoI AUC | steps to 90 % AoI | flown coverage |"
        + (" landed | failed |" if home else ""),
        "|---|---|---|---|---|---|" + ("---|---|" if home else ""),
    ]
    for name, info in summary["methods"].items():
        label = f"{name} (oracle)" if info.get("uses_ground_truth") else name
        s90 = info["steps_to_aoi"]["90"]
        missed = info["steps_to_aoi_not_reached"]["90"]
        steps = f"{s90['mean']:,.0f}" + (f" ({missed} never)" if missed else "")
        landing = info.get("return_home")
        lines.append(
            f"| {label} | {info['n']} | {_cell(info['aoi_coverage'])} | "
            f"{_cell(info['aoi_auc'])} | {steps} | {_cell(info['flown_coverage'])} |"
            + ("" if landing is None else f" {landing['landed']} | {landing['failed']} |")
        )
    return "\n".join(lines)


def write_budget_report(out: str | Path, budgets: Sequence[int]) -> Path:
    """Write ``OUT/budgets.md`` from the budgets' saved summaries."""
    summaries = [load_summary(budget_dir(out, b)) for b in budgets]
    first = summaries[0]
    text = (
        f"# AoI coverage per battery budget\n\nMaps: `{first.get('source', '?')}` "
        f"({len(first['maps'])} maps × {len(first['seeds'])} seeds); one evaluation per budget "
        f"(folders `T<budget>/`); mean ± std over missions. A mission that never reaches 90 % "
        f"counts as T steps.\n\n" + "\n\n".join(budget_table(s) for s in summaries) + "\n"
    )
    path = Path(out) / BUDGETS_FILE
    atomic_write(path, lambda fh: fh.write(text.encode()))
    return path
