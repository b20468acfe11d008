"""The candidate scorer of the ``viewpolicy`` method in torch (training), saved for NumPy.

The same tensors and the same arithmetic as :func:`aoisearch.policies.viewpolicy.scores` (the
act-time forward), so a trained scorer runs without torch; a test checks the two agree.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import save_file
from torch import nn

from aoisearch.fileio import atomic_write_text, atomic_write_via
from aoisearch.policies.viewpolicy import (
    NUM_FEATURES,
    PARAMS,
    ScorerConfig,
    ViewPolicyConfig,
    scorer_record,
)


class ViewScorer(nn.Module):
    """Scores of the candidate views (B, C) from their features (B, C, NUM_FEATURES)."""

    def __init__(self, config: ScorerConfig) -> None:
        super().__init__()
        self.config = config
        h = config.hidden
        self.w1 = nn.Parameter(torch.empty(NUM_FEATURES, h))
        self.b1 = nn.Parameter(torch.zeros(h))
        self.w2 = nn.Parameter(torch.empty(2 * h, h))
        self.b2 = nn.Parameter(torch.zeros(h))
        self.w3 = nn.Parameter(torch.empty(h))
        self.b3 = nn.Parameter(torch.zeros(()))
        self.skip = nn.Parameter(torch.tensor(float(config.skip_init)))
        nn.init.kaiming_uniform_(self.w1.T, a=5**0.5)
        nn.init.kaiming_uniform_(self.w2.T, a=5**0.5)
        nn.init.uniform_(self.w3, -0.01, 0.01)  # small: the warm start is the skip term

    def residual(self, x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """(B, C) the network's part of the score (without the planner's skip term)."""
        h = torch.relu(x @ self.w1 + self.b1)
        m = valid[..., None].to(h.dtype)
        ctx = (h * m).sum(dim=1, keepdim=True) / m.sum(dim=1, keepdim=True).clamp_min(1.0)
        z = torch.relu(torch.cat([h, ctx.expand_as(h)], dim=-1) @ self.w2 + self.b2)
        return z @ self.w3 + self.b3

    def forward(self, x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """(B, C) scores, -inf where ``valid`` is False."""
        out = self.residual(x, valid) + self.skip * x[..., 0]
        return out.masked_fill(~valid, float("-inf"))


def save_scorer(
    stem: str | Path, net: ViewScorer, candidates: ViewPolicyConfig, record: dict[str, Any]
) -> None:
    """Write ``STEM.safetensors`` and then ``STEM.json`` (which commits them), atomically."""
    stem = Path(stem)
    state = net.state_dict()
    tensors = {k: state[k].detach().contiguous().clone() for k in PARAMS}
    w_path, j_path = stem.with_suffix(".safetensors"), stem.with_suffix(".json")
    atomic_write_via(w_path, lambda p: save_file(tensors, p))
    doc = {**record, **scorer_record(net.config, candidates)}
    atomic_write_text(j_path, json.dumps(doc, indent=2, sort_keys=True) + "\n")
