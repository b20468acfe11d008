"""Stepping a native vector env (next-step autoreset) and keeping per-lane episode bookkeeping.

Gymnasium's next-step autoreset: the step after a sub-environment ends only resets it (its
action is ignored, reward 0). :class:`VectorCollector` turns that into the stream the learners
store: for each step of every lane (sub-environment), the observation acted on, whether it
starts an episode, an episode id, and whether the step was a real transition (``valid``), plus
the returns, lengths and outcomes of finished episodes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv

from aoisearch.errors import ConfigError
from aoisearch.types import BoolArray, Float64Array, FloatArray, IntArray


@dataclass
class Transition:
    """One step of every lane (the arrays are fresh)."""

    state: FloatArray  # (B, state_size) observation acted on
    ego: FloatArray  # (B, side, side)
    first: BoolArray  # (B,) that observation starts an episode
    episode: IntArray  # (B,) its episode id
    action: IntArray  # (B,)
    reward: Float64Array  # (B,)
    terminal: BoolArray  # (B,)
    truncated: BoolArray  # (B,)
    valid: BoolArray  # (B,) a real transition (False: the autoreset step)


@dataclass
class EpisodeStats:
    """Finished episodes, accumulated until :meth:`drain`."""

    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    terminated: list[bool] = field(default_factory=list)
    aoi_gain: list[float] = field(default_factory=list)

    def drain(self) -> dict[str, float]:
        """Means of the episodes since the last drain (empty dict if none), then forget them."""
        if not self.returns:
            return {}
        out = {
            "episode_return": float(np.mean(self.returns)),
            "episode_length": float(np.mean(self.lengths)),
            "success_rate": float(np.mean(self.terminated)),
            "episode_aoi_gain": float(np.mean(self.aoi_gain)),
            "episodes": float(len(self.returns)),
        }
        self.__init__()  # type: ignore[misc]
        return out


class VectorCollector:
    """Steps a vector env and keeps each lane's episode bookkeeping (the module docstring).

    Args:
        env: a Gymnasium vector env with next-step autoreset and Dict(state, ego) observations.
    """

    def __init__(self, env: VectorEnv) -> None:
        mode = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if mode != AutoresetMode.NEXT_STEP:
            raise ConfigError(f"the trainers need a next-step autoreset vector env; got {mode}")
        self.env = env
        self.num_envs = int(env.num_envs)
        self.stats = EpisodeStats()

    def reset(self, seed: int) -> None:
        """Start every lane afresh from ``seed`` (lane i gets seed + i)."""
        obs, info = self.env.reset(seed=int(seed))
        B = self.num_envs
        self.state, self.ego = obs["state"], obs["ego"]
        self.first = np.ones(B, dtype=np.bool_)
        self.pending = np.zeros(B, dtype=np.bool_)
        self.episode = np.arange(B, dtype=np.int64)
        self._next_episode = B
        self.ep_return = np.zeros(B, dtype=np.float64)
        self.ep_length = np.zeros(B, dtype=np.int64)
        self.cov_start = np.asarray(info["aoi_coverage"], dtype=np.float64).copy()

    def tensors(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(state, ego, first) of the current observations, as tensors."""
        return (
            torch.from_numpy(self.state),
            torch.from_numpy(self.ego),
            torch.from_numpy(self.first),
        )

    def step(self, actions: IntArray) -> Transition:
        """Step the env; return the transition of every lane and advance the bookkeeping."""
        obs, reward, terminated, truncated, info = self.env.step(actions)
        reward = np.asarray(reward, dtype=np.float64)
        terminated = np.asarray(terminated, dtype=np.bool_)
        truncated = np.asarray(truncated, dtype=np.bool_)
        valid = ~self.pending
        out = Transition(
            state=self.state,
            ego=self.ego,
            first=self.first,
            episode=self.episode.copy(),
            action=np.asarray(actions, dtype=np.int64),
            reward=reward,
            terminal=terminated & valid,
            truncated=truncated & valid,
            valid=valid,
        )
        self.ep_return += np.where(valid, reward, 0.0)
        self.ep_length += valid
        ended = valid & (terminated | truncated)
        coverage = np.asarray(info["aoi_coverage"], dtype=np.float64)
        for i in np.flatnonzero(ended):
            self.stats.returns.append(float(self.ep_return[i]))
            self.stats.lengths.append(int(self.ep_length[i]))
            self.stats.terminated.append(bool(terminated[i]))
            self.stats.aoi_gain.append(float(coverage[i] - self.cov_start[i]))
        # The observation after a reset step is the first of a new episode.
        new_first = self.pending.copy()
        starts = np.flatnonzero(new_first)
        self.episode[starts] = np.arange(self._next_episode, self._next_episode + starts.size)
        self._next_episode += starts.size
        self.ep_return[starts] = 0.0
        self.ep_length[starts] = 0
        self.cov_start[starts] = coverage[starts]
        self.pending = ended
        self.state, self.ego, self.first = obs["state"], obs["ego"], new_first
        return out
