"""The evaluation harness: schema, identical reruns (batches, workers, Ray), bad input."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from aoisearch.errors import ConfigError
from aoisearch.experiments import (
    EvalConfig,
    build_report,
    evaluate,
    load_curves,
    load_summary,
    save_results,
)
from aoisearch.scenario import AoiMap, save_map
from aoisearch.sim import WorldConfig
from aoisearch.testing import random_map

METHODS = ("sweep", "lawnmower", "random", "frontier", "greedy", "oracle")
STAT = {"mean", "std"}


@pytest.fixture(scope="module")
def maps():
    return [random_map(30, 30, seed) for seed in (21, 22, 23)]


def _config(**overrides) -> EvalConfig:
    base = {
        "methods": METHODS,
        "num_seeds": 2,
        "budget_steps": 1200,
        "batch_size": 4,
        "num_workers": 1,
        "world": WorldConfig(start_low=2, start_high=27),
    }
    return EvalConfig(**(base | overrides))


@pytest.fixture(scope="module")
def result(maps):
    return evaluate(_config(), maps, progress=False)


def _numbers(summary: dict) -> dict:
    """Every measured number of a summary (not how long the work took)."""
    return {
        name: {k: v for k, v in info.items() if k != "unit_time_s"}
        for name, info in summary["methods"].items()
    }


def test_summary_has_the_documented_schema(result, tmp_path) -> None:
    summary_path, _ = save_results(result, tmp_path)
    summary = json.loads(summary_path.read_text())
    assert summary["steps"] == 1200
    assert summary["seeds"] == [0, 1]
    assert len(summary["maps"]) == 3 and len(summary["mission_seeds"]) == 3
    assert list(summary["methods"]) == list(METHODS)
    for name, info in summary["methods"].items():
        assert info["n"] == 6
        assert info["uses_ground_truth"] is (name == "oracle")
        assert info["unit_time_s"] > 0
        for key in ("aoi_coverage", "flown_coverage", "imaged_area", "aoi_auc"):
            assert set(info[key]) == STAT
            assert 0.0 <= info[key]["mean"] <= 1.0
        assert set(info["steps_to_aoi"]) == {"50", "70", "90"}
        assert all(set(v) == STAT for v in info["steps_to_aoi"].values())
        assert set(info["steps_to_aoi_not_reached"]) == {"50", "70", "90"}
        assert set(info["aoi_at"]) == {"1000"}  # only the budgets within T = 1200
    assert summary["methods"]["oracle"]["label"] == "oracle (oracle)"
    curves = load_curves(tmp_path)
    assert curves["aoi_coverage__sweep"].shape == (6, 1201)
    assert curves["sample_visits__greedy"].shape == (30, 30)
    assert curves["mission_seeds"].tolist() == [s for row in summary["mission_seeds"] for s in row]
    assert not list(tmp_path.glob(".*.tmp"))  # the atomic writes left no temporary file


def test_curves_agree_with_the_summary(result) -> None:
    aoi = result.curves["lawnmower"]["aoi_coverage"]
    info = result.summary["methods"]["lawnmower"]
    assert info["aoi_coverage"]["mean"] == pytest.approx(aoi[:, -1].mean(), rel=1e-6)
    assert info["aoi_coverage"]["mean"] == pytest.approx(1.0)  # 30 x 30 is imaged within T


def test_every_method_flies_from_the_same_start_cells(result) -> None:
    starts = {m: result.curves[m]["flown_coverage"][:, 0] for m in METHODS}
    for m in METHODS:
        np.testing.assert_array_equal(starts[m], starts["sweep"])


def test_rerun_and_other_batch_sizes_give_identical_numbers(result, maps) -> None:
    again = evaluate(_config(), maps, progress=False)
    assert _numbers(again.summary) == _numbers(result.summary)
    other = evaluate(_config(batch_size=5), maps, progress=False)
    assert _numbers(other.summary) == _numbers(result.summary)
    for m in METHODS:
        np.testing.assert_array_equal(
            other.curves[m]["aoi_coverage"], result.curves[m]["aoi_coverage"]
        )


@pytest.mark.slow
def test_local_worker_processes_give_identical_numbers(result, maps) -> None:
    parallel = evaluate(_config(num_workers=2), maps, progress=False)
    assert _numbers(parallel.summary) == _numbers(result.summary)


@pytest.mark.slow
def test_ray_backend_gives_identical_numbers(result, maps) -> None:
    pytest.importorskip("ray")
    on_ray = evaluate(_config(backend="ray", num_workers=2), maps, progress=False)
    assert _numbers(on_ray.summary) == _numbers(result.summary)
    for m in METHODS:
        np.testing.assert_array_equal(
            on_ray.curves[m]["aoi_coverage"], result.curves[m]["aoi_coverage"]
        )


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"methods": ("sweep", "zigzag")}, r"unknown method\(s\) 'zigzag'; choose from sweep"),
        ({"methods": ()}, "non-empty"),
        ({"budget_steps": 0}, r"budget_steps = 0 is out of range"),
        ({"budget_steps": 10.5}, "budget_steps must be an integer"),
        ({"num_seeds": 0}, "num_seeds"),
        ({"backend": "dask"}, "backend = 'dask' is not allowed; choose one of local, ray"),
        ({"batch_size": 0}, "batch_size"),
        ({"methods": ("sweep",), "method_options": {"greedy": {}}}, "not evaluated"),
        ({"methods": ("lawnmower",), "method_options": {"lawnmower": {"x": 1}}}, "unknown field"),
    ],
)
def test_bad_configs_are_refused_with_clear_messages(overrides, message) -> None:
    with pytest.raises(ConfigError, match=message):
        _config(**overrides)


def _cli(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    from aoisearch.cli import main

    monkeypatch.setattr(sys, "argv", ["aoisearch", *args])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_evaluate_writes_results_and_report_and_report_rebuilds(
    maps, tmp_path, monkeypatch, capsys
) -> None:
    folder = tmp_path / "maps"
    for i, m in enumerate(maps[:2]):
        save_map(folder / f"map_{i}.npz", AoiMap(m.truth, m.detector, {"name": f"m{i}"}))
    out = tmp_path / "run"
    code, stdout, _ = _cli(
        monkeypatch, capsys, "evaluate", "--maps", str(folder), "--methods", "sweep,oracle",
        "--seeds", "2", "--steps", "300", "--out", str(out), "--workers", "1",
    )  # fmt: skip
    assert code == 0, stdout
    assert "oracle (oracle)" in stdout
    for name in ("summary.json", "curves.npz", "report.md", "aoi_coverage.png",
                 "flown_coverage.png", "sample_paths.png"):  # fmt: skip
        assert (out / name).is_file(), name
    summary = load_summary(out)
    assert summary["maps"] == ["m0", "m1"] and summary["steps"] == 300
    report = (out / "report.md").read_text()
    assert "| sweep | 4 |" in report and "(Sweeping)" in report and "oracle (oracle)" in report
    (out / "report.md").unlink()
    code, _, _ = _cli(monkeypatch, capsys, "report", str(out))
    assert code == 0 and (out / "report.md").read_text() == report
    assert build_report(out) == out / "report.md"


def test_cli_evaluate_several_budgets_writes_one_run_each_and_a_table_per_budget(
    maps, tmp_path, monkeypatch, capsys
) -> None:
    folder = tmp_path / "maps"
    save_map(folder / "map_0.npz", AoiMap(maps[0].truth, maps[0].detector, {"name": "m0"}))
    out = tmp_path / "run"
    code, stdout, _ = _cli(
        monkeypatch, capsys, "evaluate", "--maps", str(folder), "--methods", "lawnmower,greedy",
        "--seeds", "2", "--steps", "120,60", "--out", str(out), "--workers", "1", "--no-report",
    )  # fmt: skip
    assert code == 0, stdout
    for budget in (120, 60):
        summary = load_summary(out / f"T{budget}")
        assert summary["steps"] == budget and set(summary["methods"]) == {"lawnmower", "greedy"}
    text = (out / "budgets.md").read_text()
    assert text.index("### T = 120 steps") < text.index("### T = 60 steps")
    assert text.count("| greedy | 2 |") == 2


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--methods", "sweep,zigzag"), "unknown method(s) 'zigzag'; choose from sweep"),
        (("--steps", "100,x"), "--steps takes integers separated by commas"),
        (("--steps", "100,100"), "--steps needs distinct budgets"),
        (("--steps", "0"), "EvalConfig.budget_steps = 0 is out of range"),
        (("--steps", "-5"), "EvalConfig.budget_steps = -5 is out of range"),
        (("--backend", "dask"), "backend = 'dask' is not allowed"),
        (("--maps", "nowhere_preset"), "neither an existing folder or .npz file nor a preset"),
    ],
)
def test_cli_refuses_bad_input(args, message, tmp_path, monkeypatch, capsys) -> None:
    code, _, err = _cli(monkeypatch, capsys, "evaluate", "--out", str(tmp_path), *args)
    assert code == 2
    assert message in err
    assert not (tmp_path / "summary.json").exists()


def test_cli_report_on_an_empty_folder_says_what_to_do(tmp_path, monkeypatch, capsys) -> None:
    code, _, err = _cli(monkeypatch, capsys, "report", str(tmp_path))
    assert code == 2 and "run 'aoisearch evaluate" in err


def test_work_units_carry_the_maps_no_fly_zones() -> None:
    from aoisearch.experiments.runner import EvalConfig, plan_units
    from aoisearch.scenario import load_maps

    maps = load_maps("nofly", count=2)
    config = EvalConfig(maps="nofly", methods=("lawnmower",), num_seeds=1, budget_steps=10)
    units = plan_units(config, maps, single_thread=True)
    for grid in units[0].maps:
        assert grid.nofly is not None and grid.nofly.any()
        assert any(np.array_equal(grid.nofly, m.nofly) for m in maps)
