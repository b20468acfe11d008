"""Runs never overwrite silently; a resume refuses other settings and fewer steps; no update, no
final weights. Each case is one the issue-17 review found accepted silently."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from safetensors.torch import load_file

from aoisearch.errors import ConfigError
from aoisearch.training.driver import RunConfig, run_training

from .test_train import exp_trainer, nav_trainer


def checkpoint_dirs(out: Path) -> list[Path]:
    """The complete checkpoints of a run (as the docs describe the layout)."""
    return sorted((out / "checkpoints").glob("step-*"))


RUN = RunConfig(steps=256, round_steps=128, log_every=128, progress=False, eval_episodes=4)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory, tiny_maps: list, tiny_eval_maps: list):
    out = tmp_path_factory.mktemp("finished")
    run_training(exp_trainer(tiny_maps, tiny_eval_maps), RUN, out)
    return out


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_a_second_run_into_a_finished_run_is_refused(
    finished: Path, tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    out = _copy(finished, tmp_path / "run")
    before = load_file(out / "exploit.safetensors")
    with pytest.raises(ConfigError, match=r"already holds a training run \(a checkpoint at step"):
        run_training(exp_trainer(tiny_maps, tiny_eval_maps), RUN, out)
    after = load_file(out / "exploit.safetensors")
    assert all((before[k] == after[k]).all() for k in before)


def test_final_weights_alone_mark_a_run(tmp_path: Path, tiny_maps: list, finished: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    for name in ("exploit.safetensors", "exploit.json"):
        (out / name).write_bytes((finished / name).read_bytes())
    with pytest.raises(ConfigError, match="--resume to continue it, or --overwrite"):
        run_training(exp_trainer(tiny_maps, tiny_maps), RUN, out)


def test_overwrite_starts_afresh_and_resume_with_overwrite_is_refused(
    finished: Path, tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    out = _copy(finished, tmp_path / "run")
    with pytest.raises(ConfigError, match="exclude each other"):
        run_training(exp_trainer(tiny_maps, tiny_eval_maps), RUN, out, resume=True, overwrite=True)
    summary = run_training(exp_trainer(tiny_maps, tiny_eval_maps), RUN, out, overwrite=True)
    assert not summary["resumed"] and summary["steps"] == RUN.steps
    assert [d.name for d in checkpoint_dirs(out)] == ["step-000000000128", "step-000000000256"]


def test_resume_with_another_seed_is_refused_naming_it(
    finished: Path, tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    out = _copy(finished, tmp_path / "run")
    other = dataclasses.replace(RUN, seed=5, steps=512)
    with pytest.raises(ConfigError, match=r"run\.seed = 0 in the checkpoint, 5 now"):
        run_training(exp_trainer(tiny_maps, tiny_eval_maps), other, out, resume=True)
    moved = dataclasses.replace(RUN, round_steps=64, maps_seed=3, steps=512)
    with pytest.raises(ConfigError, match=r"run\.maps_seed = 1000 .*run\.round_steps = 128"):
        run_training(exp_trainer(tiny_maps, tiny_eval_maps), moved, out, resume=True)


def test_resume_with_steps_below_the_checkpoint_is_refused(
    finished: Path, tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    out = _copy(finished, tmp_path / "run")
    fewer = dataclasses.replace(RUN, steps=200)
    with pytest.raises(ConfigError, match=r"--steps 200: its checkpoint is at step 256"):
        run_training(exp_trainer(tiny_maps, tiny_eval_maps), fewer, out, resume=True)
    # more steps extend the run
    longer = dataclasses.replace(RUN, steps=384)
    summary = run_training(exp_trainer(tiny_maps, tiny_eval_maps), longer, out, resume=True)
    assert summary["resumed"] and summary["steps"] == 384


def test_steps_below_learning_starts_are_refused_before_training(
    tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    trainer = nav_trainer(tiny_maps, tiny_eval_maps)  # learning_starts = 200
    with pytest.raises(ConfigError, match="--steps 160 is not above learning_starts = 200"):
        run_training(trainer, dataclasses.replace(RUN, steps=160), tmp_path)
    assert not (tmp_path / "checkpoints").exists()


def test_a_run_without_an_update_writes_no_final_weights(
    tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    # A2C updates every rollout (8 lanes x 8 steps = 64 env steps): 32 steps make none
    trainer = exp_trainer(tiny_maps, tiny_eval_maps)
    short = dataclasses.replace(RUN, steps=32, round_steps=32)
    with pytest.raises(ConfigError, match=r"made no update in 32 steps.*learning_starts"):
        run_training(trainer, short, tmp_path)
    assert not (tmp_path / "exploit.safetensors").exists()
    assert checkpoint_dirs(tmp_path)  # the resumable checkpoint is kept


def test_a_corrupt_newest_checkpoint_falls_back_to_the_one_before(
    finished: Path, tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    out = _copy(finished, tmp_path / "run")
    newest = checkpoint_dirs(out)[-1]
    (newest / "checkpoint.state.safetensors").write_bytes(b"garbage")
    with pytest.warns(UserWarning, match="skipping checkpoint"):
        summary = run_training(exp_trainer(tiny_maps, tiny_eval_maps), RUN, out, resume=True)
    assert summary["resumed"]
    assert [d.name for d in checkpoint_dirs(out)][-1] == newest.name
