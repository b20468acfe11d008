"""``aoisearch evaluate --drones 1,2``: one evaluation per K and the side-by-side drones.md."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.errors import ConfigError
from aoisearch.experiments.fleet_report import parse_drones
from aoisearch.scenario import AoiMap, save_map
from aoisearch.testing import random_map

runner = CliRunner()


def test_one_evaluation_per_fleet_size_and_the_table(tmp_path) -> None:
    maps = tmp_path / "maps"
    maps.mkdir()
    for i in range(2):
        grid = random_map(30, 30, seed=40 + i)
        save_map(maps / f"m{i}.npz", AoiMap(grid.truth, grid.detector))
    out = tmp_path / "run"
    args = ["evaluate", "--maps", str(maps), "--methods", "lawnmower,greedy", "--seeds", "1",
            "--steps", "700", "--drones", "1,2", "--workers", "1", "--out", str(out)]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    summaries = [json.loads((out / f"K{k}" / "summary.json").read_text()) for k in (1, 2)]
    assert "drones" not in summaries[0]["methods"]["greedy"]
    assert summaries[1]["methods"]["greedy"]["drones"] == 2
    assert "Several drones" not in (out / "K1" / "report.md").read_text()
    assert "## Several drones per mission (K = 2)" in (out / "K2" / "report.md").read_text()
    table = (out / "drones.md").read_text()
    assert (out / "drones_aoi.png").stat().st_size > 1000
    for name in ("lawnmower", "greedy"):
        one, two = (s["methods"][name]["steps_to_aoi"]["90"]["mean"] for s in summaries)
        assert f"| {name} | 1 | " in table
        row = next(line for line in table.splitlines() if line.startswith(f"| {name} | 2 | "))
        assert f"| {two / one:.2f} |" in row  # the ratio to K = 1
        assert f"| {2 * two:,.0f} |" in row  # drone-steps
        overlap = summaries[1]["methods"][name]["overlap_at_90"]["mean"]
        assert f"| {100 * overlap:.1f} % |" in row


@pytest.mark.parametrize(
    ("text", "message"),
    [("1,x", "integers separated by commas"), ("2,2", "distinct"), ("0,1", "drones per mission")],
)
def test_bad_fleet_sizes_are_refused(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_drones(text)


def test_several_budgets_and_several_fleet_sizes_are_refused(tmp_path) -> None:
    result = runner.invoke(
        app, ["evaluate", "--steps", "100,200", "--drones", "1,2", "--out", str(tmp_path / "o")]
    )
    assert result.exit_code != 0
    assert "not both" in str(result.exception) + result.output
