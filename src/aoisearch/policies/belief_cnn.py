"""The learned belief at act time: the shipped belief U-Net run over a batch of missions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from aoisearch.agents.belief import (
    WEIGHTS_STEM,
    BeliefNet,
    cell_logits,
    load_belief,
    net_features,
)
from aoisearch.policies.learned import weights_dir
from aoisearch.types import IntArray


class CnnBelief:
    """The learned belief for :class:`aoisearch.policies.viewplan.ViewPlanPolicy`."""

    def __init__(self, net: BeliefNet, chunk: int = 1, threads: int = 1) -> None:
        self.net = net.eval()
        # one mission per forward: a batched convolution rounds the last bits differently with
        # the batch's size, which would make a mission's flight depend on its batch (measured:
        # the same CPU time for 100 missions x 6,000 steps)
        self.chunk = chunk
        self.threads = threads  # small convolutions: more threads cost more than they give

    @classmethod
    def load(cls, stem: str | Path | None = None) -> CnnBelief:
        """The belief from saved weights (default: the shipped ones)."""
        net, _ = load_belief(stem if stem is not None else weights_dir() / WEIGHTS_STEM)
        return cls(net)

    def logits(self, world: Any, missions: IntArray, out: np.ndarray) -> None:
        """Write the (H, W) logits of each listed mission into ``out[missions]``."""
        previous = torch.get_num_threads()
        torch.set_num_threads(self.threads)
        try:
            self._logits(world, missions, out)
        finally:
            torch.set_num_threads(previous)

    def _logits(self, world: Any, missions: IntArray, out: np.ndarray) -> None:
        with torch.inference_mode():
            for lo in range(0, missions.size, self.chunk):
                idx = missions[lo : lo + self.chunk]
                x = net_features(self.net, world.seen[idx], world.known[idx])
                out[idx] = cell_logits(self.net, x, world.height, world.width).numpy()
