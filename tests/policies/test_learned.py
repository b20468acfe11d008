"""Act-time wrappers: masks, per-mission recurrent state, batched equals single."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from aoisearch.agents.algorithms.a2c import A2C_PRESETS, ActorCritic
from aoisearch.agents.algorithms.ddqn import DDQN_PRESETS
from aoisearch.agents.checkpoint import load_checkpoint, save_checkpoint
from aoisearch.agents.networks import TwoStreamNet
from aoisearch.errors import CheckpointError
from aoisearch.policies.learned import LearnedSubPolicy, load_default_exploiter
from aoisearch.sim import EgoMode, World

ABLATION = {"no_visits": False, "binary_visits": False, "no_ego_map": False}

pytestmark = pytest.mark.usefixtures("single_threaded")


def make_checkpoint(tmp_path: Path, task: str, algorithm: str | None = None) -> Path:
    torch.manual_seed(11)
    algorithm = algorithm or {"navigate": "ddqn", "exploit": "a2c"}[task]
    net = (DDQN_PRESETS if task == "navigate" else A2C_PRESETS)["fast"].network
    if algorithm == "ddqn":
        model: torch.nn.Module = TwoStreamNet(net, 5)
        extra: dict = {"algorithm": algorithm}
    else:
        model = ActorCritic(net, 5, shared=True)
        extra = {"algorithm": algorithm, "shared_trunk": True, "act_mode": "sample"}
    meta = {
        "task": task, "step": 1, "network": net.to_dict(), "state_size": net.state_size,
        "map_side": net.map_side, "num_actions": 5, "env": {"ablation": ABLATION}, **extra,
    }  # fmt: skip
    save_checkpoint(tmp_path / task, model.state_dict(), meta)
    return tmp_path / task


def fly(policy: LearnedSubPolicy, maps: list, seeds: list[int], steps: int, mode: EgoMode) -> list:
    world = World(maps, len(seeds))
    world.reset(seeds)
    world.set_targets(np.full(len(seeds), 8), mode)
    out = []
    for _ in range(steps):
        actions = policy(world, np.ones(len(seeds), dtype=bool))
        out.append(actions.copy())
        world.step(actions)
    return np.stack(out, axis=1)


@pytest.mark.parametrize(
    ("task", "mode"), [("navigate", EgoMode.NAVIGATE), ("exploit", EgoMode.EXPLOIT)]
)
def test_batched_equals_single(task: str, mode: EgoMode, tmp_path: Path, tiny_maps: list) -> None:
    stem = make_checkpoint(tmp_path, task)
    seeds = [3, 4, 5, 6]
    batched = fly(LearnedSubPolicy.load(stem), tiny_maps, seeds, 25, mode)
    for i, seed in enumerate(seeds):
        # a batch of one over the same map (mission i flies map i % num_maps)
        single = fly(LearnedSubPolicy.load(stem), [tiny_maps[i % len(tiny_maps)]], [seed], 25, mode)
        np.testing.assert_array_equal(batched[i], single[0])


def test_mask_and_leg_restarts(tmp_path: Path, tiny_maps: list) -> None:
    policy = LearnedSubPolicy.load(make_checkpoint(tmp_path, "navigate"))
    world = World(tiny_maps, 3)
    world.reset([1, 2, 3])
    world.set_targets(np.full(3, 8), EgoMode.NAVIGATE)
    mask = np.array([True, False, True])
    actions = policy(world, mask)
    assert actions[1] == 4  # masked missions hover
    world.step(actions)
    # mission 0 goes on (its state is carried); a fresh wrapper restarting everything must
    # still agree on mission 2 after a forced reset of it
    h_before = policy._h[0].copy()
    policy(world, mask)
    assert not np.array_equal(policy._h[0], h_before)
    policy.reset([2])
    assert policy._last_step[2] == -2


def test_exploit_checkpoint_refused_as_navigator(tmp_path: Path) -> None:
    stem = make_checkpoint(tmp_path, "exploit")
    with pytest.raises(CheckpointError, match="task"):
        LearnedSubPolicy.load(stem, task="navigate")
    with pytest.raises(CheckpointError, match="shipped weights"):
        load_default_exploiter(tmp_path / "missing")
    assert load_checkpoint(stem).meta["act_mode"] == "sample"


def test_comparisons_run_on_tiny_maps(tmp_path: Path, tiny_maps: list) -> None:
    from aoisearch.training.compare import compare_exploitation, compare_navigation

    nav = compare_navigation(
        LearnedSubPolicy.load(make_checkpoint(tmp_path, "navigate")), tiny_maps,
        episodes=4, num_envs=4, warmup_max_steps=20,
    )  # fmt: skip
    assert nav["straight_line"]["success_rate"] == 1.0
    assert nav["learned"]["episodes"] == 4.0
    exp = compare_exploitation(
        LearnedSubPolicy.load(make_checkpoint(tmp_path, "exploit")), tiny_maps,
        episodes=4, num_envs=4,
    )  # fmt: skip
    assert exp["sweep"]["aoi_mass_mean"] > 0 and exp["random"]["aoi_mass_mean"] > 0
    assert set(exp["paired_vs_sweep"]) == {
        "mean_difference",
        "standard_error",
        "learned_more_fraction",
    }


def test_the_network_follows_the_checkpoint_algorithm_not_the_task(tmp_path: Path) -> None:
    # pi_r trained by a value-based learner: a Q-network that acts greedily.
    policy = LearnedSubPolicy.load(make_checkpoint(tmp_path, "exploit", algorithm="ddqn"))
    assert type(policy.model) is TwoStreamNet and policy.greedy
    policy = LearnedSubPolicy.load(make_checkpoint(tmp_path, "exploit"))
    assert type(policy.model) is ActorCritic and not policy.greedy


def test_an_unknown_algorithm_is_refused_by_name(tmp_path: Path) -> None:
    stem = make_checkpoint(tmp_path, "navigate")
    checkpoint = load_checkpoint(stem)
    checkpoint.meta["algorithm"] = "ppo"
    with pytest.raises(CheckpointError, match=r"'ppo'.*a2c, ddqn"):
        LearnedSubPolicy(checkpoint)
