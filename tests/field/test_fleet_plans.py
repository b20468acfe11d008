"""``aoisearch plan --drones K``: one .plan and one .waypoints per vehicle, distinct vehicle ids."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavwp
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.errors import ConfigError
from aoisearch.field import ImageryScene
from aoisearch.field.fleet_plans import parse_starts, simulate_fleet
from aoisearch.scenario import save_map

runner = CliRunner()
ORIGIN = "18.54,-72.34"


def _plan(tmp_path: Path, scene: ImageryScene, *extra: str):
    save_map(tmp_path / "field.npz", scene.aoi_map())
    args = ["plan", "--maps", str(tmp_path / "field.npz"), "--method", "lawnmower", "--origin",
            ORIGIN, "--cell-m", "3", "--out", str(tmp_path / "plans" / "field.plan"), "--steps",
            "80", *extra]  # fmt: skip
    return runner.invoke(app, args)


def test_each_vehicle_gets_its_own_plan_and_waypoints(
    tmp_path: Path, synthetic_scene: ImageryScene
) -> None:
    result = _plan(tmp_path, synthetic_scene, "--drones", "3", "--seed", "4")
    assert result.exit_code == 0, result.output
    assert "lawnmower, 3 vehicles: 80 steps each" in result.output
    homes = []
    for k in (1, 2, 3):
        plan = tmp_path / "plans" / f"field_vehicle{k}.plan"
        doc = json.loads(plan.read_text())
        commands = [item["command"] for item in doc["mission"]["items"]]
        assert commands[0] == 22 and commands[-1] == 20 and set(commands[1:-1]) == {16}
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(plan.with_suffix(".waypoints"))) == len(commands) + 1
        homes.append(tuple(doc["mission"]["plannedHomePosition"][:2]))
        assert f"vehicle {k}:" in result.output
    assert len(set(homes)) == 3  # three vehicles, three launch points
    assert not (tmp_path / "plans" / "field.plan").exists()


def test_the_vehicles_paths_are_the_fleet_world_s(synthetic_scene: ImageryScene) -> None:
    aoi_map = synthetic_scene.aoi_map()
    mission = simulate_fleet([aoi_map], "greedy", drones=2, seed=1, starts=[[3, 3], [3, 9]])
    assert mission.paths.shape[1:] == (2, 2)
    np.testing.assert_array_equal(mission.paths[0], [[3, 3], [3, 9]])
    assert 0.0 <= mission.overlap < 1.0 and mission.aoi_coverage > 0


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--drones", "3", "--starts", "5,5;6,6"], "gives 2 start cell(s) for 3 vehicles"),
        (["--drones", "2", "--starts", "5,5;x"], "ROW,COL"),
        (["--drones", "0"], "drones per mission must be an integer"),
        (["--drones", "2", "--start", "5,5"], "give their starts with --starts"),
    ],
)
def test_bad_vehicle_options_are_refused(
    tmp_path: Path, synthetic_scene: ImageryScene, extra, match
) -> None:
    result = _plan(tmp_path, synthetic_scene, *extra)
    assert isinstance(result.exception, ConfigError), result.output
    assert match in str(result.exception)


def test_parse_starts() -> None:
    np.testing.assert_array_equal(parse_starts("1,2; 3,4", 2), [[1, 2], [3, 4]])
    assert parse_starts(None, 3) is None
