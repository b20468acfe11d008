"""Settings of the joint fine-tuning inside full missions and the checks on its inputs.

:class:`MissionTrainConfig` is the one frozen config of
:class:`~aoisearch.training.finetune.trainer.MissionTrainer` (budget, batch of missions, learning
rates, exploration, replay, shaping and, in ``adaptive``, the controller trained under and the
folder of the starting weights); :func:`check_weights` refuses a weights folder that lacks one of
the two sub-policies (:data:`TASKS`) before any training starts; :data:`ControllerFactory` is the
type of the hook that builds the controller the missions fly under.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from aoisearch.agents.checkpoint import paths
from aoisearch.config import check_int, check_range
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.policies.adaptive import AdaptiveConfig, variant_weights
from aoisearch.policies.framework import RegionController, SubPolicyFn

TASKS = ("navigate", "exploit")
ControllerFactory = Callable[[SubPolicyFn, SubPolicyFn], RegionController]
"""(navigate_fn, exploit_fn) -> the controller the missions fly under."""


@dataclass(frozen=True, kw_only=True)
class MissionTrainConfig:
    """Joint fine-tuning of both sub-policies inside full missions."""

    budget_steps: int = 18_000
    """T of every training mission (the paper's battery budget)."""
    num_missions: int = 16
    """Missions flown at once; one round (checkpoint) is one batch of full missions."""
    lr_scale: float = 0.3
    """Both learning rates are the checkpoint's times this (unless set below)."""
    navigate_lr: float | None = None
    """pi_n's Adam learning rate (None: ``lr_scale`` x the DDQN config's)."""
    exploit_lr: float | None = None
    """pi_r's Adam learning rate (None: ``lr_scale`` x the A2C config's)."""
    epsilon: float | None = None
    """pi_n's exploration rate while fine-tuning (None: the DDQN config's ``epsilon_min``)."""
    navigate_update_every: int | None = None
    """Navigate transitions per DDQN update (None: the ratio of the original training,
    ``num_envs * train_every / updates_per_train``)."""
    navigate_learning_starts: int | None = None
    """Navigate transitions stored before the first DDQN update (None: ``learning_starts``)."""
    replay_size: int | None = None
    """Navigate transitions kept, split over the missions (None: the DDQN ``buffer_size``)."""
    shaping: bool = True
    """Add the shaping terms the checkpoints were trained with (``DDQNConfig.progress_reward``,
    ``A2CConfig.imaged_reward`` / ``imaged_cell_reward``) to R_n / R_e; False: the bare R_n, R_e."""
    adaptive: AdaptiveConfig = field(default_factory=AdaptiveConfig)
    """The controller trained under (selector, region grid, hand-over) and, in ``weights``, the
    folder of the starting weights (None: the shipped weights of its variant)."""

    def __post_init__(self) -> None:
        owner = "MissionTrainConfig"
        check_int(owner, "budget_steps", self.budget_steps, 1, 10_000_000)
        check_int(owner, "num_missions", self.num_missions, 1, 100_000)
        check_range(owner, "lr_scale", self.lr_scale, 0.0, 10.0, low_open=True)
        for name in ("navigate_lr", "exploit_lr"):
            if getattr(self, name) is not None:
                check_range(owner, name, getattr(self, name), 0.0, 1.0, low_open=True)
        if self.epsilon is not None:
            check_range(owner, "epsilon", self.epsilon, 0.0, 1.0)
        if self.navigate_update_every is not None:
            check_int(owner, "navigate_update_every", self.navigate_update_every, 1)
        if self.navigate_learning_starts is not None:
            check_int(owner, "navigate_learning_starts", self.navigate_learning_starts, 0)
        if self.replay_size is not None:
            check_int(owner, "replay_size", self.replay_size, self.num_missions)
        if not isinstance(self.shaping, bool):
            raise ConfigError(f"{owner}.shaping must be a bool, got {self.shaping!r}")
        if not isinstance(self.adaptive, AdaptiveConfig):
            raise ConfigError(f"{owner}.adaptive must be an AdaptiveConfig, got {self.adaptive!r}")

    @property
    def source_weights(self) -> Path:
        """The folder of the starting ``navigate.*`` and ``exploit.*``."""
        a = self.adaptive
        return Path(a.weights) if a.weights is not None else variant_weights(a.variant)


def check_weights(folder: str | Path) -> None:
    """Refuse a weights folder that lacks one of ``navigate.*`` / ``exploit.*`` (by name)."""
    folder = Path(folder)
    missing = [str(p) for t in TASKS for p in paths(folder / t)[::2] if not p.is_file()]
    if missing:
        raise CheckpointError(
            f"the weights folder {str(folder)!r} lacks {', '.join(missing)}; pass --weights DIR "
            "with navigate.{safetensors,json} and exploit.{safetensors,json} (e.g. the shipped "
            "weights/ or the --out of `aoisearch train navigate|exploit`)"
        )
