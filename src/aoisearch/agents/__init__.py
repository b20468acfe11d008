"""The learned sub-policies: networks, recurrent double DQN (pi_n), recurrent A2C (pi_r).

- :class:`NetworkConfig`, :class:`TwoStreamNet` — the paper's two-stream network (and its no-LSTM
  ablation);
- :class:`DDQNConfig`, :class:`DDQNLearner` — recurrent double DQN with sequence replay;
- :class:`A2CConfig`, :class:`A2CLearner` — recurrent advantage actor-critic;
- :class:`NavigateTrainer`, :class:`ExploitTrainer`, :func:`run_training`, :class:`RunConfig` —
  training on the native vector envs with logs, evaluation, checkpoints and exact resume;
- :func:`save_checkpoint`, :func:`load_checkpoint` — safetensors + JSON, refusing mismatches;
- :class:`LearnedSubPolicy`, :func:`load_default_navigator`, :func:`load_default_exploiter` —
  ``(world, mask) -> actions`` wrappers of the shipped weights for the region controller.

Names are imported lazily, so ``import aoisearch.agents`` does not import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "NetworkConfig": "aoisearch.agents.networks",
    "TwoStreamNet": "aoisearch.agents.networks",
    "DDQNConfig": "aoisearch.agents.ddqn",
    "DDQNLearner": "aoisearch.agents.ddqn",
    "DDQN_PRESETS": "aoisearch.agents.ddqn",
    "A2CConfig": "aoisearch.agents.a2c",
    "A2CLearner": "aoisearch.agents.a2c",
    "A2C_PRESETS": "aoisearch.agents.a2c",
    "ActorCritic": "aoisearch.agents.a2c",
    "SequenceReplay": "aoisearch.agents.replay",
    "Checkpoint": "aoisearch.agents.checkpoint",
    "save_checkpoint": "aoisearch.agents.checkpoint",
    "load_checkpoint": "aoisearch.agents.checkpoint",
    "RunConfig": "aoisearch.agents.train",
    "run_training": "aoisearch.agents.train",
    "NavigateTrainer": "aoisearch.agents.navigate_trainer",
    "ExploitTrainer": "aoisearch.agents.exploit_trainer",
    "NavigatePreset": "aoisearch.agents.presets",
    "ExploitPreset": "aoisearch.agents.presets",
    "get_preset": "aoisearch.agents.presets",
    "LearnedSubPolicy": "aoisearch.agents.policy",
    "load_default_navigator": "aoisearch.agents.policy",
    "load_default_exploiter": "aoisearch.agents.policy",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'aoisearch.agents' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
