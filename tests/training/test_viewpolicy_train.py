"""Training the viewpoint scorer: the teacher's labels, returns, resume after a kill."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from aoisearch.errors import ConfigError
from aoisearch.policies.viewpolicy import load_scorer
from aoisearch.training.viewpolicy_train import (
    ViewPolicyTrainConfig,
    returns,
    soft_labels,
    train_viewpolicy,
)

TINY = ViewPolicyTrainConfig(
    presets=("paper",), maps_per_preset=1, budgets=(120, 80), belief="local", iterations=3,
    epochs=1, batch_size=32, explore=0.3,
)  # fmt: skip
TINY_RL = replace(TINY, objective="critic", iterations=2, rl_iterations=1)


def test_soft_labels_prefer_the_teachers_best_and_ignore_unused_slots() -> None:
    worth = np.array([[1.0, 2.0, 0.5, 9.0]])
    valid = np.array([[True, True, True, False]])
    p = soft_labels(worth, valid, 0.25)
    assert p[0, 3] == 0.0 and np.isclose(p.sum(), 1.0)
    assert np.argmax(p) == 1 and np.isclose(p[0, 1] / p[0, 0], 2.0**4)


def test_returns_sum_each_missions_discounted_gains() -> None:
    data = {
        "mission": np.array([0, 1, 0, 0]),
        "step": np.array([0, 0, 10, 30]),
        "mass": np.array([0.0, 0.0, 0.2, 0.5]),
    }
    final = np.array([0.6, 0.4])
    out = returns(data, final, gamma=0.5, time_cost=0.001, budget=40)
    r3 = 0.6 - 0.5 - 0.001 * 10
    r2 = 0.5 - 0.2 - 0.001 * 20 + 0.5**20 * r3
    r0 = 0.2 - 0.001 * 10 + 0.5**10 * r2
    np.testing.assert_allclose(out, [r0, 0.4 - 0.001 * 40, r2, r3])


def test_auc_weighted_returns_count_each_gain_by_the_time_left() -> None:
    data = {"mission": np.array([0, 0]), "step": np.array([0, 10]), "mass": np.array([0.0, 0.2])}
    out = returns(data, np.array([0.6]), gamma=1.0, time_cost=0.0, budget=40, auc_weight=True)
    r1 = 0.4 * (40 - 25) / 40  # gained between step 10 and the end (40): counted at step 25
    np.testing.assert_allclose(out, [0.2 * (40 - 5) / 40 + r1, r1])


def test_the_q_objective_starts_as_the_planner(tmp_path) -> None:
    """Warm start: the first rollout without exploration flies the view planner exactly (its
    network's Q is constant, the margin picks the planner's view)."""
    from aoisearch.policies.viewplan import ViewPlanConfig, ViewPlanPolicy
    from aoisearch.sim import World, WorldConfig
    from aoisearch.training.viewpolicy_train import training_maps

    config = replace(TINY, iterations=1, explore=0.0, budgets=(150,))
    record = train_viewpolicy(config, tmp_path / "run", progress=False)
    maps = training_maps(config)
    B = len(maps) * config.num_seeds
    world = World(maps, B, WorldConfig(budget_steps=150))
    world.reset(10_000 * (config.seed + 1) + np.arange(B), np.arange(B) % len(maps))
    planner = ViewPlanPolicy(ViewPlanConfig(belief="local"))
    planner.reset(world)
    while not world.done.all():
        world.step(planner.act(world))
    assert record["last"]["rollout/aoi"] == float(world.aoi_coverage.mean())
    with pytest.raises(ConfigError, match="objective 'q' is reinforcement learning"):
        replace(TINY, rl_iterations=1)


@pytest.mark.slow
@pytest.mark.parametrize("config", [TINY, TINY_RL], ids=["q", "critic+reinforce"])
def test_resume_after_a_kill_gives_the_same_weights(tmp_path, config) -> None:
    whole = train_viewpolicy(config, tmp_path / "whole", progress=False)
    train_viewpolicy(config, tmp_path / "cut", progress=False, stop_after_iterations=1)  # killed
    with pytest.raises(ConfigError, match="already holds a training run"):
        train_viewpolicy(config, tmp_path / "cut", progress=False)
    with pytest.raises(ConfigError, match="other settings"):
        train_viewpolicy(replace(config, lr=1e-3), tmp_path / "cut", progress=False, resume=True)
    resumed = train_viewpolicy(config, tmp_path / "cut", progress=False, resume=True)
    assert whole["iteration"] == resumed["iteration"] == 3
    a, doc = load_scorer(tmp_path / "whole" / "viewpolicy")
    b, _ = load_scorer(tmp_path / "cut" / "viewpolicy")
    for k, v in a.items():
        assert np.array_equal(v, b[k]), k
    assert doc["iteration"] == 3 and doc["candidates"]["num_score"] == 12
    csv = (tmp_path / "cut" / "scalars.csv").read_text()
    assert csv == (tmp_path / "whole" / "scalars.csv").read_text()
    assert "rollout/aoi" in csv and "train/agree_after" in csv


def test_mining_windows_are_refused_as_training_maps() -> None:
    with pytest.raises(ConfigError, match="mining windows are test maps"):
        ViewPolicyTrainConfig(presets=("mining",))
    with pytest.raises(ConfigError, match="budgets"):
        ViewPolicyTrainConfig(budgets=())


@pytest.mark.slow
def test_cli_trains_and_refuses_bad_budgets(tmp_path) -> None:
    from typer.testing import CliRunner

    from aoisearch.cli import app

    runner = CliRunner()
    out = tmp_path / "run"
    args = ["train", "viewpolicy", "--out", str(out), "--iterations", "1", "--maps-per-preset",
            "1", "--budgets", "60", "--belief", "local", "--no-progress"]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (out / "viewpolicy.safetensors").is_file() and (out / "scalars.csv").is_file()
    params, doc = load_scorer(out / "viewpolicy")
    assert doc["iteration"] == 1 and set(params) >= {"w1", "skip"}
    bad = runner.invoke(app, [*args[:2], "--out", str(tmp_path / "b"), "--budgets", "60,x"])
    assert bad.exit_code != 0 and "--budgets" in str(bad.exception or bad.output)


def _killed_child(k: int, config: ViewPolicyTrainConfig, out) -> int:
    """Fork a trainer that SIGKILLs itself at checkpoint boundary ``k``; its wait status."""
    import os

    from aoisearch.agents import checkpoint as ckpt_mod
    from aoisearch.agents.checkpoint import KILL_AT_BOUNDARY_ENV

    pid = os.fork()
    if pid == 0:  # the child: train until the hook kills it (or to the end)
        code = 1
        try:
            os.environ[KILL_AT_BOUNDARY_ENV] = str(k)
            ckpt_mod._boundaries_passed = 0
            train_viewpolicy(config, out, progress=False)
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return status


@pytest.mark.slow
def test_sigkill_at_checkpoint_boundaries_then_resume(tmp_path) -> None:
    """SIGKILL at a file boundary of the first and of the second checkpoint (after its state,
    its JSON, the commit rename, the pruning): the resumed run ends with the uninterrupted
    run's weights. (Every boundary is covered for the trainer in test_checkpoint_kill.py; a
    subset keeps this one to seconds.)"""
    import os
    import signal

    config = replace(TINY, iterations=2)
    train_viewpolicy(config, tmp_path / "whole", progress=False)
    want, _ = load_scorer(tmp_path / "whole" / "viewpolicy")
    for k in (1, 3, 4, 5, 9):  # 5 boundaries per checkpoint: state, weights, json, commit, prune
        out = tmp_path / f"kill{k}"
        status = _killed_child(k, config, out)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, k
        train_viewpolicy(config, out, progress=False, resume=True)
        got, _ = load_scorer(out / "viewpolicy")
        for key, value in want.items():
            assert np.array_equal(got[key], value), (k, key)
        assert not list((out / "checkpoints").glob(".*")), "a killed write's temporary was kept"
