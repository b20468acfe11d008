"""Every metric of BRIEF §4, computed once from the per-step curves of a set of missions.

A curve holds a metric after each step, ``curve[:, t]`` for t = 0..T (t = 0: at the start, with the
first footprint imaged). From the curves:

- final AoI coverage, flown coverage and imaged area at the budget T;
- steps to reach 50 / 70 / 90 % AoI coverage (a mission that never reaches a level counts as T;
  how many did not is reported beside the statistic);
- AoI coverage at 1,000 / 3,000 / 6,000 / 18,000 steps (the budgets that are at most T);
- the area under the AoI-coverage curve: its mean over steps 1..T, in [0, 1] (1: everything
  imaged at the first step).

Each is summarised over missions as mean and sample standard deviation (ddof = 1; 0 for n = 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from aoisearch.types import Float64Array, FloatArray

COVERAGE_LEVELS: tuple[int, ...] = (50, 70, 90)
"""AoI-coverage levels, in percent, whose first-reaching step is reported."""
AOI_BUDGETS: tuple[int, ...] = (1000, 3000, 6000, 18000)
"""Step budgets at which the AoI coverage is reported (those at most T)."""
CURVE_NAMES: tuple[str, ...] = ("aoi_coverage", "flown_coverage", "imaged_area")
"""The per-step curves recorded for every mission."""


def steps_to_level(aoi: FloatArray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """First step at which each mission's AoI coverage reaches ``level`` (a fraction).

    Args:
        aoi: (n, T+1) AoI-coverage curves.
        level: the level in [0, 1].

    Returns:
        (steps (n,) int64, with T for missions that never reach it; reached (n,) bool).
    """
    T = aoi.shape[1] - 1
    # float32 curves against a float32 level, so 0.9 reached exactly counts as reached
    hit = aoi >= np.float32(level)
    reached = np.asarray(hit.any(axis=1), dtype=np.bool_)
    steps = np.where(reached, hit.argmax(axis=1), T).astype(np.int64)
    return steps, reached


def aoi_auc(aoi: FloatArray) -> Float64Array:
    """(n,) mean AoI coverage over steps 1..T."""
    return aoi[:, 1:].astype(np.float64).mean(axis=1)


def stat(values: np.ndarray) -> dict[str, float]:
    """{"mean", "std"} of a 1-D sample (sample std, ddof = 1; 0 for a single value)."""
    values = np.asarray(values, dtype=np.float64)
    std = float(values.std(ddof=1)) if values.size > 1 else 0.0
    return {"mean": float(values.mean()), "std": std}


def mission_metrics(curves: dict[str, FloatArray]) -> dict[str, np.ndarray]:
    """Per-mission values of every metric, keyed ``aoi_coverage``, ``steps_to_aoi_50``, ...

    Args:
        curves: the (n, T+1) curves named by :data:`CURVE_NAMES`.
    """
    aoi = curves["aoi_coverage"]
    T = aoi.shape[1] - 1
    out: dict[str, np.ndarray] = {
        name: curves[name][:, T].astype(np.float64) for name in CURVE_NAMES
    }
    for level in COVERAGE_LEVELS:
        steps, reached = steps_to_level(aoi, level / 100)
        out[f"steps_to_aoi_{level}"] = steps
        out[f"reached_aoi_{level}"] = reached
    for budget in AOI_BUDGETS:
        if budget <= T:
            out[f"aoi_at_{budget}"] = aoi[:, budget].astype(np.float64)
    out["aoi_auc"] = aoi_auc(aoi)
    return out


def method_summary(
    curves: dict[str, FloatArray], aoi_missions: np.ndarray | None = None
) -> dict[str, Any]:
    """One method's entry of ``summary.json`` (schema in :mod:`aoisearch.experiments.runner`).

    Args:
        curves: the (n, T+1) curves named by :data:`CURVE_NAMES`.
        aoi_missions: (n,) bool, the missions whose map holds AoI; the AoI metrics are computed
            over those only (``n_aoi`` of them). None: every mission.
    """
    full = mission_metrics(curves)
    n = int(curves["aoi_coverage"].shape[0])
    T = curves["aoi_coverage"].shape[1] - 1
    keep = np.ones(n, bool) if aoi_missions is None else np.asarray(aoi_missions, bool)
    per = {k: v if k in ("flown_coverage", "imaged_area") else v[keep] for k, v in full.items()}
    return {
        "n": n,
        **({} if aoi_missions is None else {"n_aoi": int(keep.sum())}),
        **{name: stat(per[name]) for name in CURVE_NAMES},
        "steps_to_aoi": {str(lv): stat(per[f"steps_to_aoi_{lv}"]) for lv in COVERAGE_LEVELS},
        "steps_to_aoi_not_reached": {
            str(lv): int((~per[f"reached_aoi_{lv}"]).sum()) for lv in COVERAGE_LEVELS
        },
        "aoi_at": {str(b): stat(per[f"aoi_at_{b}"]) for b in AOI_BUDGETS if b <= T},
        "aoi_auc": stat(per["aoi_auc"]),
    }


def fleet_summary(
    summary: dict[str, Any], fleet: dict[str, np.ndarray], drones: int
) -> dict[str, Any]:
    """The K-drone entries of a method's summary (:mod:`aoisearch.sim.fleet`).

    ``steps_to_aoi`` counts wall-clock steps (all drones move at once); ``drone_steps_to_aoi``
    is K times it (every drone flies each step); ``overlap`` is the per-mission fraction of the
    imaged cells that more than one drone imaged (at the budget; ``overlap_at_90``: when the
    mission reached 90 % AoI).
    """
    return {
        "drones": int(drones),
        "overlap": stat(fleet["overlap"]),
        "overlap_at_90": stat(fleet["overlap_at_90"]),
        "drone_steps_to_aoi": {
            level: {key: drones * value for key, value in entry.items()}
            for level, entry in summary["steps_to_aoi"].items()
        },
    }


def landing_summary(
    landed: np.ndarray, steps_flown: np.ndarray, budget: int, reserve: int
) -> dict[str, Any]:
    """The return-to-home entry of a method's summary (``WorldConfig.return_home``).

    A mission that did not land home by the end of its budget is a failure. With the rule on,
    the curves hold each mission's value at landing to the end, so the AoI coverage of the
    summary is the AoI coverage at landing.

    Args:
        landed: (n,) bool, the missions that landed home.
        steps_flown: (n,) steps each mission took (to its landing, or the budget).
        budget: T.
        reserve: the reserve every landing keeps (``WorldConfig.reserve_steps``).
    """
    landed = np.asarray(landed, dtype=np.bool_)
    steps = np.asarray(steps_flown, dtype=np.int64)
    return {
        "reserve_steps": int(reserve),
        "landed": int(landed.sum()),
        "failed": int((~landed).sum()),
        "landed_share": float(landed.mean()) if landed.size else 0.0,
        "steps_flown": stat(steps),
        "budget_left": stat(budget - steps),
    }
