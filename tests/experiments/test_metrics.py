"""Every metric of BRIEF §4 on hand-built curves with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.experiments.metrics import method_summary, mission_metrics, stat, steps_to_level


def _curves(aoi: np.ndarray) -> dict[str, np.ndarray]:
    aoi = np.asarray(aoi, dtype=np.float32)
    return {"aoi_coverage": aoi, "flown_coverage": aoi / 2, "imaged_area": aoi / 4}


def test_steps_to_level_counts_misses_as_the_budget() -> None:
    aoi = np.array([[0.0, 0.5, 0.7, 0.95, 1.0], [0.0, 0.1, 0.2, 0.3, 0.4]], dtype=np.float32)
    steps, reached = steps_to_level(aoi, 0.5)
    assert steps.tolist() == [1, 4] and reached.tolist() == [True, False]
    steps, reached = steps_to_level(aoi, 0.9)
    assert steps.tolist() == [3, 4] and reached.tolist() == [True, False]
    # a level reached exactly counts, in float32 as the world records it
    steps, _ = steps_to_level(np.array([[0.0, 0.7]], dtype=np.float32), 0.7)
    assert steps.tolist() == [1]


def test_mission_metrics_on_a_linear_curve() -> None:
    T = 2000
    aoi = np.linspace(0.0, 1.0, T + 1)[None, :]  # coverage t / T
    per = mission_metrics(_curves(aoi))
    assert per["aoi_coverage"][0] == pytest.approx(1.0)
    assert per["flown_coverage"][0] == pytest.approx(0.5)
    assert per["imaged_area"][0] == pytest.approx(0.25)
    assert per["steps_to_aoi_50"][0] == 1000
    assert per["steps_to_aoi_90"][0] == 1800
    assert per["aoi_at_1000"][0] == pytest.approx(0.5)
    assert "aoi_at_3000" not in per  # only the budgets within T
    # mean of t / T over t = 1..T is (T + 1) / (2 T)
    assert per["aoi_auc"][0] == pytest.approx((T + 1) / (2 * T), rel=1e-6)


def test_stat_is_mean_and_sample_std() -> None:
    assert stat(np.array([1.0, 3.0])) == {"mean": 2.0, "std": pytest.approx(np.sqrt(2.0))}
    assert stat(np.array([0.4])) == {"mean": 0.4, "std": 0.0}


def test_method_summary_schema_and_not_reached_counts() -> None:
    aoi = np.array([[0.0, 0.5, 0.95], [0.0, 0.2, 0.6]], dtype=np.float32)
    summary = method_summary(_curves(aoi))
    assert summary["n"] == 2
    assert set(summary) == {
        "n",
        "aoi_coverage",
        "flown_coverage",
        "imaged_area",
        "steps_to_aoi",
        "steps_to_aoi_not_reached",
        "aoi_at",
        "aoi_auc",
    }
    assert summary["steps_to_aoi"]["50"]["mean"] == pytest.approx(1.5)  # steps 1 and 2
    assert summary["steps_to_aoi"]["90"]["mean"] == pytest.approx(2.0)  # 2, and T = 2
    assert summary["steps_to_aoi_not_reached"] == {"50": 0, "70": 1, "90": 1}
    assert summary["aoi_at"] == {}  # T = 2 is below every fixed budget
    assert summary["aoi_coverage"]["mean"] == pytest.approx((0.95 + 0.6) / 2, rel=1e-6)
