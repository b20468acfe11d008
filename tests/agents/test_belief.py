"""The belief network: never reads the truth, beats nothing by construction, resumes exactly."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from aoisearch.agents.belief import BeliefNet, BeliefNetConfig, load_belief, save_belief
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.policies.belief_cnn import CnnBelief
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import random_map, replace_truth
from aoisearch.training.belief_train import (
    MINING_VAL_ROUNDS,
    BeliefTrainConfig,
    auroc,
    mining_split,
    train_belief,
)


def _world(maps) -> World:
    world = World(maps, 2, WorldConfig(budget_steps=50))
    world.reset([3, 4])
    rng = np.random.default_rng(0)
    for _ in range(40):
        world.step(rng.integers(0, 4, size=2))
    return world


def test_belief_is_the_same_when_only_the_truth_changes() -> None:
    """Scramble test: the logits depend on what the drone knows, never on the ground truth."""
    torch.manual_seed(0)
    model = CnnBelief(BeliefNet(BeliefNetConfig(widths=(4, 8))))
    maps = [random_map(40, 40, seed=i) for i in range(2)]
    rng = np.random.default_rng(1)
    scrambled = [replace_truth(m, rng.permutation(np.asarray(m.truth).ravel())) for m in maps]
    a, b = _world(maps), _world(scrambled)
    assert np.array_equal(a.seen, b.seen) and not np.array_equal(a.truth, b.truth)
    out_a, out_b = np.zeros((2, 40, 40), np.float32), np.zeros((2, 40, 40), np.float32)
    model.logits(a, np.arange(2), out_a)
    model.logits(b, np.arange(2), out_b)
    assert np.array_equal(out_a, out_b) and np.isfinite(out_a).all()


def test_weights_round_trip_and_bad_files_are_refused(tmp_path) -> None:
    net = BeliefNet(BeliefNetConfig(widths=(4, 8)))
    save_belief(tmp_path / "b", net, {"epoch": 1})
    loaded, doc = load_belief(tmp_path / "b")
    assert doc["epoch"] == 1 and doc["network"]["widths"] == [4, 8]
    for k, v in net.state_dict().items():
        assert torch.equal(v, loaded.state_dict()[k])
    with pytest.raises(CheckpointError, match="aoisearch train belief"):
        load_belief(tmp_path / "missing")


def test_auroc_matches_the_pair_count() -> None:
    rng = np.random.default_rng(0)
    scores, labels = rng.integers(0, 5, 60).astype(float), rng.random(60) < 0.4
    pairs = [
        1.0 if p > n else 0.5 if p == n else 0.0 for p in scores[labels] for n in scores[~labels]
    ]
    assert auroc(scores, labels) == pytest.approx(np.mean(pairs))


def test_training_maps_are_never_the_test_maps() -> None:
    with pytest.raises(ConfigError, match="mining windows are test maps"):
        BeliefTrainConfig(presets=("paper", "mining"))
    with pytest.raises(ConfigError, match="mining_windows"):
        BeliefTrainConfig(mining_windows=33)  # 20 of the 52 training windows validate
    with pytest.raises(ConfigError, match="split must be 'train' or 'val'"):
        mining_split("test")
    from aoisearch.scenario import load_maps

    train, val = mining_split("train"), mining_split("val")
    assert len(train) == 32 and len(val) == 20 and len(mining_split("train", 4)) == 4
    assert {m.meta["round"] for m in val} == set(MINING_VAL_ROUNDS)
    assert not {m.meta["round"] for m in train} & set(MINING_VAL_ROUNDS)
    names = {m.meta["name"] for m in train} | {m.meta["name"] for m in val}
    assert len(names) == 52 and all(n.startswith("mining_train_") for n in names)
    for test in load_maps("mining") + load_maps("mining-dense"):
        assert all(not np.array_equal(test.truth, m.truth) for m in train + val)


TINY = BeliefTrainConfig(
    presets=("clean",), maps_per_preset=1, val_maps_per_preset=1, methods=("lawnmower",),
    snapshots=3, max_steps=60, epochs=3, batch_size=2, mining_windows=1,
    network=BeliefNetConfig(pool=6, widths=(4, 4)),
)  # fmt: skip


@pytest.mark.slow
def test_resume_after_a_kill_gives_the_same_weights(tmp_path) -> None:
    whole = train_belief(TINY, tmp_path / "whole", progress=False)
    train_belief(TINY, tmp_path / "cut", progress=False, stop_after_epochs=1)  # killed here
    with pytest.raises(ConfigError, match="already holds a training run"):
        train_belief(TINY, tmp_path / "cut", progress=False)
    with pytest.raises(ConfigError, match="other settings"):
        train_belief(replace(TINY, lr=1e-3), tmp_path / "cut", progress=False, resume=True)
    resumed = train_belief(TINY, tmp_path / "cut", progress=False, resume=True)
    assert whole["epoch"] == resumed["epoch"] == 3
    a, _ = load_belief(tmp_path / "whole" / "belief")
    b, _ = load_belief(tmp_path / "cut" / "belief")
    for k, v in a.state_dict().items():
        assert torch.equal(v, b.state_dict()[k]), k
    assert (tmp_path / "cut" / "scalars.csv").read_text() == (
        tmp_path / "whole" / "scalars.csv"
    ).read_text()


@pytest.mark.slow
def test_a_run_killed_after_its_last_checkpoint_writes_the_weights_on_resume(tmp_path) -> None:
    whole = train_belief(TINY, tmp_path / "run", progress=False)
    written = sorted(p.name for p in (tmp_path / "run").glob("belief.*"))
    a, _ = load_belief(tmp_path / "run" / "belief")
    for name in written:  # the kill came between the last checkpoint and the weights
        (tmp_path / "run" / name).unlink()
    resumed = train_belief(TINY, tmp_path / "run", progress=False, resume=True)
    assert sorted(p.name for p in (tmp_path / "run").glob("belief.*")) == written
    assert resumed == whole
    b, _ = load_belief(tmp_path / "run" / "belief")
    for k, v in a.state_dict().items():
        assert torch.equal(v, b.state_dict()[k]), k
