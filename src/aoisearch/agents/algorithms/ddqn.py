"""Recurrent double DQN for the target-directed navigation policy pi_n (paper §V-A).

:class:`DDQNConfig` holds every hyper-parameter (two presets, ``paper`` and ``fast``);
the target math is in :mod:`aoisearch.agents.algorithms.td`; :class:`DDQNLearner` owns the online
and target networks and the optimizer, acts epsilon-greedily on a batch of missions and learns from
:class:`~aoisearch.agents.buffers.SequenceBatch` windows.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import Tensor
from torch.nn import functional

from aoisearch.agents.algorithms.td import n_step_double_dqn_targets
from aoisearch.agents.buffers import SequenceBatch
from aoisearch.agents.checkpoint import load_optimizer_tensors, optimizer_tensors
from aoisearch.agents.networks import NetworkConfig, RecurrentState, TwoStreamNet
from aoisearch.config import check_choice, check_int, check_range, from_mapping
from aoisearch.envs.rewards import Shaping
from aoisearch.sim.constants import NUM_ACTIONS
from aoisearch.types import IntArray

EPSILON_SCHEDULES = ("multiplicative", "linear")


@dataclass(frozen=True, kw_only=True)
class DDQNConfig:
    """Hyper-parameters of the recurrent double DQN; defaults are the ``fast`` preset."""

    network: NetworkConfig = field(default_factory=lambda: NetworkConfig(center_on_drone=True))
    """Shape of the Q-network (state_size 31 for Navigate-v0)."""
    num_envs: int = 64
    """Missions collected at once (the native vector env's batch)."""
    lr: float = 5e-4
    """Adam learning rate."""
    batch_size: int = 32
    """Windows per update."""
    buffer_size: int = 64_000
    """Transitions kept in the replay (split over the missions)."""
    seq_len: int = 10
    """Transitions per window (the paper's 5-step history), burn-in included."""
    burn_in: int = 2
    """Leading transitions of a window that only warm up the LSTM (not trained on)."""
    gamma: float = 0.97
    """Discount factor."""
    n_step: int = 5
    """Rewards summed before bootstrapping (1: the paper's one-step targets)."""
    epsilon_schedule: str = "linear"
    """'multiplicative' (the paper: epsilon *= decay per update) or 'linear' over decay steps."""
    epsilon_start: float = 0.95
    """Exploration rate at the start."""
    epsilon_decay: float = 0.99
    """Per-update factor of the multiplicative schedule."""
    epsilon_decay_steps: int = 250_000
    """Environment steps (all missions) of the linear schedule from start to min."""
    epsilon_min: float = 0.02
    """Floor of the exploration rate."""
    learning_starts: int = 5_000
    """Environment steps collected before the first update."""
    train_every: int = 1
    """Vector-env steps between two rounds of updates."""
    updates_per_train: int = 1
    """Gradient updates per round."""
    target_update_every: int = 100
    """Updates between two hard copies of the online network into the target network."""
    grad_clip: float = 10.0
    """Max global gradient norm (0 disables clipping)."""
    reward_scale: float = 0.01
    """Rewards are multiplied by this before learning (the task's rewards are in the hundreds)."""
    huber: bool = True
    """Huber (smooth L1) loss rather than squared error."""
    progress_reward: float = 30.0
    """Reward per cell of progress towards the local target T_L (0: the paper's R_n only; see
    :attr:`aoisearch.envs.rewards.Shaping.progress`)."""
    random_target_fraction: float = 0.5
    """Share of training legs whose target region is drawn at random instead of by the
    selector (see :mod:`aoisearch.training.wrappers.random_targets`); 0 for the paper."""

    def __post_init__(self) -> None:
        owner = "DDQNConfig"
        check_int(owner, "num_envs", self.num_envs, 1, 1_000_000)
        check_range(owner, "lr", self.lr, 0.0, 1.0, low_open=True)
        check_int(owner, "batch_size", self.batch_size, 1, 1_000_000)
        check_int(owner, "seq_len", self.seq_len, 1, 10_000)
        check_int(owner, "burn_in", self.burn_in, 0, self.seq_len - 1)
        check_int(owner, "buffer_size", self.buffer_size, self.num_envs * (self.seq_len + 1))
        check_range(owner, "gamma", self.gamma, 0.0, 1.0)
        check_int(owner, "n_step", self.n_step, 1, self.seq_len)
        check_choice(owner, "epsilon_schedule", self.epsilon_schedule, EPSILON_SCHEDULES)
        check_range(owner, "epsilon_start", self.epsilon_start, 0.0, 1.0)
        check_range(owner, "epsilon_decay", self.epsilon_decay, 0.0, 1.0)
        check_int(owner, "epsilon_decay_steps", self.epsilon_decay_steps, 1)
        check_range(owner, "epsilon_min", self.epsilon_min, 0.0, self.epsilon_start)
        check_int(owner, "learning_starts", self.learning_starts, 0)
        check_int(owner, "train_every", self.train_every, 1)
        check_int(owner, "updates_per_train", self.updates_per_train, 1)
        check_int(owner, "target_update_every", self.target_update_every, 1)
        check_range(owner, "grad_clip", self.grad_clip, 0.0)
        check_range(owner, "reward_scale", self.reward_scale, 0.0, None, low_open=True)
        check_range(owner, "progress_reward", self.progress_reward, 0.0)
        check_range(owner, "random_target_fraction", self.random_target_fraction, 0.0, 1.0)

    @property
    def shaping(self) -> Shaping:
        """The training-only reward terms added to R_n (the environment computes them)."""
        return Shaping(progress=self.progress_reward)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready field values."""
        out = dataclasses.asdict(self)
        out["network"] = self.network.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DDQNConfig:
        """Inverse of :meth:`to_dict`; unknown fields are refused by name."""
        return from_mapping(cls, data)


DDQN_PRESETS: dict[str, DDQNConfig] = {
    # The paper's setting (§V-A): one environment, [5, .] inputs giving one Q-vector (a 5-step
    # window trained on its last step), Adam 1e-3, batch 32, buffer 2,000, epsilon 0.95 x 0.99 per
    # update down to 0.01, gamma 0.95. Not stated by the paper: the target copy period, the loss.
    "paper": DDQNConfig(
        network=NetworkConfig(),
        num_envs=1,
        lr=1e-3,
        batch_size=32,
        buffer_size=2_000,
        seq_len=5,
        burn_in=4,
        gamma=0.95,
        n_step=1,
        epsilon_schedule="multiplicative",
        epsilon_start=0.95,
        epsilon_decay=0.99,
        epsilon_min=0.01,
        learning_starts=32,
        train_every=1,
        target_update_every=100,
        grad_clip=0.0,
        reward_scale=1.0,
        huber=False,
        progress_reward=0.0,
        random_target_fraction=0.0,
    ),
    "fast": DDQNConfig(),
}


class DDQNLearner:
    """Online + target Q-networks, Adam, and the epsilon schedule.

    Args:
        config: the hyper-parameters.
        num_actions: size of the action space (5).
    """

    def __init__(self, config: DDQNConfig, num_actions: int = NUM_ACTIONS) -> None:
        self.config = config
        self.num_actions = num_actions
        self.online = TwoStreamNet(config.network, num_actions)
        self.target = TwoStreamNet(config.network, num_actions)
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.lr)
        self.num_updates = 0

    def epsilon(self, env_steps: int) -> float:
        """The exploration rate after ``env_steps`` environment steps (and the updates so far)."""
        c = self.config
        if c.epsilon_schedule == "multiplicative":
            return max(c.epsilon_start * c.epsilon_decay**self.num_updates, c.epsilon_min)
        frac = min(env_steps / c.epsilon_decay_steps, 1.0)
        return c.epsilon_start + frac * (c.epsilon_min - c.epsilon_start)

    @torch.inference_mode()
    def act(
        self,
        state: Tensor,
        ego: Tensor,
        hidden: RecurrentState,
        starts: Tensor,
        epsilon: float,
        rng: np.random.Generator,
    ) -> tuple[IntArray, RecurrentState]:
        """Epsilon-greedy actions (B,) for one step of B missions, and the next recurrent state."""
        q, hidden = self.online(state[:, None], ego[:, None], hidden, starts[:, None])
        greedy = q[:, 0].argmax(dim=-1).numpy()
        explore = rng.random(greedy.shape[0]) < epsilon
        random_actions = rng.integers(0, self.num_actions, size=greedy.shape[0])
        return np.where(explore, random_actions, greedy).astype(np.int64), hidden

    def loss(self, batch: SequenceBatch) -> tuple[Tensor, dict[str, float]]:
        """Masked double-DQN loss on a batch of windows, and diagnostics."""
        c = self.config
        q_all, _ = self.online(batch.state, batch.ego)
        with torch.no_grad():
            q_tgt_all, _ = self.target(batch.state, batch.ego)
            targets = n_step_double_dqn_targets(
                q_all.detach(),
                q_tgt_all,
                batch.reward * c.reward_scale,
                batch.terminal,
                batch.truncated,
                c.gamma,
                c.n_step,
            )
        q_taken = q_all[:, :-1].gather(-1, batch.action.unsqueeze(-1)).squeeze(-1)
        if c.huber:
            per = functional.smooth_l1_loss(q_taken, targets, reduction="none")
        else:
            per = (q_taken - targets) ** 2
        count = batch.mask.sum().clamp(min=1.0)
        loss = (per * batch.mask).sum() / count
        q_mean = float((q_taken.detach() * batch.mask).sum() / count)
        return loss, {"loss": float(loss.detach()), "q_mean": q_mean}

    def update(self, batch: SequenceBatch) -> dict[str, float]:
        """One gradient step; copies the online net into the target every target_update_every."""
        loss, info = self.loss(batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.config.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.online.parameters(), self.config.grad_clip)
        self.optimizer.step()
        self.num_updates += 1
        if self.num_updates % self.config.target_update_every == 0:
            self.target.load_state_dict(self.online.state_dict())
        return info

    # ------------------------------------------------------------------ persistence
    def train_state(self) -> dict[str, Tensor]:
        """Target network and optimizer state as tensors (for an exact resume)."""
        out = {f"target.{k}": v for k, v in self.target.state_dict().items()}
        out.update(optimizer_tensors(self.optimizer, "optim"))
        out["num_updates"] = torch.tensor(self.num_updates, dtype=torch.int64)
        return out

    def load_train_state(self, weights: dict[str, Tensor], state: dict[str, Tensor]) -> None:
        """Restore the online weights and :meth:`train_state`."""
        self.online.load_state_dict(weights)
        prefix = "target."
        self.target.load_state_dict(
            {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}
        )
        load_optimizer_tensors(self.optimizer, state, "optim")
        self.num_updates = int(state["num_updates"])
