"""The fused act-time forward equals the torch networks it was copied from."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from aoisearch.agents import inference
from aoisearch.agents.algorithms.a2c import EXPLOIT_NETWORK, ActorCritic
from aoisearch.agents.inference import DENSE_MIN_ROWS, FusedActor
from aoisearch.agents.networks import NetworkConfig, TwoStreamNet
from aoisearch.sim.constants import DRONE_VALUE, OFF_MAP_VALUE, UNSEEN_VALUE

NAV = NetworkConfig(center_on_drone=True)
CASES = {
    "navigate": lambda: TwoStreamNet(NAV, 5),
    "navigate_uncentred": lambda: TwoStreamNet(dataclasses.replace(NAV, center_on_drone=False), 5),
    "exploit_shared": lambda: ActorCritic(EXPLOIT_NETWORK, 5, shared=True),
    "exploit_separate": lambda: ActorCritic(EXPLOIT_NETWORK, 5, shared=False),
    "no_lstm": lambda: TwoStreamNet(dataclasses.replace(NAV, recurrent=False), 5),
}


def observations(rng: np.random.Generator, batch: int, config: NetworkConfig) -> tuple:
    values = np.array([OFF_MAP_VALUE, UNSEEN_VALUE, 0.0, 0.3, 0.9], np.float32)
    ego = rng.choice(values, (batch, config.map_side, config.map_side)).astype(np.float32)
    for b in range(batch - 1):  # the last mission's map carries no drone mark
        ego[b, rng.integers(config.map_side), rng.integers(config.map_side)] = DRONE_VALUE
    state = rng.uniform(-3, 3, (batch, config.state_size)).astype(np.float32)
    return state, ego


@pytest.mark.parametrize("rows", [6, 30])  # below and above DENSE_MIN_ROWS
@pytest.mark.parametrize("case", sorted(CASES))
def test_fused_equals_torch_over_a_sequence(case: str, rows: int) -> None:
    torch.manual_seed(3)
    model = CASES[case]().eval()
    actor = FusedActor(model)
    rng = np.random.default_rng(5)
    batch = rows + 3
    h, c = actor.initial_state(batch)
    hidden = model.initial_state(batch)
    for step in range(6):
        state, ego = observations(rng, batch, model.config)
        idx = np.sort(rng.choice(batch, rows, replace=False))
        starts = rng.random(rows) < 0.3 if step else np.ones(rows, bool)
        before = h.copy()
        logits = actor(state[idx], ego[idx], idx, starts, (h, c))
        with torch.inference_mode():
            lanes = torch.from_numpy(idx)
            out = model(
                torch.from_numpy(state[idx])[:, None], torch.from_numpy(ego[idx])[:, None],
                (hidden[0][:, lanes], hidden[1][:, lanes]), torch.from_numpy(starts)[:, None],
            )  # fmt: skip
            new_h, new_c = out[-1]
            hidden[0][:, lanes], hidden[1][:, lanes] = new_h, new_c
        np.testing.assert_allclose(logits, out[0][:, 0].numpy(), atol=1e-5, rtol=0)
        n = actor.hidden_size
        np.testing.assert_allclose(h[idx], new_h[0, :, :n].numpy(), atol=1e-5, rtol=0)
        np.testing.assert_allclose(c[idx], new_c[0, :, :n].numpy(), atol=1e-5, rtol=0)
        others = np.setdiff1d(np.arange(batch), idx)
        np.testing.assert_array_equal(h[others], before[others])  # only idx advance


def test_contiguous_weights_give_the_results_of_the_views_from_dense_min_rows() -> None:
    # a forward's results do not depend on which layout its row count picks. On the development
    # machine (MKL's sgemm, AVX-512) they are the same bits from DENSE_MIN_ROWS rows, which keeps
    # every mission of the benchmarks unchanged; that is the BLAS's behaviour, not this code's,
    # so the test holds them equal to float32 rounding only (another CPU may sum in another order)
    torch.manual_seed(4)
    model = CASES["exploit_shared"]().eval()
    rng = np.random.default_rng(2)
    for rows in (DENSE_MIN_ROWS, 33, 64):
        state, ego = observations(rng, rows, model.config)
        out = []
        for dense_from in (DENSE_MIN_ROWS, rows + 1):
            actor = FusedActor(model)
            h, c = actor.initial_state(rows)
            with pytest.MonkeyPatch.context() as patch:
                patch.setattr(inference, "DENSE_MIN_ROWS", dense_from)
                for _ in range(3):
                    logits = actor(state, ego, np.arange(rows), np.zeros(rows, bool), (h, c))
            out.append((logits.copy(), h.copy(), c.copy()))
        for dense, views in zip(out[0], out[1], strict=True):
            np.testing.assert_allclose(dense, views, rtol=1e-6, atol=1e-6)


def test_thread_count_untouched_and_buffers_grow() -> None:
    model = TwoStreamNet(NAV, 5).eval()
    actor = FusedActor(model)
    threads = torch.get_num_threads()
    rng = np.random.default_rng(1)
    for batch in (1, 3, 40):
        state, ego = observations(rng, batch, NAV)
        h, c = actor.initial_state(batch)
        logits = actor(state, ego, np.arange(batch), np.ones(batch, bool), (h, c))
        assert logits.shape == (batch, 5)
    assert torch.get_num_threads() == threads


def test_refuses_other_modules() -> None:
    with pytest.raises(TypeError, match="TwoStreamNet"):
        FusedActor(torch.nn.Linear(3, 4))


class TorchActor:
    """The torch modules themselves behind FusedActor's call signature (the old act path)."""

    def __init__(self, model: torch.nn.Module) -> None:
        self.model = model
        fused = FusedActor(model)
        self.initial_state, self.model_state_size = fused.initial_state, fused.state_size

    def __call__(self, state, ego, idx, starts, hidden, rows=None):
        h, c = hidden
        if rows is not None:  # rows of the whole batch's observations
            state, ego = state[rows], ego[rows]
        state = np.ascontiguousarray(state[:, : self.model_state_size])
        with torch.inference_mode():
            out = self.model(
                torch.from_numpy(state)[:, None], torch.from_numpy(ego)[:, None],
                (torch.from_numpy(h[idx])[None], torch.from_numpy(c[idx])[None]),
                torch.from_numpy(starts)[:, None],
            )  # fmt: skip
        h[idx], c[idx] = out[-1][0][0].numpy(), out[-1][1][0].numpy()
        return out[0][:, 0].numpy()


def test_shipped_adaptive_flies_the_same_actions_as_the_torch_modules() -> None:
    from aoisearch.policies import make_policy
    from aoisearch.scenario import load_maps
    from aoisearch.sim import World, WorldConfig

    maps = load_maps("paper", count=2)
    flown = []
    for backend in ("fused", "torch"):
        policy = make_policy("adaptive")
        if backend == "torch":
            for sub in (policy.navigate_fn, policy.exploit_fn):
                sub.actor = TorchActor(sub.model)
        world = World(maps, 4, WorldConfig(budget_steps=400))
        world.reset(np.arange(4))
        policy.reset(world)
        actions = []
        while not world.done.all():
            actions.append(policy.act(world))
            world.step(actions[-1])
        flown.append(np.stack(actions))
    np.testing.assert_array_equal(flown[0], flown[1])


@pytest.mark.parametrize("rows", [1, 6, DENSE_MIN_ROWS, 30, 151])
@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_forward_gives_the_bits_of_torchs_calls(case: str, rows: int) -> None:
    # the compiled forward calls torch's own sgemm_ and vmstanh_ as torch's addmm and tanh do and
    # computes sigmoid as torch's vectorised loops do: the same bits, which keeps every flown
    # mission unchanged (where the probe finds otherwise it is not used)
    torch.manual_seed(6)
    model = CASES[case]().eval()
    actor = FusedActor(model)
    if actor._compiled is None:
        pytest.skip("torch exposes no sgemm_ and vmstanh_ giving its bits here")
    rng = np.random.default_rng(7)
    batch = rows + 4
    runs = []
    sequence = [observations(rng, batch, model.config) for _ in range(5)]
    masks = [np.sort(rng.choice(batch, rows, replace=False)) for _ in range(5)]
    for backend in (actor._compiled, None):
        actor._compiled = backend
        h, c = actor.initial_state(batch)
        out = []
        for step, ((state, ego), idx) in enumerate(zip(sequence, masks, strict=True)):
            starts = np.full(rows, step == 0)
            out.append(actor(state, ego, idx, starts, (h, c), rows=idx).copy())
        runs.append((np.stack(out), h, c))
    for direct, torch_calls in zip(*runs, strict=True):
        np.testing.assert_array_equal(direct, torch_calls)


def test_pickled_actor_acts_alike() -> None:
    import pickle

    torch.manual_seed(8)
    actor = FusedActor(CASES["exploit_shared"]().eval())
    rng = np.random.default_rng(9)
    state, ego = observations(rng, 5, EXPLOIT_NETWORK)
    h, c = actor.initial_state(5)
    first = actor(state, ego, np.arange(5), np.ones(5, bool), (h, c)).copy()
    copy = pickle.loads(pickle.dumps(actor))
    assert (copy._compiled is None) == (actor._compiled is None)
    h, c = copy.initial_state(5)
    np.testing.assert_array_equal(copy(state, ego, np.arange(5), np.ones(5, bool), (h, c)), first)
