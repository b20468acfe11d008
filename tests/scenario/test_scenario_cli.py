"""``aoisearch scenario ...`` on the real commands (typer's runner and one real subprocess)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.cli.scenario import parse_box, parse_grid, parse_window
from aoisearch.errors import AoiSearchError, ConfigError, ImportFailedError
from aoisearch.scenario import data_path, generate_maps, get_preset, load_map, load_maps

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, ["scenario", *args])


def test_generate_writes_the_preset_maps(tmp_path: Path) -> None:
    result = invoke(
        "generate", "--preset", "sparse", "--count", "3", "--seed", "4", "--out", str(tmp_path)
    )
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "map_000.npz",
        "map_001.npz",
        "map_002.npz",
    ]
    expected = generate_maps(get_preset("sparse"), 3, seed=4)
    for written, generated in zip(load_maps(tmp_path), expected, strict=True):
        assert np.array_equal(written.detector, generated.detector)
        assert written.meta["preset"] == "sparse"


def test_generate_mining(tmp_path: Path) -> None:
    result = invoke("generate", "--preset", "mining", "--out", str(tmp_path))
    assert result.exit_code == 0, result.output
    assert len(list(tmp_path.glob("*.npz"))) == 5


def test_import_then_show(tmp_path: Path) -> None:
    rgb = np.zeros((40, 60, 3), dtype=np.uint8)
    rgb[:20, :30] = (230, 20, 25)
    Image.fromarray(rgb).save(tmp_path / "red.png")
    out = tmp_path / "red.npz"
    result = invoke(
        "import",
        str(tmp_path / "red.png"),
        "--out",
        str(out),
        "--grid",
        "4x6",
        "--rgb-box",
        "200,0,0:255,80,80",
    )
    assert result.exit_code == 0, result.output
    truth = load_map(out).truth
    assert truth.shape == (4, 6) and truth[:2, :3].min() == 1.0 and truth[2:].max() == 0.0
    picture = tmp_path / "red.png.out.png"
    assert invoke("show", str(out), "--out", str(picture)).exit_code == 0
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_import_tarps_and_geojson(tmp_path: Path) -> None:
    tarps = tmp_path / "tarps.npz"
    result = invoke(
        "import",
        str(data_path("haiti_2010_camp_a.jpg")),
        "--out",
        str(tarps),
        "--hsv-box",
        "90,50,50:135,255,255",
    )
    assert result.exit_code == 0, result.output
    assert 0.012 < load_map(tarps).meta["matched_pixel_fraction"] < 0.025
    mine = tmp_path / "mine.npz"
    result = invoke(
        "import",
        str(data_path("madre_de_dios_2024.geojson")),
        "--out",
        str(mine),
        "--grid",
        "90x90",
        "--window",
        "-70.38104,-12.95894,8",
    )
    assert result.exit_code == 0, result.output
    assert load_map(mine).shape == (90, 90) and load_map(mine).truth.mean() > 0.3


@pytest.mark.parametrize(
    ("args", "error", "message"),
    [
        (["generate", "--preset", "nope", "--out", "x"], ConfigError, "unknown preset 'nope'"),
        (["generate", "--count", "-2", "--out", "x"], ConfigError, "--count"),
        (["import", "a.png", "--out", "a.npz", "--grid", "180by180"], ConfigError, "ROWSxCOLS"),
        (
            ["import", "a.png", "--out", "a.npz", "--rgb-box", "1,2:3,4,5"],
            ConfigError,
            "R,G,B:R,G,B",
        ),
        (
            ["import", "a.png", "--out", "a.npz", "--hsv-box", "1,2,x:3,4,5"],
            ConfigError,
            "integers",
        ),
        (
            ["import", "a.bmp", "--out", "a.npz", "--rgb-box", "0,0,0:1,1,1"],
            ConfigError,
            "extensions",
        ),
        (
            ["import", "a.png", "--out", "a.npz", "--window", "1,2,3"],
            ConfigError,
            "GeoJSON files only",
        ),
        (
            ["import", "a.png", "--out", "a.npz", "--hsv-box", "0,0,0:9,9,9"],
            ImportFailedError,
            "does not exist",
        ),
        (["import", "a.geojson", "--out", "a.npz"], ConfigError, "needs --window"),
    ],
)
def test_bad_values_raise_our_errors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], error: type, message: str
) -> None:
    monkeypatch.chdir(tmp_path)
    result = invoke(*args)
    assert isinstance(result.exception, error), result.output
    assert message in str(result.exception)


def test_parsers_are_strict() -> None:
    assert parse_grid("180x180") == (180, 180) and parse_grid(" 12 X 7 ") == (12, 7)
    assert parse_box("90,50,50:135,255,255", "--hsv-box") == ((90, 50, 50), (135, 255, 255))
    assert parse_window("-70.5,-12.9,8") == (-70.5, -12.9, 8.0)
    for text in ("180", "0x5", "-3x4", "1.5x2", "12x7x1"):
        with pytest.raises(ConfigError):
            parse_grid(text)
    for text in ("1,2,3", "1,2,3:4,5", "1,2,3:4,5,6:7,8,9", "-1,2,3:4,5,6", "0,0,0:256,0,0"):
        with pytest.raises(ConfigError):
            parse_box(text, "--rgb-box")
    for text in ("1,2", "a,b,c", "1,2,0"):
        with pytest.raises(ConfigError):
            parse_window(text)


def test_help_explains_every_option() -> None:
    for command in ("generate", "import", "show"):
        result = invoke(command, "--help")
        assert result.exit_code == 0
        assert "--out" in result.output
    assert "--hsv-box" in invoke("import", "--help").output


def test_main_prints_error_and_exits_2(tmp_path: Path) -> None:
    code = "from aoisearch.cli import main; main()"
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            "scenario",
            "import",
            "x.png",
            "--out",
            "y.npz",
            "--grid",
            "9",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("error: --grid must look like ROWSxCOLS")
    assert issubclass(ConfigError, AoiSearchError)
