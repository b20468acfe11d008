"""The learned belief at act time: the shipped belief U-Net run over a batch of missions.

The act-time path is the reference (:func:`aoisearch.agents.belief.net_features` +
:func:`~aoisearch.agents.belief.cell_logits`) made cheaper for one mission at a time: the inputs
in one compiled pass (:func:`~aoisearch.agents.belief.pooled_knowledge`) into a preallocated
channels-last buffer, the network's weights channels-last (oneDNN's direct convolutions instead
of im2col + GEMM for a batch of one) — measured 2.3 -> 1.5 ms CPU per 180 x 180 mission; equal
to the reference within float rounding (tests/agents/test_belief.py: logits within 1e-4).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F  # noqa: N812

from aoisearch.agents.belief import (
    NUM_CUE_FEATURES,
    NUM_FEATURES,
    WEIGHTS_STEM,
    BeliefNet,
    load_belief,
    pooled_edge,
    pooled_knowledge,
)
from aoisearch.policies.learned import weights_dir
from aoisearch.types import IntArray


class CnnBelief:
    """The learned belief for :class:`aoisearch.policies.viewplan.ViewPlanPolicy`."""

    def __init__(self, net: BeliefNet, threads: int = 1) -> None:
        # one mission per forward: a batched convolution rounds the last bits differently with
        # the batch's size, which would make a mission's flight depend on its batch
        self.net = copy.deepcopy(net).eval()
        self.net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        self.threads = threads  # small convolutions: more threads cost more than they give
        self._shape: tuple[int, int] | None = None
        self._edge = np.zeros((0, 0), np.float32)
        self._buffer = np.zeros((0, 0, 0), np.float32)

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

    def _prepare(self, height: int, width: int) -> None:
        if self._shape == (height, width):
            return
        config = self.net.config
        self._edge = pooled_edge(height, width, config.pool)
        h, w = self._edge.shape
        channels = NUM_FEATURES + (NUM_CUE_FEATURES if config.cue_features else 0)
        self._buffer = np.zeros((h, w, channels), np.float32)
        self._shape = (height, width)

    def _logits(self, world: Any, missions: IntArray, out: np.ndarray) -> None:
        height, width = world.height, world.width
        self._prepare(height, width)
        config = self.net.config
        x = torch.from_numpy(self._buffer).permute(2, 0, 1)[None]  # (1, C, h, w) channels-last
        with torch.inference_mode():
            for b in np.asarray(missions).ravel():
                pooled_knowledge(
                    world.seen[b], world.known[b], config.pool, config.cue_features, self._edge,
                    self._buffer,
                )  # fmt: skip
                block = self.net(x)
                cells = F.interpolate(
                    block, size=(height, width), mode="bilinear", align_corners=False
                )
                out[b] = cells[0, 0].numpy()
