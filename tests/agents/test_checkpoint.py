"""Checkpoints: atomic writes, exact round trips, refusal of mismatched or corrupt files."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from aoisearch.agents import checkpoint as ckpt_mod
from aoisearch.agents.algorithms.ddqn import DDQN_PRESETS, DDQNLearner
from aoisearch.agents.checkpoint import (
    load_checkpoint,
    load_optimizer_tensors,
    load_rng_tensors,
    optimizer_tensors,
    paths,
    rng_tensors,
    save_checkpoint,
)
from aoisearch.agents.networks import NetworkConfig
from aoisearch.errors import CheckpointError
from aoisearch.policies.learned import LearnedSubPolicy
from aoisearch.sim import EgoMode, World


def nav_meta(net: NetworkConfig, step: int = 7) -> dict:
    return {
        "task": "navigate",
        "algorithm": "ddqn",
        "step": step,
        "network": net.to_dict(),
        "state_size": net.state_size,
        "map_side": net.map_side,
        "num_actions": 5,
        "env": {"ablation": {"no_visits": False, "binary_visits": False, "no_ego_map": False}},
    }


def test_round_trip_gives_identical_actions(tmp_path: Path, tiny_maps: list) -> None:
    torch.manual_seed(3)
    learner = DDQNLearner(DDQN_PRESETS["fast"])
    net = learner.config.network
    save_checkpoint(tmp_path / "nav", learner.online.state_dict(), nav_meta(net))
    assert not list(tmp_path.glob("*.tmp"))
    loaded = load_checkpoint(tmp_path / "nav.json", task="navigate", network=net)
    for k, v in learner.online.state_dict().items():
        assert torch.equal(loaded.weights[k], v)
    policy = LearnedSubPolicy(loaded)
    world = World(tiny_maps, 6)
    world.reset(np.arange(6))
    world.set_targets(np.full(6, 8), EgoMode.NAVIGATE)
    mask = np.ones(6, dtype=bool)
    hidden = learner.online.initial_state(6)
    first = torch.ones(6, dtype=torch.bool)
    rng = np.random.default_rng(0)
    for _ in range(12):
        obs = world.observe()
        state, ego = torch.from_numpy(obs.state.copy()), torch.from_numpy(obs.ego.copy())
        expected, hidden = learner.act(state, ego, hidden, first, 0.0, rng)
        got = policy(world, mask)
        np.testing.assert_array_equal(got, expected)
        world.step(got)
        first = torch.zeros(6, dtype=torch.bool)


def test_mismatch_is_refused(tmp_path: Path) -> None:
    net = NetworkConfig()
    save_checkpoint(tmp_path / "nav", {"w": torch.zeros(2)}, nav_meta(net))
    with pytest.raises(CheckpointError, match="network"):
        load_checkpoint(tmp_path / "nav", network=dataclasses.replace(net, lstm_size=64))
    with pytest.raises(CheckpointError, match="state_size"):
        load_checkpoint(tmp_path / "nav", state_size=29)
    with pytest.raises(CheckpointError, match="task"):
        load_checkpoint(tmp_path / "nav", task="exploit")
    with pytest.raises(CheckpointError, match="num_actions"):
        load_checkpoint(tmp_path / "nav", num_actions=4)
    with pytest.raises(CheckpointError, match="training state"):
        load_checkpoint(tmp_path / "nav", with_state=True)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "other")


def test_weights_that_do_not_fit_are_refused(tmp_path: Path) -> None:
    net = NetworkConfig()
    save_checkpoint(tmp_path / "nav", {"w": torch.zeros(2)}, nav_meta(net))
    with pytest.raises(CheckpointError, match="do not fit"):
        LearnedSubPolicy(load_checkpoint(tmp_path / "nav"))


def test_corrupt_and_mixed_files_are_refused(tmp_path: Path) -> None:
    net = NetworkConfig()
    save_checkpoint(tmp_path / "a", {"w": torch.zeros(2)}, nav_meta(net, step=1))
    save_checkpoint(tmp_path / "b", {"w": torch.ones(2)}, nav_meta(net, step=2))
    w_a, _, j_a = paths(tmp_path / "a")
    w_b, _, _ = paths(tmp_path / "b")
    w_a.write_bytes(w_b.read_bytes())  # weights of step 2 beside the JSON of step 1
    with pytest.raises(CheckpointError, match="step 2"):
        load_checkpoint(tmp_path / "a")
    w_a.write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="safetensors"):
        load_checkpoint(tmp_path / "a")
    j_a.write_text("{not json")
    with pytest.raises(CheckpointError, match="JSON"):
        load_checkpoint(tmp_path / "a")
    j_a.write_text(json.dumps({"format": "other"}))
    with pytest.raises(CheckpointError, match="not an aoisearch checkpoint"):
        load_checkpoint(tmp_path / "a")


def test_failed_write_keeps_the_previous_checkpoint(tmp_path: Path, monkeypatch) -> None:
    net = NetworkConfig()
    save_checkpoint(tmp_path / "c", {"w": torch.zeros(2)}, nav_meta(net, step=1))

    def boom(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(ckpt_mod, "save_file", boom)
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(tmp_path / "c", {"w": torch.ones(2)}, nav_meta(net, step=2))
    monkeypatch.undo()
    loaded = load_checkpoint(tmp_path / "c")
    assert loaded.step == 1 and torch.equal(loaded.weights["w"], torch.zeros(2))
    assert not list(tmp_path.glob(".*tmp"))


def test_optimizer_and_rng_state_round_trip() -> None:
    torch.manual_seed(0)
    model = torch.nn.Linear(3, 2)
    opt = torch.optim.Adam(model.parameters(), lr=0.1)
    model(torch.randn(4, 3)).sum().backward()
    opt.step()
    tensors = optimizer_tensors(opt, "optim")
    clone = torch.nn.Linear(3, 2)
    clone.load_state_dict(model.state_dict())
    opt2 = torch.optim.Adam(clone.parameters(), lr=0.1)
    load_optimizer_tensors(opt2, tensors, "optim")
    x = torch.randn(4, 3)
    for m, o in ((model, opt), (clone, opt2)):
        o.zero_grad()
        m(x).sum().backward()
        o.step()
    torch.testing.assert_close(model.weight, clone.weight, rtol=0, atol=0)
    gen = np.random.default_rng(5)
    gen.random(3)
    saved = rng_tensors(gen, "rng")
    expected = (gen.random(4), torch.rand(2))
    other = np.random.default_rng(99)
    load_rng_tensors(other, saved, "rng")
    np.testing.assert_array_equal(other.random(4), expected[0])
    assert torch.equal(torch.rand(2), expected[1])
