"""Advantages and returns of the A2C on hand-made trajectories."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from aoisearch.agents.algorithms.a2c import A2C_PRESETS, A2CConfig, sample_actions
from aoisearch.agents.algorithms.td import gae
from aoisearch.errors import ConfigError


def col(*values: float) -> torch.Tensor:
    return torch.tensor(values, dtype=torch.float32)[:, None]


def flags(*values: int) -> torch.Tensor:
    return torch.tensor(values, dtype=torch.bool)[:, None]


def test_n_step_returns_without_episode_end() -> None:
    # gamma 0.5, lambda 1: returns are discounted sums bootstrapped with V(o_3) = 8.
    adv, ret = gae(
        col(1, 2, 4), col(1, 1, 1, 8), flags(0, 0, 0), flags(0, 0, 0), flags(1, 1, 1), 0.5, 1.0
    )
    # R2 = 4 + 0.5*8 = 8; R1 = 2 + 0.5*8 = 6; R0 = 1 + 0.5*6 = 4
    torch.testing.assert_close(ret[:, 0], torch.tensor([4.0, 6.0, 8.0]))
    torch.testing.assert_close(adv[:, 0], torch.tensor([3.0, 5.0, 7.0]))


def test_gae_lambda() -> None:
    # gamma 1, lambda 0.5; deltas: d0 = 1 + 2 - 1 = 2, d1 = 0 + 4 - 2 = 2, d2 = 1 + 0 - 4 = -3
    adv, _ = gae(
        col(1, 0, 1), col(1, 2, 4, 0), flags(0, 0, 0), flags(0, 0, 0), flags(1, 1, 1), 1.0, 0.5
    )
    # A2 = -3; A1 = 2 + 0.5 * -3 = 0.5; A0 = 2 + 0.5 * 0.5 = 2.25
    torch.testing.assert_close(adv[:, 0], torch.tensor([2.25, 0.5, -3.0]))


def test_terminal_truncated_and_autoreset_steps() -> None:
    # Episode A: steps 0-1, terminates at 1. Step 2 is the autoreset step (invalid).
    # Episode B: steps 3-4, truncated at 4 with the final observation o_5 (V = 10) stored next.
    reward = col(1, 2, 99, 3, 4)
    value = col(0.5, 0.5, 7, 0.5, 0.5, 10)
    terminal = flags(0, 1, 0, 0, 0)
    truncated = flags(0, 0, 0, 0, 1)
    valid = flags(1, 1, 0, 1, 1)
    adv, ret = gae(reward, value, terminal, truncated, valid, 0.5, 1.0)
    # A: R1 = 2 (no bootstrap), R0 = 1 + 0.5*2 = 2. Invalid: 0. B: R4 = 4 + 0.5*10 = 9,
    # R3 = 3 + 0.5*9 = 7.5.
    torch.testing.assert_close(ret[:, 0], torch.tensor([2.0, 2.0, 0.0, 7.5, 9.0]))
    torch.testing.assert_close(adv[:, 0], torch.tensor([1.5, 1.5, 0.0, 7.0, 8.5]))


def test_sample_actions_follows_the_probabilities() -> None:
    logits = torch.log(torch.tensor([[0.1, 0.0001, 0.6, 0.2999, 0.0]]).clamp(min=1e-12))
    rng = np.random.default_rng(0)
    draws = np.concatenate([sample_actions(logits, rng) for _ in range(4000)])
    freq = np.bincount(draws, minlength=5) / draws.size
    assert freq[2] == pytest.approx(0.6, abs=0.03) and freq[4] == 0
    assert sample_actions(logits, rng, greedy=True).tolist() == [2]


def test_presets() -> None:
    paper = A2C_PRESETS["paper"]
    assert (paper.lr, paper.num_envs, paper.shared_trunk) == (1e-5, 1, False)
    assert paper.network.state_size == 29
    with pytest.raises(ConfigError, match="gae_lambda"):
        A2CConfig(gae_lambda=2.0)
    assert A2CConfig.from_dict(A2CConfig().to_dict()) == A2CConfig()
