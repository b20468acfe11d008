"""The belief network: never reads the truth, beats nothing by construction, resumes exactly."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from aoisearch.agents.belief import (
    NUM_CUE_FEATURES,
    NUM_FEATURES,
    BeliefNet,
    BeliefNetConfig,
    UNet,
    belief_features,
    cell_logits,
    load_belief,
    mining_gate,
    net_features,
    pooled_edge,
    pooled_knowledge,
    save_belief,
)
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.policies.belief_cnn import CnnBelief
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import random_map, replace_truth
from aoisearch.training.belief_data import FAMILIES, BeliefSamples
from aoisearch.training.belief_train import (
    MINING_VAL_ROUNDS,
    BeliefTrainConfig,
    auroc,
    evaluate_belief,
    make_samples,
    masked_bce,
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


@pytest.mark.parametrize("family_cue", [False, True])
def test_belief_is_the_same_when_only_the_truth_changes(family_cue: bool) -> None:
    """Scramble test: the logits depend on what the drone knows, never on the ground truth."""
    torch.manual_seed(0)
    model = CnnBelief(BeliefNet(BeliefNetConfig(widths=(4, 8), family_cue=family_cue)))
    maps = [random_map(40, 40, seed=i) for i in range(2)]
    rng = np.random.default_rng(1)
    scrambled = [replace_truth(m, rng.permutation(np.asarray(m.truth).ravel())) for m in maps]
    a, b = _world(maps), _world(scrambled)
    assert np.array_equal(a.seen, b.seen) and not np.array_equal(a.truth, b.truth)
    out_a, out_b = np.zeros((2, 40, 40), np.float32), np.zeros((2, 40, 40), np.float32)
    model.logits(a, np.arange(2), out_a)
    model.logits(b, np.arange(2), out_b)
    assert np.array_equal(out_a, out_b) and np.isfinite(out_a).all()


def test_the_family_cue_counts_zero_readings_of_imaged_cells() -> None:
    seen = np.zeros((1, 4, 4), bool)
    seen[0, :2, :2] = True  # block (0, 0): all four imaged
    seen[0, 2, 2] = True  # block (1, 1): one imaged
    known = np.full((1, 4, 4), 0.0, np.float32)  # unimaged zeros are never read
    known[0, 0, 0], known[0, 0, 1] = 0.001, 0.5  # 0.001 rounds to 0 in the uint8 training data
    known[0, 2, 2] = 0.02
    x = belief_features(seen, known, 2, family_cue=True)
    assert x.shape == (1, NUM_FEATURES + NUM_CUE_FEATURES, 2, 2)
    assert torch.equal(x[:, :NUM_FEATURES], belief_features(seen, known, 2))
    zeros, zero_frac = x[0, NUM_FEATURES].numpy(), x[0, NUM_FEATURES + 1].numpy()
    np.testing.assert_allclose(zeros, [[0.75, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(zero_frac, np.full((2, 2), 3 / 5))
    quantised = np.round(known * 255).astype(np.uint8).astype(np.float32) / 255
    cue_q = belief_features(seen, quantised, 2, family_cue=True)[:, NUM_FEATURES:]
    assert torch.equal(x[:, NUM_FEATURES:], cue_q)  # act time (float) = training (uint8)


def _knowledge(rng, n: int, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Random imaged masks (blobs and a strip, some blocks fully / partly / never imaged) and
    detector values with exact zeros, noise-floor readings and detections."""
    seen = rng.random((n, height, width)) < rng.uniform(0.05, 0.9, size=(n, 1, 1))
    seen[:, : height // 3, : width // 2] |= rng.random((n, 1, 1)) < 0.5
    known = rng.choice([0.0, 0.02, 0.4, 0.95], size=(n, height, width)).astype(np.float32)
    known *= rng.random((n, 1, 1), dtype=np.float32) + 0.5
    known[0] = np.where(known[0] == 0.0, 0.03, known[0])  # one mission without exact zeros
    return seen, known


@pytest.mark.parametrize(("height", "width", "pool"), [(40, 40, 4), (42, 37, 4), (33, 50, 3)])
def test_the_compiled_inputs_equal_the_reference_inputs(height: int, width: int, pool: int) -> None:
    """pooled_knowledge (act time) = belief_features (training), edge blocks of ceil_mode too."""
    rng = np.random.default_rng(height + width)
    seen, known = _knowledge(rng, 4, height, width)
    seen[1] = False  # nothing imaged yet
    ref = belief_features(seen, known, pool, family_cue=True).numpy()
    edge = pooled_edge(height, width, pool)
    for b in range(4):
        out = np.zeros((*ref.shape[2:], ref.shape[1]), np.float32)
        pooled_knowledge(seen[b], known[b], pool, True, edge, out)
        np.testing.assert_allclose(out.transpose(2, 0, 1), ref[b], rtol=0, atol=2e-7)
    out5 = np.full((*ref.shape[2:], NUM_FEATURES), -1.0, np.float32)
    pooled_knowledge(seen[0], known[0], pool, False, edge, out5)  # without the cue: 5 inputs
    np.testing.assert_allclose(out5.transpose(2, 0, 1), ref[0, :NUM_FEATURES], atol=2e-7)


@pytest.mark.parametrize(
    "config",
    [
        BeliefNetConfig(widths=(8, 16, 16)),
        BeliefNetConfig(widths=(8, 16, 16), family_cue=True),
        BeliefNetConfig(widths=(8, 16, 16), mining_expert=True),
    ],
)
def test_the_act_time_belief_equals_the_reference_within_float_rounding(config) -> None:
    """CnnBelief (compiled inputs, channels-last network) = cell_logits(net_features) within
    1e-4 in logits, on either side of the mining gate, one mission at a time or in any batch."""
    torch.manual_seed(1)
    net = BeliefNet(config)
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(3.0)  # logits of a few units, as the trained net's
    world = _world([random_map(42, 37, seed=i) for i in range(2)])
    rng = np.random.default_rng(2)
    seen, known = _knowledge(rng, 2, world.height, world.width)
    known[1] = np.where(rng.random(known[1].shape) < 0.5, 0.0, known[1])  # gated to the expert
    world.seen[:], world.known[:] = seen, known
    model = CnnBelief(net)
    out = np.zeros((2, world.height, world.width), np.float32)
    model.logits(world, np.arange(2), out)
    with torch.no_grad():
        ref = cell_logits(net, net_features(net, seen, known), world.height, world.width).numpy()
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-4)
    alone = np.zeros_like(out)
    model.logits(world, np.array([1]), alone)
    assert np.array_equal(alone[1], out[1]) and not alone[0].any()
    if config.mining_expert:
        assert mining_gate(net_features(net, seen, known)).tolist() == [False, True]


def test_the_mining_expert_predicts_exactly_the_gated_states() -> None:
    torch.manual_seed(0)
    net = BeliefNet(BeliefNetConfig(widths=(4, 8), mining_expert=True))
    seen = np.zeros((3, 16, 16), bool)
    seen[:, :8, :8] = True
    known = np.full((3, 16, 16), 0.3, np.float32)
    known[1, :8, :4] = 0.0  # half the imaged cells read 0: the mining family
    known[2, 0, 0] = 0.0  # 1 of 64: below MINING_GATE
    x = net_features(net, seen, known)
    assert mining_gate(x).tolist() == [False, True, False]
    with torch.no_grad():
        out = net(x)
        trunk = x[:, :NUM_FEATURES]
        assert torch.equal(out[[0, 2]], UNet.forward(net, trunk[[0, 2]]))
        assert net.expert is not None and torch.equal(out[[1]], net.expert(trunk[[1]]))


def test_evaluation_per_family_equals_each_family_alone_and_weights_count_cells() -> None:
    rng = np.random.default_rng(0)
    n = 6
    seen = np.zeros((n, 40, 40), bool)
    for i in range(n):
        r, c = rng.integers(0, 30, size=2)
        seen[i, r : r + 10, c : c + 10] = True
    truth = (rng.random((n, 40, 40)) < 0.3).astype(np.uint8) * 255
    known = np.where(seen, truth, 0).astype(np.uint8)
    family = np.array([0, 1, 0, 1, 1, 0])
    samples = BeliefSamples(
        seen=seen, known=known, truth=truth, step=np.zeros(n, np.int64),
        method=np.zeros(n, np.int64), family=family,
    )  # fmt: skip
    torch.manual_seed(0)
    net = BeliefNet(BeliefNetConfig(widths=(4, 8), family_cue=True))
    both = evaluate_belief(net, samples, chunk=4)
    for f, name in enumerate(FAMILIES):
        alone = evaluate_belief(net, samples.subset(np.flatnonzero(family == f)), chunk=4)
        assert "mining_belief_auroc" not in alone
        for key, value in alone.items():
            assert both[f"{name}_{key}"] == pytest.approx(value, rel=1e-6), key
    logits, label = torch.randn(3, 5, 5), torch.rand(3, 5, 5)
    mask = (torch.rand(3, 5, 5) < 0.5).float()
    twice = masked_bce(logits, label, mask, torch.tensor([1.0, 2.0, 1.0]))
    idx = [0, 1, 1, 2]  # the weight-2 sample counted twice
    assert twice == pytest.approx(float(masked_bce(logits[idx], label[idx], mask[idx])))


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
    with pytest.raises(ConfigError, match="needs expert_epochs >= 1"):
        BeliefTrainConfig(expert_epochs=0)  # the default network has an expert
    with pytest.raises(ConfigError, match="set mining_windows >= 1"):
        BeliefTrainConfig(mining_windows=0)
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
    snapshots=3, max_steps=60, epochs=3, batch_size=2, mining_windows=1, mining_val_windows=1,
    expert_epochs=0,
    mining_weight=2.0, network=BeliefNetConfig(pool=6, widths=(4, 4), family_cue=True),
)  # fmt: skip


TINY_EXPERT = replace(
    TINY, epochs=2, expert_epochs=2,
    network=BeliefNetConfig(pool=6, widths=(4, 4), mining_expert=True),
)  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(("config", "cut"), [(TINY, 1), (TINY_EXPERT, 2), (TINY_EXPERT, 3)])
def test_resume_after_a_kill_gives_the_same_weights(tmp_path, config, cut) -> None:
    """Killed after ``cut`` epochs (for the expert run: at the switch to the expert, and
    inside its epochs), the resumed run ends with the uninterrupted run's weights and logs."""
    whole = train_belief(config, tmp_path / "whole", progress=False)
    train_belief(config, tmp_path / "cut", progress=False, stop_after_epochs=cut)  # killed here
    with pytest.raises(ConfigError, match="already holds a training run"):
        train_belief(config, tmp_path / "cut", progress=False)
    with pytest.raises(ConfigError, match="other settings"):
        train_belief(replace(config, lr=1e-3), tmp_path / "cut", progress=False, resume=True)
    resumed = train_belief(config, tmp_path / "cut", progress=False, resume=True)
    assert whole["epoch"] == resumed["epoch"] == config.total_epochs
    if config.expert_epochs:  # the expert learned from its own (gated) states
        a, _ = load_belief(tmp_path / "whole" / "belief")
        assert a.expert is not None
        assert not torch.equal(a.expert.head.weight, a.head.weight)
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


@pytest.mark.slow
def test_an_expert_on_given_weights_equals_the_expert_of_the_whole_run(tmp_path) -> None:
    """``init_trunk`` takes a trained first U-Net and trains only the expert: on the first U-Net
    of a whole run it ends with that run's weights."""
    train_belief(TINY_EXPERT, tmp_path / "whole", progress=False)
    given = replace(TINY_EXPERT, init_trunk=str(tmp_path / "whole" / "belief"))
    record = train_belief(given, tmp_path / "expert", progress=False)
    assert record["epoch"] == TINY_EXPERT.total_epochs
    a, _ = load_belief(tmp_path / "whole" / "belief")
    b, doc = load_belief(tmp_path / "expert" / "belief")
    assert doc["config"]["init_trunk"] == given.init_trunk
    assert doc["trunk"]["config"]["init_trunk"] is None  # the given weights' own record
    assert doc["trunk"]["val"] == load_belief(tmp_path / "whole" / "belief")[1]["val"]
    for k, v in a.state_dict().items():
        assert torch.equal(v, b.state_dict()[k]), k
    with pytest.raises(ConfigError, match="init_trunk only starts a mining expert"):
        replace(TINY, init_trunk="weights/belief")


def test_the_mining_windows_fly_their_own_methods() -> None:
    """mining_methods: the mining states come from those methods, the generated ones from
    ``methods``; an empty tuple is refused."""
    config = replace(TINY, methods=("lawnmower",), mining_methods=("greedy", "lawnmower"))
    samples = make_samples(config, "val")
    mining = samples.family == FAMILIES.index("mining")
    assert sorted(set(samples.method[mining].tolist())) == [0, 1]
    assert set(samples.method[~mining].tolist()) == {0}
    one = make_samples(replace(config, mining_methods=None), "val")
    assert (one.family == FAMILIES.index("mining")).sum() * 2 == mining.sum()
    with pytest.raises(ConfigError, match="mining_methods"):
        replace(TINY, mining_methods=())
