"""Recurrent advantage actor-critic for the AoI exploitation policy pi_r (paper §V-A).

:class:`A2CConfig` holds the hyper-parameters (presets ``paper`` and ``fast``);
:class:`ActorCritic` is the paper's pair of two-stream networks (separate actor and critic, or one
shared trunk with two heads); :func:`aoisearch.agents.algorithms.td.gae` computes advantages and
returns; :class:`A2CLearner` acts on a batch of missions and updates from a :class:`Rollout`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from aoisearch.agents.algorithms.td import gae
from aoisearch.agents.checkpoint import load_optimizer_tensors, optimizer_tensors
from aoisearch.agents.networks import (
    EXPLOIT_LAYOUT,
    NetworkConfig,
    RecurrentState,
    TwoStreamNet,
    TwoStreamTrunk,
)
from aoisearch.config import check_int, check_range, from_mapping
from aoisearch.envs.rewards import Shaping
from aoisearch.sim.constants import NUM_ACTIONS
from aoisearch.types import IntArray

EXPLOIT_NETWORK = NetworkConfig(state_size=EXPLOIT_LAYOUT.size, offset_features=0)
"""The paper's exploitation network: o_t (25) and V of 4 neighbours, no target offset."""


@dataclass(frozen=True, kw_only=True)
class A2CConfig:
    """Hyper-parameters of the recurrent A2C; defaults are the ``fast`` preset."""

    network: NetworkConfig = field(
        default_factory=lambda: dataclasses.replace(EXPLOIT_NETWORK, center_on_drone=True)
    )
    """Shape of the actor and the critic (state_size 29 for Exploit-v0)."""
    shared_trunk: bool = True
    """One trunk with a policy and a value head (False: the paper's separate networks)."""
    num_envs: int = 16
    """Missions collected at once."""
    rollout_steps: int = 8
    """Steps per mission between two updates (the truncated-BPTT length)."""
    lr: float = 2.5e-4
    """Adam learning rate."""
    gamma: float = 0.95
    """Discount factor."""
    gae_lambda: float = 0.9
    """GAE lambda (1.0 gives plain n-step returns)."""
    entropy_coef: float = 0.01
    """Weight of the entropy bonus."""
    value_coef: float = 0.5
    """Weight of the critic's loss."""
    grad_clip: float = 0.5
    """Max global gradient norm (0 disables)."""
    reward_scale: float = 0.0005
    """Rewards are multiplied by this before learning."""
    normalize_advantages: bool = True
    """Normalize the advantages of each rollout to zero mean and unit variance."""
    imaged_reward: float = 200.0
    """Adds this times the detector mass a step newly images to R_e (0: the paper's R_e; see
    :attr:`aoisearch.envs.rewards.Shaping.imaged`)."""
    imaged_cell_reward: float = 10.0
    """Adds this per cell of the exploited region a step newly images to R_e (0: the paper's)."""
    imitation_steps: int = 400_000
    """Environment steps at the start during which the edge-follower heuristic
    (:func:`aoisearch.training.references.edge_follower_actions`) flies and the actor learns to
    imitate it (cross-entropy) while the critic learns its values; A2C goes on from there."""

    def __post_init__(self) -> None:
        owner = "A2CConfig"
        check_int(owner, "num_envs", self.num_envs, 1, 1_000_000)
        check_int(owner, "rollout_steps", self.rollout_steps, 1, 100_000)
        check_range(owner, "lr", self.lr, 0.0, 1.0, low_open=True)
        check_range(owner, "gamma", self.gamma, 0.0, 1.0)
        check_range(owner, "gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_range(owner, "entropy_coef", self.entropy_coef, 0.0)
        check_range(owner, "value_coef", self.value_coef, 0.0)
        check_range(owner, "grad_clip", self.grad_clip, 0.0)
        check_range(owner, "reward_scale", self.reward_scale, 0.0, None, low_open=True)
        check_range(owner, "imaged_reward", self.imaged_reward, 0.0)
        check_range(owner, "imaged_cell_reward", self.imaged_cell_reward, 0.0)
        check_int(owner, "imitation_steps", self.imitation_steps, 0)

    @property
    def shaping(self) -> Shaping:
        """The training-only reward terms added to R_e (the environment computes them)."""
        return Shaping(imaged=self.imaged_reward, imaged_cell=self.imaged_cell_reward)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready field values."""
        out = dataclasses.asdict(self)
        out["network"] = self.network.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> A2CConfig:
        """Inverse of :meth:`to_dict`; unknown fields are refused by name."""
        return from_mapping(cls, data)


A2C_PRESETS: dict[str, A2CConfig] = {
    # The paper (§V-A): separate actor and critic of the Fig. 2 shape, Adam 1e-5, batch 1 (one
    # mission, one 5-step window per update). Not stated: gamma (the DDQN's 0.95 is used), the
    # return (plain n-step, lambda = 1), the entropy weight.
    "paper": A2CConfig(
        network=EXPLOIT_NETWORK,
        shared_trunk=False,
        num_envs=1,
        rollout_steps=5,
        lr=1e-5,
        gamma=0.95,
        gae_lambda=1.0,
        entropy_coef=0.01,
        value_coef=1.0,
        grad_clip=0.0,
        reward_scale=1.0,
        normalize_advantages=False,
        imaged_reward=0.0,
        imaged_cell_reward=0.0,
        imitation_steps=0,
    ),
    "fast": A2CConfig(),
}


class ActorCritic(nn.Module):
    """Actor (action logits) and critic (one value), separate or on one shared trunk.

    The recurrent state is one (h, c) pair; with separate networks it is the actor's and the
    critic's concatenated along the feature axis.
    """

    def __init__(self, config: NetworkConfig, num_actions: int, shared: bool) -> None:
        super().__init__()
        self.config = config
        self.shared = shared
        self.num_actions = num_actions
        if shared:
            self.trunk = TwoStreamTrunk(config)
            self.policy_head = nn.Linear(config.lstm_size, num_actions)
            self.value_head = nn.Linear(config.lstm_size, 1)
        else:
            self.actor = TwoStreamNet(config, num_actions)
            self.critic = TwoStreamNet(config, 1)

    def initial_state(self, batch: int) -> RecurrentState:
        """Zero recurrent state for ``batch`` sequences."""
        if self.shared:
            return self.trunk.initial_state(batch)
        a, c = self.actor.initial_state(batch), self.critic.initial_state(batch)
        return torch.cat([a[0], c[0]], -1), torch.cat([a[1], c[1]], -1)

    def forward(
        self,
        state: Tensor,
        ego: Tensor,
        hidden: RecurrentState | None = None,
        starts: Tensor | None = None,
    ) -> tuple[Tensor, Tensor, RecurrentState]:
        """Logits (B, T, A), values (B, T) and the recurrent state after the last step."""
        if hidden is None:
            hidden = self.initial_state(state.shape[0])
        if self.shared:
            feats, hidden = self.trunk(state, ego, hidden, starts)
            return self.policy_head(feats), self.value_head(feats).squeeze(-1), hidden
        n = self.actor.trunk.hidden_size
        h, c = hidden
        logits, ha = self.actor(state, ego, (h[..., :n], c[..., :n]), starts)
        value, hc = self.critic(state, ego, (h[..., n:], c[..., n:]), starts)
        hidden = torch.cat([ha[0], hc[0]], -1), torch.cat([ha[1], hc[1]], -1)
        return logits, value.squeeze(-1), hidden


@dataclass
class Rollout:
    """T steps of B missions; observations include the bootstrap one (T + 1)."""

    state: Tensor  # (B, T+1, state_size)
    ego: Tensor  # (B, T+1, side, side)
    first: Tensor  # (B, T+1) bool: the observation starts an episode
    action: Tensor  # (B, T) int64
    reward: Tensor  # (B, T) float32
    terminal: Tensor  # (B, T) bool
    truncated: Tensor  # (B, T) bool
    valid: Tensor  # (B, T) bool: a real transition (False: autoreset step)
    hidden: RecurrentState  # the recurrent state before the first step


class A2CLearner:
    """The actor-critic, its optimizer, acting and the A2C update."""

    def __init__(self, config: A2CConfig, num_actions: int = NUM_ACTIONS) -> None:
        self.config = config
        self.model = ActorCritic(config.network, num_actions, config.shared_trunk)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=config.lr)
        self.num_updates = 0

    @torch.inference_mode()
    def act(
        self,
        state: Tensor,
        ego: Tensor,
        hidden: RecurrentState,
        starts: Tensor,
        rng: np.random.Generator,
        greedy: bool = False,
    ) -> tuple[IntArray, RecurrentState]:
        """Sampled (or greedy) actions (B,) for one step and the next recurrent state."""
        logits, _, hidden = self.model(state[:, None], ego[:, None], hidden, starts[:, None])
        return sample_actions(logits[:, 0], rng, greedy), hidden

    def update(self, rollout: Rollout, imitation: bool = False) -> dict[str, float]:
        """One A2C gradient step on a rollout; returns diagnostics.

        With ``imitation`` the rollout's actions are a teacher's: the policy loss is their
        cross-entropy (no entropy bonus) and the critic learns the teacher's values.
        """
        c = self.config
        logits, values, _ = self.model(rollout.state, rollout.ego, rollout.hidden, rollout.first)
        with torch.no_grad():
            adv, ret = gae(
                (rollout.reward * c.reward_scale).T,
                values.detach().T,
                rollout.terminal.T,
                rollout.truncated.T,
                rollout.valid.T,
                c.gamma,
                c.gae_lambda,
            )
            adv, ret = adv.T, ret.T
        mask = rollout.valid.to(values.dtype)
        count = mask.sum().clamp(min=1.0)
        if c.normalize_advantages:
            mean = (adv * mask).sum() / count
            std = (((adv - mean) ** 2 * mask).sum() / count).sqrt()
            adv = (adv - mean) / (std + 1e-8)
        logp_all = torch.log_softmax(logits[:, :-1], dim=-1)
        logp = logp_all.gather(-1, rollout.action.unsqueeze(-1)).squeeze(-1)
        entropy = -(logp_all.exp() * logp_all).sum(-1)
        weight = torch.ones_like(adv) if imitation else adv
        policy_loss = -(logp * weight * mask).sum() / count
        value_loss = 0.5 * (((ret - values[:, :-1]) ** 2) * mask).sum() / count
        entropy_mean = (entropy * mask).sum() / count
        bonus = 0.0 if imitation else c.entropy_coef
        loss = policy_loss + c.value_coef * value_loss - bonus * entropy_mean
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if c.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), c.grad_clip)
        self.optimizer.step()
        self.num_updates += 1
        return {
            "policy_loss": float(policy_loss.detach()),
            "value_loss": float(value_loss.detach()),
            "entropy": float(entropy_mean.detach()),
        }

    def train_state(self) -> dict[str, Tensor]:
        """Optimizer state as tensors (for an exact resume)."""
        out = optimizer_tensors(self.optimizer, "optim")
        out["num_updates"] = torch.tensor(self.num_updates, dtype=torch.int64)
        return out

    def load_train_state(self, weights: dict[str, Tensor], state: dict[str, Tensor]) -> None:
        """Restore the weights and :meth:`train_state`."""
        self.model.load_state_dict(weights)
        load_optimizer_tensors(self.optimizer, state, "optim")
        self.num_updates = int(state["num_updates"])


def sample_actions(logits: Tensor, rng: np.random.Generator, greedy: bool = False) -> IntArray:
    """Actions (B,) from logits (B, A): argmax, or sampled with ``rng`` (inverse CDF)."""
    if greedy:
        return logits.argmax(dim=-1).numpy().astype(np.int64)
    probs = torch.softmax(logits.double(), dim=-1).numpy()
    cdf = np.cumsum(probs, axis=-1)
    u = rng.random(int(probs.shape[0]))[:, None] * cdf[:, -1:]
    return np.minimum((u > cdf).sum(axis=-1), probs.shape[1] - 1).astype(np.int64)
