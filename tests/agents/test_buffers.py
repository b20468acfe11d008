"""Sequence replay: windows never cross an episode boundary unmasked."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from aoisearch.agents.buffers import SequenceReplay
from aoisearch.errors import ConfigError


def fill(replay: SequenceReplay, steps: int, seed: int) -> None:
    """Push a next-step-autoreset stream with random episode lengths on every lane."""
    rng = np.random.default_rng(seed)
    B = replay.num_lanes
    episode = np.arange(B, dtype=np.int64)
    first = np.ones(B, dtype=bool)
    pending_reset = np.zeros(B, dtype=bool)
    next_id = B
    for t in range(steps):
        valid = ~pending_reset
        end = valid & (rng.random(B) < 0.15)
        terminal = end & (rng.random(B) < 0.5)
        truncated = end & ~terminal
        state = np.full((B, 3), t, dtype=np.float32)
        state[:, 1] = episode
        replay.push(
            state,
            np.zeros((B, 2, 2), np.float32),
            first,
            episode,
            rng.integers(0, 5, B),
            rng.random(B).astype(np.float32),
            terminal,
            truncated,
            valid,
        )
        # The obs after a reset step is a new episode's first.
        first = pending_reset.copy()
        new = np.flatnonzero(pending_reset)
        episode[new] = np.arange(next_id, next_id + new.size)
        next_id += new.size
        pending_reset = end


@pytest.mark.parametrize(("length", "burn_in"), [(5, 0), (5, 4), (16, 4)])
def test_windows_never_cross_an_episode_boundary_unmasked(length: int, burn_in: int) -> None:
    replay = SequenceReplay(num_lanes=4, capacity=4 * 50, state_size=3, map_side=2)
    fill(replay, 173, seed=1)  # wraps the ring buffer
    rng = np.random.default_rng(0)
    trained = 0
    for _ in range(50):
        batch = replay.sample(32, length, burn_in, rng)
        ep = batch.episode
        same = ep[:, :-1] == ep[:, 1:]
        unmasked = batch.mask > 0
        # Every trained transition goes from an observation to the next one of its own episode.
        assert bool(same[unmasked].all())
        # ... and to the episode the window starts in: the LSTM, unrolled from the window's first
        # observation, never carries another episode's steps into a trained Q-value.
        assert bool((ep[:, :-1] == ep[:, :1])[unmasked].all())
        # Wherever the episode changes inside a window, the new observation is flagged first.
        assert bool(batch.first[:, 1:][~same].all())
        # Windows are contiguous in time (state[:, 0] holds the step) and the burn-in is masked.
        assert bool((batch.state[:, 1:, 0] - batch.state[:, :-1, 0] == 1).all())
        assert float(batch.mask[:, :burn_in].sum()) == 0
        trained += int(unmasked.sum())
    assert trained > 0


def test_state_dict_round_trip_and_errors() -> None:
    a = SequenceReplay(2, 40, 3, 2)
    fill(a, 30, seed=2)
    b = SequenceReplay(2, 40, 3, 2)
    b.load_state_dict(a.state_dict())
    x = a.sample(8, 5, 0, np.random.default_rng(3))
    y = b.sample(8, 5, 0, np.random.default_rng(3))
    for name in ("state", "action", "reward", "mask", "first"):
        assert torch.equal(getattr(x, name), getattr(y, name))
    with pytest.raises(ConfigError, match="replay field"):
        SequenceReplay(2, 60, 3, 2).load_state_dict(a.state_dict())
    with pytest.raises(ConfigError, match="burn_in"):
        a.sample(1, 5, 5, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="window needs"):
        SequenceReplay(1, 100, 3, 2).sample(1, 5, 0, np.random.default_rng(0))
