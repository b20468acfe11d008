"""The reproduction writes one report over its parts and skips methods without weights."""

from __future__ import annotations

from aoisearch.experiments.reproduce import Part, available_methods, reproduce


def test_reproduce_writes_one_report_with_every_part(tmp_path) -> None:
    parts = (
        Part("table1_paper", "Table I — simulated", "paper", 1, 1, ("lawnmower", "sweep")),
        Part("table2_ablations", "Table II — ablations", "paper", 1, 1, ("lawnmower",)),
    )
    lines: list[str] = []
    path = reproduce(tmp_path, steps=200, parts=parts, progress=False, log=lines.append)
    text = path.read_text()
    assert "Table I — simulated" in text and "Table II — ablations" in text
    assert "| lawnmower | 1 |" in text and "(Sweeping)" in text
    assert (tmp_path / "table1_paper" / "summary.json").is_file()
    assert (tmp_path / "table2_ablations" / "aoi_coverage.png").is_file()
    assert "wall time of this run" in text


def test_a_second_run_reuses_finished_parts_and_redoes_changed_ones(tmp_path) -> None:
    parts = (Part("table1_paper", "Table I — simulated", "paper", 1, 1, ("lawnmower",)),)
    reproduce(tmp_path, steps=150, parts=parts, progress=False, log=lambda _: None)
    summary = tmp_path / "table1_paper" / "summary.json"
    first = summary.stat().st_mtime_ns
    lines: list[str] = []
    reproduce(tmp_path, steps=150, parts=parts, progress=False, log=lines.append)
    assert any("reusing" in line for line in lines)
    assert summary.stat().st_mtime_ns == first
    lines.clear()
    reproduce(tmp_path, steps=120, parts=parts, progress=False, log=lines.append)  # new budget
    assert not any("reusing" in line for line in lines)
    assert '"budget_steps": 120' in summary.read_text().replace("\n", "")


def test_methods_without_weights_are_skipped_by_name(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("AOISEARCH_WEIGHTS", str(tmp_path))  # an empty weights folder
    said: list[str] = []
    kept = available_methods(("lawnmower", "adaptive-no-V"), said.append)
    assert kept == ("lawnmower",)
    assert said and "adaptive-no-V" in said[0]
