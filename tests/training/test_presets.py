"""Presets, their TOML files and the training CLI."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from aoisearch.errors import ConfigError
from aoisearch.training.presets import (
    CONFIG_DIR,
    PRESET_NAMES,
    TASKS,
    get_preset,
    load_preset_file,
    preset_to_toml,
)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("name", PRESET_NAMES)
def test_toml_files_are_the_presets(task: str, name: str, tmp_path: Path) -> None:
    preset = get_preset(task, name)
    path = tmp_path / "p.toml"
    path.write_text(preset_to_toml(preset))
    assert load_preset_file(task, path) == preset
    shipped = CONFIG_DIR / f"{task}_{name}.toml"
    assert load_preset_file(task, shipped) == preset, f"regenerate {shipped}"


def test_unknown_preset_and_bad_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown preset"):
        get_preset("navigate", "slow")
    bad = tmp_path / "bad.toml"
    bad.write_text("[ddqn]\nlearning_rate = 3\n")
    with pytest.raises(ConfigError, match="learning_rate"):
        load_preset_file("navigate", bad)


def test_cli_trains_and_resumes(tmp_path: Path, tiny_maps: list) -> None:
    from aoisearch.cli import app
    from aoisearch.scenario.io import save_map

    folder = tmp_path / "maps"
    folder.mkdir()
    for i, m in enumerate(tiny_maps):
        save_map(folder / f"m{i}.npz", m)
    args = [
        "train", "exploit", "--maps", str(folder), "--num-maps", "4", "--steps", "256",
        "--round-steps", "128", "--out", str(tmp_path / "run"), "--no-progress",
        "--eval-maps", str(folder), "--num-eval-maps", "2",
    ]  # fmt: skip
    runner = CliRunner()
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "run" / "exploit.safetensors").is_file()
    assert (tmp_path / "run" / "scalars.csv").is_file()
    result = runner.invoke(app, [*args[:7], "512", *args[8:], "--resume"])
    assert result.exit_code == 0, result.output
    assert '"resumed": true' in result.output
