"""Training runs on tiny maps: exact resume, and learning that beats a random policy."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from aoisearch.agents.algorithms.a2c import A2CConfig
from aoisearch.agents.algorithms.ddqn import DDQNConfig
from aoisearch.envs.config import ExploitEnvConfig, NavigateEnvConfig, StartConfig
from aoisearch.sim import HandoverConfig
from aoisearch.training.driver import RunConfig, run_training
from aoisearch.training.evaluate import run_episodes
from aoisearch.training.exploit import ExploitTrainer
from aoisearch.training.logger import read_scalars
from aoisearch.training.navigate import NavigateTrainer
from aoisearch.training.references import random_actions, world_act_fn

NAV_ENV = NavigateEnvConfig(
    handover=HandoverConfig(navigate_max_steps=60),
    start=StartConfig(carry_knowledge=True, warmup_max_steps=40),
)
EXP_ENV = ExploitEnvConfig(handover=HandoverConfig(exploit_max_steps=80, check_every=40))


def nav_trainer(maps: list, eval_maps: list, **changes: object) -> NavigateTrainer:
    config = DDQNConfig(
        num_envs=8, batch_size=16, buffer_size=8 * 300, seq_len=6, burn_in=1, n_step=3,
        learning_starts=200, epsilon_decay_steps=6_000, target_update_every=50,
    )  # fmt: skip
    return NavigateTrainer(
        dataclasses.replace(config, **changes), NAV_ENV, maps, eval_maps, seed=1, eval_episodes=16
    )


def exp_trainer(maps: list, eval_maps: list, **changes: object) -> ExploitTrainer:
    config = A2CConfig(num_envs=8, rollout_steps=8, imitation_steps=600, lr=1e-3)
    return ExploitTrainer(
        dataclasses.replace(config, **changes), EXP_ENV, maps, eval_maps, seed=1, eval_episodes=16
    )


class KilledError(Exception):
    """Stands for the process being killed right after its first checkpoint."""


def kill_after_first_round(step: int) -> None:
    raise KilledError(step)


@pytest.mark.parametrize("task", ["navigate", "exploit"])
def test_resume_after_a_kill_equals_an_uninterrupted_run(
    task: str, tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    make = nav_trainer if task == "navigate" else exp_trainer
    run = RunConfig(steps=1_200, round_steps=400, log_every=160, progress=False, eval_episodes=16)
    full = run_training(make(tiny_maps, tiny_eval_maps), run, tmp_path / "full")
    with pytest.raises(KilledError):
        run_training(
            make(tiny_maps, tiny_eval_maps),
            run,
            tmp_path / "cut",
            on_round_end=kill_after_first_round,
        )
    resumed = run_training(make(tiny_maps, tiny_eval_maps), run, tmp_path / "cut", resume=True)
    assert resumed["resumed"] and not full["resumed"]
    a = load_file(tmp_path / "full" / f"{task}.safetensors")
    b = load_file(tmp_path / "cut" / f"{task}.safetensors")
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    assert read_scalars(tmp_path / "full") == read_scalars(tmp_path / "cut")
    assert (tmp_path / "cut" / "training_curve.png").stat().st_size > 0
    assert (tmp_path / "full" / "tb").is_dir()


def test_resume_refuses_another_configuration(
    tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    from aoisearch.errors import ConfigError

    run = RunConfig(steps=400, round_steps=400, progress=False, eval_episodes=16)
    run_training(nav_trainer(tiny_maps, tiny_eval_maps), run, tmp_path)
    longer = dataclasses.replace(run, steps=800)
    with pytest.raises(ConfigError, match=r"other settings \(config.lr = 0.0005 in the checkp"):
        run_training(nav_trainer(tiny_maps, tiny_eval_maps, lr=1e-4), longer, tmp_path, resume=True)


@pytest.mark.slow
def test_navigation_learns_to_beat_random(
    tiny_maps: list, tiny_eval_maps: list, tmp_path: Path
) -> None:
    trainer = nav_trainer(tiny_maps, tiny_eval_maps)
    run = RunConfig(steps=16_000, round_steps=16_000, progress=False, eval_episodes=32)
    run_training(trainer, run, tmp_path)
    learned = run_episodes(trainer.eval_env, trainer.greedy_fn(), 32, seed=5)
    world = trainer.eval_env.world
    baseline = run_episodes(trainer.eval_env, world_act_fn(world, random_actions), 32, seed=5)
    assert learned["success_rate"] >= baseline["success_rate"] + 0.3
    assert learned["episode_return"] > baseline["episode_return"] + 300


@pytest.mark.slow
def test_exploitation_learns_to_beat_random(
    tiny_maps: list, tiny_eval_maps: list, tmp_path: Path
) -> None:
    trainer = exp_trainer(tiny_maps, tiny_eval_maps, imitation_steps=20_000)
    run = RunConfig(steps=30_000, round_steps=30_000, progress=False, eval_episodes=32)
    run_training(trainer, run, tmp_path)
    learned = run_episodes(trainer.eval_env, trainer.policy_fn(), 32, seed=5)
    world = trainer.eval_env.world
    baseline = run_episodes(trainer.eval_env, world_act_fn(world, random_actions), 32, seed=5)
    assert learned["episode_return"] > baseline["episode_return"] + 300
    assert learned["episode_aoi_mass"] > 1.2 * baseline["episode_aoi_mass"]


@pytest.mark.slow
def test_cli_resume_after_sigkill_equals_uninterrupted(tmp_path: Path, tiny_maps: list) -> None:
    """A real ``kill -9`` of ``aoisearch train navigate`` mid-run, then ``--resume``."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from aoisearch.scenario.io import save_map
    from aoisearch.training.presets import get_preset, preset_to_toml

    folder = tmp_path / "maps"
    folder.mkdir()
    for i, m in enumerate(tiny_maps):
        save_map(folder / f"m{i}.npz", m)
    preset = get_preset("navigate", "fast")
    small = dataclasses.replace(
        preset,
        ddqn=nav_trainer(tiny_maps, tiny_maps).config,
        env=NAV_ENV,
        run=dataclasses.replace(preset.run, eval_episodes=8, log_every=200),
    )
    config = tmp_path / "tiny.toml"
    config.write_text(preset_to_toml(small))
    base = [
        str(Path(sys.executable).parent / "aoisearch"), "train", "navigate",
        "--config", str(config), "--maps", str(folder), "--eval-maps", str(folder),
        "--num-eval-maps", "2", "--steps", "2400", "--round-steps", "600", "--no-progress",
    ]  # fmt: skip
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    subprocess.run([*base, "--out", str(tmp_path / "full")], check=True, env=env)
    cut = tmp_path / "cut"
    proc = subprocess.Popen([*base, "--out", str(cut)], env=env)
    deadline = time.time() + 300
    while not (cut / "checkpoints").is_dir() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # let it run into the next round
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (cut / "navigate.safetensors").exists(), "the run finished before the kill"
    subprocess.run([*base, "--out", str(cut), "--resume"], check=True, env=env)
    a = load_file(tmp_path / "full" / "navigate.safetensors")
    b = load_file(cut / "navigate.safetensors")
    for key in a:
        assert torch.equal(a[key], b[key]), key
