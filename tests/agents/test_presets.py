"""Presets, their TOML files and the training CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from aoisearch.envs.navigate import NavigateVectorEnv
from aoisearch.errors import ConfigError
from aoisearch.sim import World
from aoisearch.training.presets import (
    CONFIG_DIR,
    PRESET_NAMES,
    TASKS,
    get_preset,
    load_preset_file,
    preset_to_toml,
)
from aoisearch.training.wrappers.random_targets import RandomTargetVectorEnv
from aoisearch.training.wrappers.shaping import ImagedMass, ShapedVectorEnv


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


def test_imaged_mass_equals_the_world_step(tiny_maps: list) -> None:
    world = World(tiny_maps, 5)
    world.reset(np.arange(5))
    rng = np.random.default_rng(0)
    probe = ImagedMass()
    for _ in range(60):
        probe.before(world)
        info = world.step(rng.integers(0, 5, 5))
        mass, cells, inside = probe.after(world, np.ones(5, dtype=bool))
        np.testing.assert_allclose(mass, info.new_detector, atol=1e-5)
        np.testing.assert_array_equal(cells, info.new_cells)
        assert (inside <= cells).all()


def test_progress_shaping_and_random_targets(tiny_maps: list) -> None:
    base = NavigateVectorEnv(6, maps=tiny_maps)
    env = ShapedVectorEnv(RandomTargetVectorEnv(base, 1.0), "progress", 10.0)
    env.reset(seed=3)
    world = base.world
    plain = NavigateVectorEnv(6, maps=tiny_maps)
    plain.reset(seed=3)
    assert not np.array_equal(world.target_region, plain.world.target_region)
    before = world.pos.copy()
    _, shaped, _, _, _ = env.step(np.full(6, 4))  # hover: no progress, hover penalty only
    _, reward, _, _, _ = plain.step(np.full(6, 4))
    np.testing.assert_allclose(shaped, reward)
    assert np.array_equal(world.pos, before)  # hovered: no progress to reward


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
