"""How the agents are trained: the driver, a trainer per task, wrappers, fine-tuning, references.

- :class:`RunConfig`, :func:`run_training` — the driver: logs, evaluation, checkpoints, resume;
- :class:`NavigateTrainer` (DDQN on the navigation task, pi_n), :class:`ExploitTrainer` (A2C on the
  exploitation task, pi_r) — each collects from the native vector envs through
  :mod:`~aoisearch.training.collectors`;
- :mod:`~aoisearch.training.wrappers` — training-only env wrappers (random targets);
- :mod:`~aoisearch.training.finetune` — joint fine-tuning of both sub-policies on whole missions;
- :mod:`~aoisearch.training.references` and :mod:`~aoisearch.training.compare` — the scripted
  references the sub-policies are measured against;
- :class:`NavigatePreset`, :class:`ExploitPreset`, :func:`get_preset` — named training settings.

``training/`` sits above ``agents/`` and ``policies/`` (the fine-tuner drives the region
controller).
Names are imported lazily, so ``import aoisearch.training`` does not import torch.
"""

from __future__ import annotations

from aoisearch.lazy import lazy_exports

_EXPORTS = {
    "RunConfig": "aoisearch.training.driver",
    "run_training": "aoisearch.training.driver",
    "NavigateTrainer": "aoisearch.training.navigate",
    "ExploitTrainer": "aoisearch.training.exploit",
    "NavigatePreset": "aoisearch.training.presets",
    "ExploitPreset": "aoisearch.training.presets",
    "get_preset": "aoisearch.training.presets",
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
