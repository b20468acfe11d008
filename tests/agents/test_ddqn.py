"""Double-DQN targets, loss masking and the epsilon schedules."""

from __future__ import annotations

import pytest
import torch

from aoisearch.agents.algorithms.ddqn import DDQN_PRESETS, DDQNConfig, DDQNLearner
from aoisearch.agents.algorithms.td import n_step_double_dqn_targets
from aoisearch.errors import ConfigError


def test_double_dqn_targets_on_a_hand_made_batch() -> None:
    # Online picks the action, the target network values it (not the target's own max).
    # One-step windows (n = 1): the bootstrap is the second observation of each window.
    q_next_online = torch.tensor([[1.0, 5.0, 2.0], [3.0, 0.0, 4.0], [0.0, 9.0, 1.0]])
    q_next_target = torch.tensor([[10.0, 20.0, 30.0], [7.0, 8.0, 6.0], [1.0, 2.0, 3.0]])
    q_online = torch.stack([torch.zeros_like(q_next_online), q_next_online], dim=1)
    q_target = torch.stack([torch.zeros_like(q_next_target), q_next_target], dim=1)
    reward = torch.tensor([[1.0], [-2.0], [5.0]])
    terminal = torch.tensor([[False], [False], [True]])
    truncated = torch.zeros_like(terminal)
    out = n_step_double_dqn_targets(q_online, q_target, reward, terminal, truncated, 0.5, 1)[:, 0]
    # row 0: argmax online = 1 -> 20 -> 1 + 0.5 * 20 = 11
    # row 1: argmax online = 2 -> 6 -> -2 + 0.5 * 6 = 1
    # row 2: terminal -> 5
    torch.testing.assert_close(out, torch.tensor([11.0, 1.0, 5.0]))


def test_paper_preset_is_the_paper() -> None:
    p = DDQN_PRESETS["paper"]
    assert (p.lr, p.batch_size, p.buffer_size, p.gamma) == (1e-3, 32, 2000, 0.95)
    assert (p.epsilon_start, p.epsilon_decay, p.epsilon_min) == (0.95, 0.99, 0.01)
    assert p.seq_len == 5 and p.network.state_size == 31 and p.network.lstm_size == 110


def test_multiplicative_epsilon_schedule() -> None:
    learner = DDQNLearner(DDQN_PRESETS["paper"])
    assert learner.epsilon(0) == pytest.approx(0.95)
    learner.num_updates = 10
    assert learner.epsilon(0) == pytest.approx(0.95 * 0.99**10)
    learner.num_updates = 10_000
    assert learner.epsilon(0) == pytest.approx(0.01)


def test_linear_epsilon_schedule() -> None:
    config = DDQNConfig(epsilon_decay_steps=100, epsilon_start=0.9, epsilon_min=0.1)
    learner = DDQNLearner(config)
    assert learner.epsilon(50) == pytest.approx(0.5)
    assert learner.epsilon(1000) == pytest.approx(0.1)


def test_bad_values_name_the_field() -> None:
    with pytest.raises(ConfigError, match="burn_in"):
        DDQNConfig(seq_len=4, burn_in=4)
    with pytest.raises(ConfigError, match="gamma"):
        DDQNConfig(gamma=1.5)
    assert DDQNConfig.from_dict(DDQNConfig().to_dict()) == DDQNConfig()


def test_n_step_targets_on_a_hand_made_window() -> None:
    # One window of 4 transitions, 5 observations, 2 actions; gamma 0.5, n = 2.
    q_online = torch.tensor([[[0.0, 1.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]]])
    q_target = torch.tensor([[[9.0, 9.0], [4.0, 8.0], [2.0, 6.0], [10.0, 20.0], [3.0, 5.0]]])
    reward = torch.tensor([[1.0, 2.0, 3.0, 4.0]])
    terminal = torch.tensor([[False, False, True, False]])
    truncated = torch.zeros(1, 4, dtype=torch.bool)
    out = n_step_double_dqn_targets(q_online, q_target, reward, terminal, truncated, 0.5, 2)
    # j=0: 1 + 0.5*2 + 0.25 * Q_t(o2, argmax Q_o(o2) = 1) = 2 + 0.25*6 = 3.5
    # j=1: 2 + 0.5*3, then the episode terminated at 2: no bootstrap = 3.5
    # j=2: 3 (terminal) ; j=3: 4 + 0.5 * Q_t(o4, 1) = 4 + 2.5 = 6.5 (window end: one step)
    torch.testing.assert_close(out, torch.tensor([[3.5, 3.5, 3.0, 6.5]]))
    truncated[0, 0] = True  # cut after j=0: bootstrap from o1 (argmax online 0 -> 4)
    out = n_step_double_dqn_targets(q_online, q_target, reward, terminal, truncated, 0.5, 2)
    assert float(out[0, 0]) == 1.0 + 0.5 * 4.0
