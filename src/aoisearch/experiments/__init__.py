"""The evaluation harness: methods x maps x seeds, batched, locally or on Ray; metrics; report.

Example:
    >>> from aoisearch.experiments import EvalConfig, evaluate, save_results, build_report
    >>> config = EvalConfig(methods=("sweep", "lawnmower"), num_seeds=2, budget_steps=3000)
    >>> result = evaluate(config)
    >>> save_results(result, "runs/quick"); build_report("runs/quick")
"""

from __future__ import annotations

from aoisearch.experiments.metrics import (
    AOI_BUDGETS,
    COVERAGE_LEVELS,
    CURVE_NAMES,
    method_summary,
    mission_metrics,
)
from aoisearch.experiments.report import PAPER_TABLE_I, build_report
from aoisearch.experiments.results import load_curves, load_summary, save_results
from aoisearch.experiments.runner import (
    BACKENDS,
    EvalConfig,
    EvalResult,
    evaluate,
    mission_seed,
)

__all__ = [
    "AOI_BUDGETS",
    "BACKENDS",
    "COVERAGE_LEVELS",
    "CURVE_NAMES",
    "PAPER_TABLE_I",
    "EvalConfig",
    "EvalResult",
    "build_report",
    "evaluate",
    "load_curves",
    "load_summary",
    "method_summary",
    "mission_metrics",
    "mission_seed",
    "save_results",
]
