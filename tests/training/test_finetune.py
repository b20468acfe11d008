"""Joint fine-tuning inside full missions: routing, learning, output, exact resume, bad input."""

from __future__ import annotations

import json
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
import torch
from safetensors.torch import load_file
from typer.testing import CliRunner

from aoisearch.agents.checkpoint import Checkpoint
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.experiments.runner import mission_seeds
from aoisearch.policies import Phase, RegionController, make_policy
from aoisearch.policies.adaptive import AdaptiveConfig
from aoisearch.policies.learned import weights_dir
from aoisearch.sim import World, WorldConfig
from aoisearch.training.driver import RunConfig, run_training
from aoisearch.training.finetune.config import MissionTrainConfig
from aoisearch.training.finetune.run import evaluate_adaptive, finetune_missions
from aoisearch.training.finetune.trainer import MissionTrainer
from aoisearch.training.logger import read_scalars

SMALL = {"navigate_learning_starts": 40, "navigate_update_every": 16}


def small_config(**changes: object) -> MissionTrainConfig:
    fields = {"budget_steps": 300, "num_missions": 3, **SMALL, **changes}
    return MissionTrainConfig(**fields)  # type: ignore[arg-type]


class ScriptedController(RegionController):
    """Mission b navigates 3 + b % 4 steps, exploits 11, and again; mission 0 is stopped (as by
    the stall rule) at step 141 while navigating, mission 2 at step 150 while exploiting; logs
    the phase each mission acts in (-1: none)."""

    STOPS: ClassVar[dict[int, int]] = {0: 141, 2: 150}

    def reset(self, world: World) -> None:
        super().reset(world)
        self.log: list[np.ndarray] = []

    def _stop_stalled(self, world: World) -> None:
        for b, step in self.STOPS.items():
            self.stopped[b] |= bool(world.steps[b] == step)

    def _hand_over(self, world: World, active: np.ndarray) -> None:
        # the script hands over on its own schedule, stopped missions included
        active, t = ~world.done, self.legs.steps
        nav_len = 3 + np.arange(world.num_missions) % 4
        end_exp = np.flatnonzero(active & (self.phase == int(Phase.EXPLOIT)) & (t >= 11))
        end_nav = np.flatnonzero(active & (self.phase == int(Phase.NAVIGATE)) & (t >= nav_len))
        self._navigate(world, end_exp)
        self._exploit(world, end_nav, world.current_region[end_nav])
        self.log.append(np.where(active & ~self.stopped, self.phase, -1))


def test_each_phase_trains_only_its_own_policy(tiny_maps: list) -> None:
    trainer = MissionTrainer(
        small_config(num_missions=3), tiny_maps, episodes=3, controller_factory=ScriptedController
    )
    rollouts: list[tuple[torch.Tensor, torch.Tensor]] = []
    update = trainer.a2c.update

    def record(r, **kw):  # type: ignore[no-untyped-def]
        rollouts.append((r.valid.clone(), r.terminal | r.truncated))
        return update(r, **kw)

    trainer.a2c.update = record
    trainer.begin_round(123)
    while not trainer.world.done.all():
        trainer.step()
    phases = np.stack(trainer.controller.log, axis=1)  # (B, T) phase each mission acted in
    assert phases.shape == (3, 300)
    nav_phase, exp_phase = int(Phase.NAVIGATE), int(Phase.EXPLOIT)
    assert phases[0, 140] == nav_phase and phases[2, 149] == exp_phase
    assert (phases[0, 141:] == -1).all() and (phases[2, 150:] == -1).all()
    # pi_r's rollouts cover every step once, valid exactly where the mission exploited, and
    # every exploitation leg (also one the stop cut) ends with a terminal or truncated step
    valid = torch.cat([v for v, _ in rollouts], dim=1).numpy()
    ends = torch.cat([e for _, e in rollouts], dim=1).numpy()
    np.testing.assert_array_equal(valid, phases == exp_phase)
    last = valid & ~np.concatenate([valid[:, 1:], np.zeros((3, 1), bool)], axis=1)
    np.testing.assert_array_equal(ends & valid, last)
    assert trainer.exp_transitions == int((phases == int(Phase.EXPLOIT)).sum())
    # pi_n's replay holds exactly the navigate steps, one leg per episode, one final obs per leg
    for b, replay in enumerate(trainer.replay.lanes):
        n = replay.num_pushed
        nav = phases[b] == int(Phase.NAVIGATE)
        legs = int(nav[0]) + int((nav[1:] & ~nav[:-1]).sum())
        stored_valid = replay.valid[:n, 0]
        assert stored_valid.sum() == nav.sum()
        assert (~stored_valid).sum() == legs  # the final observation of every leg
        assert (replay.first[:n, 0] & stored_valid).sum() == legs
        ends = (replay.terminal[:n, 0] | replay.truncated[:n, 0]) & stored_valid
        assert ends.sum() == legs
        np.testing.assert_array_equal(np.flatnonzero(ends) + 1, np.flatnonzero(~stored_valid))
        assert len(set(replay.episode[:n, 0][stored_valid].tolist())) == legs
    assert trainer.nav_transitions == int((phases == int(Phase.NAVIGATE)).sum())
    assert trainer.ddqn.num_updates > 0 and trainer.a2c.num_updates == len(rollouts)


@pytest.fixture(scope="module")
def finetuned(tmp_path_factory: pytest.TempPathFactory, tiny_maps: list, tiny_eval_maps: list):
    out = tmp_path_factory.mktemp("finetune")
    report = finetune_missions(
        small_config(num_missions=4), tiny_maps, tiny_eval_maps, out, episodes=6, eval_seeds=1,
        progress=False,
    )  # fmt: skip
    return out, report


def test_finetuning_changes_both_networks_and_keeps_their_format(finetuned: tuple) -> None:
    out, report = finetuned
    for task in ("navigate", "exploit"):
        before = load_file(weights_dir() / f"{task}.safetensors")
        after = load_file(out / f"{task}.safetensors")
        assert before.keys() == after.keys()
        changed = [k for k in before if not torch.equal(before[k], after[k])]
        assert changed, f"{task} weights did not change"
        meta = json.loads((out / f"{task}.json").read_text())
        source = json.loads((weights_dir() / f"{task}.json").read_text())
        assert meta["network"] == source["network"] and meta["env"] == source["env"]
        assert meta["finetune"]["episodes"] == 6 and meta["finetune"]["updates"] > 0
        assert meta["step"] == source["step"] + meta["finetune"]["transitions"]
        assert len(meta["finetune"]["history"]) == 2  # rounds of 4 and 2 missions
    assert [h["missions"] for h in report["history"]] == [4.0, 2.0]
    assert report["transitions"]["navigate"] + report["transitions"]["exploit"] == 6 * 300
    held = report["held_out"]
    assert held["before"]["weights"] == str(weights_dir()) and held["after"]["weights"] == str(out)
    assert held["before"]["missions"] == held["after"]["missions"] == 4
    assert json.loads((out / "mission_report.json").read_text())["held_out"] == held


def test_the_written_weights_fly_as_adaptive(finetuned: tuple, tiny_eval_maps: list) -> None:
    out, report = finetuned
    policy = make_policy("adaptive", weights=str(out))
    world = World(tiny_eval_maps, 4, WorldConfig(budget_steps=300))
    world.reset(mission_seeds(0, np.arange(4), np.zeros(4, np.int64)), np.arange(4))
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    # the same missions as the report's held-out evaluation "after"
    after = report["held_out"]["after"]["aoi_coverage"]["mean"]
    assert world.aoi_coverage.mean() == pytest.approx(after, abs=1e-12)
    assert world.flown_coverage.min() > 0.0 and world.aoi_coverage.max() > 0.5


def test_held_out_evaluation_equals_the_harness(tiny_eval_maps: list) -> None:
    from aoisearch.experiments.runner import EvalConfig, evaluate, mission_seed

    np.testing.assert_array_equal(
        mission_seeds(7, np.array([0, 1, 3]), np.array([2, 0, 1])),
        [mission_seed(7, 0, 2), mission_seed(7, 1, 0), mission_seed(7, 3, 1)],
    )
    ours = evaluate_adaptive(weights_dir(), AdaptiveConfig(), tiny_eval_maps, num_seeds=2,
                             budget_steps=150)  # fmt: skip
    config = EvalConfig(methods=("adaptive",), num_seeds=2, budget_steps=150, num_workers=1)
    harness = evaluate(config, tiny_eval_maps, progress=False).summary["methods"]["adaptive"]
    for name in ("aoi_coverage", "flown_coverage"):
        assert ours[name]["mean"] == pytest.approx(harness[name]["mean"], abs=1e-6)


class KilledError(Exception):
    """Stands for the process being killed right after its first checkpoint."""


def kill(step: int) -> None:
    raise KilledError(step)


def test_resume_after_a_kill_equals_an_uninterrupted_run(tmp_path: Path, tiny_maps: list) -> None:
    config = small_config(num_missions=2, budget_steps=240)

    def make() -> MissionTrainer:
        return MissionTrainer(config, tiny_maps, episodes=4, seed=3)

    run = RunConfig(steps=4 * 240, round_steps=2 * 240, log_every=160, progress=False)
    full = run_training(make(), run, tmp_path / "full")
    with pytest.raises(KilledError):
        run_training(make(), run, tmp_path / "cut", on_round_end=kill)
    resumed = run_training(make(), run, tmp_path / "cut", resume=True)
    assert resumed["resumed"] and not full["resumed"]
    a, b = (load_file(tmp_path / d / "mission.safetensors") for d in ("full", "cut"))
    assert a.keys() == b.keys() and any(k.startswith("exploit.") for k in a)
    for key in a:
        assert torch.equal(a[key], b[key]), key
    assert read_scalars(tmp_path / "full") == read_scalars(tmp_path / "cut")
    other = MissionTrainer(
        small_config(num_missions=2, budget_steps=240, lr_scale=0.5), tiny_maps, episodes=4
    )
    with pytest.raises(ConfigError, match=r"other settings .*lr_scale = 0.3 in the checkpoint"):
        run_training(other, run, tmp_path / "cut", resume=True)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"num_missions": 0}, "num_missions"),
        ({"budget_steps": -5}, "budget_steps"),
        ({"lr_scale": 0.0}, "lr_scale"),
        ({"epsilon": 1.5}, "epsilon"),
        ({"navigate_update_every": 0}, "navigate_update_every"),
    ],
)
def test_bad_settings_are_refused_by_name(changes: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        MissionTrainConfig(**changes)


def test_missing_weights_are_named(tmp_path: Path, tiny_maps: list) -> None:
    (tmp_path / "navigate.json").write_text("{}")
    config = MissionTrainConfig(adaptive=AdaptiveConfig(weights=str(tmp_path)))
    with pytest.raises(CheckpointError, match=r"navigate\.safetensors.*exploit\.safetensors"):
        MissionTrainer(config, tiny_maps, episodes=1)
    with pytest.raises(ConfigError, match="episodes"):
        MissionTrainer(small_config(), tiny_maps, episodes=0)


def test_cli_trains_and_refuses_bad_input(tmp_path: Path, tiny_maps: list) -> None:
    from aoisearch.cli import app
    from aoisearch.scenario.io import save_map

    for name, chosen in (("train", tiny_maps[:4]), ("held_out", tiny_maps[4:6])):
        (tmp_path / name).mkdir()
        for i, m in enumerate(chosen):
            save_map(tmp_path / name / f"m{i}.npz", m)
    out = tmp_path / "run"
    args = [
        "train", "mission", "--maps", str(tmp_path / "train"), "--eval-maps",
        str(tmp_path / "held_out"), "--episodes", "2", "--budget", "150", "--num-missions", "2",
        "--eval-seeds", "1", "--out", str(out), "--no-progress",
    ]  # fmt: skip
    runner = CliRunner()
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert '"before"' in result.output and (out / "mission_report.json").is_file()
    assert make_policy("adaptive", weights=str(out)).name == "adaptive"
    bad = runner.invoke(app, [*args, "--weights", str(tmp_path / "nowhere")])
    assert isinstance(bad.exception, CheckpointError) and "nowhere" in str(bad.exception)
    bad = runner.invoke(app, [*args, "--episodes", "0"])
    assert isinstance(bad.exception, ConfigError) and "episodes" in str(bad.exception)
    bad = runner.invoke(app, [*args, "--eval-maps", str(tmp_path / "train")])
    assert isinstance(bad.exception, ConfigError) and "held-out" in str(bad.exception)


def test_a_checkpoint_from_before_the_counter_rename_still_resumes(tiny_maps: list) -> None:
    trainer = MissionTrainer(small_config(), tiny_maps, episodes=3)
    state = trainer.train_state()
    state["counter._credit"] = state.pop("counter._unpaid") + 7  # as checkpoints wrote it
    fresh = MissionTrainer(small_config(), tiny_maps, episodes=3)
    fresh.load(Checkpoint(weights=trainer.weights(), meta=trainer.meta(), state=state))
    assert fresh._unpaid == trainer._unpaid + 7 and not hasattr(fresh, "_credit")
