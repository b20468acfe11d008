"""What learns: the networks, the algorithms that update them, their buffers and checkpoints.

- :class:`NetworkConfig`, :class:`TwoStreamNet` — the paper's two-stream network (and its no-LSTM
  ablation);
- :mod:`aoisearch.agents.algorithms` — one algorithm per file, read top to bottom:
  :class:`DDQNConfig` / :class:`DDQNLearner` (recurrent double DQN with sequence replay, pi_n),
  :class:`A2CConfig` / :class:`A2CLearner` (recurrent advantage actor-critic, pi_r), RND (the
  curiosity baseline) and the TD targets they share;
- :class:`SequenceReplay` — the recurrent sequence replay buffer;
- :func:`save_checkpoint`, :func:`load_checkpoint` — safetensors + JSON, refusing mismatches.

The loops that train them live in :mod:`aoisearch.training`; the act-time wrapper of the shipped
weights is :mod:`aoisearch.policies.learned`. ``agents/`` imports neither (nor ``policies/``).

Names are imported lazily, so ``import aoisearch.agents`` does not import torch.
"""

from __future__ import annotations

from aoisearch.lazy import lazy_exports

_EXPORTS = {
    "NetworkConfig": "aoisearch.agents.networks",
    "TwoStreamNet": "aoisearch.agents.networks",
    "DDQNConfig": "aoisearch.agents.algorithms.ddqn",
    "DDQNLearner": "aoisearch.agents.algorithms.ddqn",
    "DDQN_PRESETS": "aoisearch.agents.algorithms.ddqn",
    "A2CConfig": "aoisearch.agents.algorithms.a2c",
    "A2CLearner": "aoisearch.agents.algorithms.a2c",
    "A2C_PRESETS": "aoisearch.agents.algorithms.a2c",
    "ActorCritic": "aoisearch.agents.algorithms.a2c",
    "SequenceReplay": "aoisearch.agents.buffers",
    "Checkpoint": "aoisearch.agents.checkpoint",
    "save_checkpoint": "aoisearch.agents.checkpoint",
    "load_checkpoint": "aoisearch.agents.checkpoint",
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
