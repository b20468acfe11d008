"""``aoisearch plan`` and ``aoisearch fly`` on the real commands (typer's runner)."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest
from PIL import Image
from pymavlink import mavwp
from tests.field.fake_vehicle import RTL, FakeVehicle, free_udp_port
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.cli.field import parse_pair
from aoisearch.errors import ConfigError, FieldError
from aoisearch.field import ImageryScene
from aoisearch.scenario import save_map

runner = CliRunner()
ORIGIN = "18.54,-72.34"


def test_plan_from_a_map_file(tmp_path: Path, synthetic_scene: ImageryScene) -> None:
    save_map(tmp_path / "field.npz", synthetic_scene.aoi_map())
    out = tmp_path / "plans" / "field.plan"
    result = runner.invoke(
        app,
        ["plan", "--maps", str(tmp_path / "field.npz"), "--method", "lawnmower", "--origin",
         ORIGIN, "--cell-m", "3", "--out", str(out), "--steps", "60", "--seed", "2"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "lawnmower: 60 steps" in result.output
    doc = json.loads(out.read_text())
    commands = [item["command"] for item in doc["mission"]["items"]]
    assert commands[0] == 22 and commands[-1] == 20 and set(commands[1:-1]) == {16}
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out.with_suffix(".waypoints"))) == len(commands) + 1
    # 15 m altitude: a 5-cell footprint of 3 m cells seen with the paper's 53.13° field of view
    assert doc["mission"]["items"][0]["params"][6] == pytest.approx(15.0)


def test_plan_over_the_photo_with_its_picture(tmp_path: Path, photo_path: Path) -> None:
    result = runner.invoke(
        app,
        ["plan", "--scene", str(photo_path), "--metres-per-px", "0.08", "--method", "greedy",
         "--origin", ORIGIN, "--out", str(tmp_path / "tarps.plan"), "--steps", "40",
         "--start", "2,2", "--picture", str(tmp_path / "tarps.png")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "10.0 m footprint" in result.output
    with Image.open(tmp_path / "tarps.png") as picture:
        assert picture.size[0] > 600


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--cell-m", "2"], "exactly one of --maps"),
        (["--scene", "x.jpg", "--maps", "y.npz", "--cell-m", "2"], "exactly one of --maps"),
        (["--scene", "x.jpg"], "--metres-per-px"),
        (["--maps", "y.npz", "--cell-m", "2", "--firmware", "inav"], "ardupilot or px4"),
        (["--maps", "y.npz", "--cell-m", "2", "--method", "nosuch"], "unknown method(s) 'nosuch'"),
    ],
)
def test_plan_refuses_bad_options(tmp_path: Path, args, match) -> None:
    result = runner.invoke(
        app, ["plan", "--method", "lawnmower", "--origin", ORIGIN, "--out", "a.plan", *args]
    )
    assert isinstance(result.exception, ConfigError) and match in str(result.exception)


def test_parse_pair() -> None:
    assert parse_pair("18.5, -72.25", "--origin") == (18.5, -72.25)
    assert parse_pair("2,3", "--start", int) == (2, 3)
    with pytest.raises(ConfigError, match="--origin"):
        parse_pair("18.5", "--origin")


def test_fly_refuses_without_a_heartbeat(tmp_path: Path, synthetic_scene) -> None:
    Image.fromarray(synthetic_scene.image).save(tmp_path / "field.png")
    result = runner.invoke(
        app,
        ["fly", "--connect", f"udpin:127.0.0.1:{free_udp_port()}", "--origin", ORIGIN,
         "--cell-m", "3", "--method", "lawnmower", "--scene", str(tmp_path / "field.png"),
         "--cell-px", "6", "--heartbeat-timeout", "0.3"],
    )  # fmt: skip
    assert isinstance(result.exception, FieldError)
    assert "no vehicle HEARTBEAT" in str(result.exception)


def test_fly_refuses_a_missing_camera_or_grid() -> None:
    base = ["fly", "--connect", "udpin:127.0.0.1:1", "--origin", ORIGIN, "--cell-m", "2"]
    result = runner.invoke(
        app, [*base, "--method", "lawnmower", "--grid", "25x33", "--camera", "99"]
    )
    assert isinstance(result.exception, FieldError) and "camera 99" in str(result.exception)
    result = runner.invoke(app, [*base, "--method", "lawnmower"])
    assert isinstance(result.exception, ConfigError) and "--grid" in str(result.exception)


def test_fly_a_simulated_camera_over_a_scene(tmp_path: Path, synthetic_scene) -> None:
    Image.fromarray(synthetic_scene.image).save(tmp_path / "field.png")
    geo = synthetic_scene.georeference(18.54, -72.34)
    port = free_udp_port()
    lat, lon = geo.centre_latlon(3, 3)
    with FakeVehicle(port, lat, lon) as vehicle:
        result = runner.invoke(
            app,
            ["fly", "--connect", f"udpin:127.0.0.1:{port}", "--origin", ORIGIN, "--cell-m", "3",
             "--method", "lawnmower", "--scene", str(tmp_path / "field.png"), "--cell-px", "6",
             "--steps", "12", "--heartbeat-timeout", "2"],
        )  # fmt: skip
        # RTL is sent without waiting (best effort); on a loaded machine the fake's thread may not
        # have read it yet when the command returns, so give it a moment before stopping the fake.
        deadline = time.monotonic() + 5.0
        while vehicle.modes[-1:] != [RTL] and time.monotonic() < deadline:
            time.sleep(0.01)
    assert result.exit_code == 0, result.output
    # the return-to-home rule is on by default: half the 12 steps out, half back, landed home
    assert re.search(r"done: \d+ cells flown, \d+ targets, landed home", result.output)
    assert geo.cell_of(*vehicle.targets[-1][:2]) == (3, 3)
    assert vehicle.errors == [] and vehicle.modes[-1] == RTL
