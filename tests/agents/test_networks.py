"""Shapes and recurrent-state semantics of the two-stream network."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from aoisearch.agents.algorithms.a2c import EXPLOIT_NETWORK, ActorCritic
from aoisearch.agents.networks import NetworkConfig, TwoStreamNet
from aoisearch.errors import ConfigError

NAV = NetworkConfig()


@pytest.mark.parametrize("recurrent", [True, False])
@pytest.mark.parametrize(("config", "outputs"), [(NAV, 5), (EXPLOIT_NETWORK, 5), (NAV, 1)])
def test_shapes_for_both_input_layouts(
    config: NetworkConfig, outputs: int, recurrent: bool
) -> None:
    config = dataclasses.replace(config, recurrent=recurrent)
    net = TwoStreamNet(config, outputs)
    B, T = 3, 5
    state = torch.randn(B, T, config.state_size)
    for ego in (torch.randn(B, T, 25, 25), torch.randn(B, T, 625)):
        out, (h, c) = net(state, ego)
        assert out.shape == (B, T, outputs)
        width = 110 if recurrent else 0
        assert h.shape == c.shape == (1, B, width)


def test_paper_sizes() -> None:
    net = TwoStreamNet(NAV, 5)
    assert [m.out_features for m in net.trunk.state_stream if hasattr(m, "out_features")] == [
        64,
        10,
    ]
    assert [m.out_features for m in net.trunk.map_stream if hasattr(m, "out_features")] == [
        100,
        100,
    ]
    assert net.trunk.lstm is not None
    assert net.trunk.lstm.input_size == 110 and net.trunk.lstm.hidden_size == 110
    assert net.trunk.state_stream[0].in_features == 31
    assert net.trunk.map_stream[0].in_features == 625


def test_step_by_step_equals_sequence() -> None:
    torch.manual_seed(0)
    net = TwoStreamNet(NAV, 5)
    state, ego = torch.randn(2, 6, 31), torch.randn(2, 6, 25, 25)
    whole, _ = net(state, ego)
    hidden = net.initial_state(2)
    steps = []
    for t in range(6):
        out, hidden = net(state[:, t : t + 1], ego[:, t : t + 1], hidden)
        steps.append(out)
    torch.testing.assert_close(torch.cat(steps, 1), whole)


def test_starts_reset_the_recurrent_state() -> None:
    torch.manual_seed(0)
    net = TwoStreamNet(NAV, 5)
    state, ego = torch.randn(2, 8, 31), torch.randn(2, 8, 25, 25)
    starts = torch.zeros(2, 8, dtype=torch.bool)
    starts[0, 3] = True
    starts[1, 6] = True
    out, _ = net(state, ego, net.initial_state(2), starts)
    fresh0, _ = net(state[:1, 3:], ego[:1, 3:])
    fresh1, _ = net(state[1:, 6:], ego[1:, 6:])
    torch.testing.assert_close(out[0, 3:], fresh0[0])
    torch.testing.assert_close(out[1, 6:], fresh1[0])
    # Before its own start a lane is unaffected by the other lane's start.
    plain, _ = net(state[1:, :6], ego[1:, :6])
    torch.testing.assert_close(out[1, :6], plain[0])


@pytest.mark.parametrize("shared", [True, False])
def test_actor_critic_shapes(shared: bool) -> None:
    model = ActorCritic(EXPLOIT_NETWORK, 5, shared)
    logits, value, (h, _) = model(torch.randn(4, 7, 29), torch.randn(4, 7, 25, 25))
    assert logits.shape == (4, 7, 5) and value.shape == (4, 7)
    assert h.shape == (1, 4, 110 if shared else 220)


def test_bad_config_is_refused() -> None:
    with pytest.raises(ConfigError, match="state_hidden"):
        NetworkConfig(state_hidden=())
    with pytest.raises(ConfigError, match="lstm_size"):
        NetworkConfig(lstm_size=0)
    assert NetworkConfig.from_dict(NAV.to_dict()) == NAV


def test_center_on_drone_shifts_the_mark_to_the_centre() -> None:
    from aoisearch.agents.networks import center_on_drone

    ego = torch.zeros(3, 5, 5)
    ego[0, 0, 4] = 3.0  # drone in the top-right corner
    ego[0, 1, 4] = 0.7  # the cell below it
    ego[1, 2, 2] = 3.0  # already centred
    ego[2, 1, 1] = 2.0  # no drone mark (a T_L mark only)
    out = center_on_drone(ego)
    assert float(out[0, 2, 2]) == 3.0 and float(out[0, 3, 2]) == pytest.approx(0.7)
    assert float(out[0, 0, 0]) == -0.5  # shifted in from beyond the window: unseen
    assert torch.equal(out[1], ego[1]) and torch.equal(out[2], ego[2])
