"""The learned belief: a small U-Net from what the drone knows to P(AoI) of every cell.

Input (:func:`belief_features`, built from ``world.seen`` and ``world.known`` only, never the
truth), pooled to blocks of ``BeliefNetConfig.pool`` x ``pool`` cells:

- the mean detector value of the imaged cells of each block (0 where none is imaged);
- the imaged fraction of each block;
- the block's distance to the map edge (over the shorter side);
- two constants per mission: the imaged fraction of the whole map and the mean imaged detector
  value (what the map holds so far).

Output: logits of P(AoI) per block, upsampled bilinearly to cells. Trained with the cells' ground
truth in [0, 1] as soft labels, on the unimaged cells only (:mod:`aoisearch.agents.belief_train`).

Weights are ``STEM.safetensors`` + ``STEM.json`` (the network's config and the training record),
shipped as ``weights/belief`` (read at act time by :mod:`aoisearch.policies.belief_cnn`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import Tensor, nn
from torch.nn import functional as F  # noqa: N812

from aoisearch.config import check_int
from aoisearch.errors import CheckpointError
from aoisearch.fileio import atomic_write_text, atomic_write_via

NUM_FEATURES = 5
WEIGHTS_STEM = "belief"
FORMAT = "aoisearch-belief"


@dataclass(frozen=True, kw_only=True)
class BeliefNetConfig:
    """The belief network's shape."""

    pool: int = 4
    """Cells per block side of the network's input and output grid."""
    widths: tuple[int, ...] = (16, 32, 32, 32)
    """Channels of each level of the U-Net, finest first (each level halves the grid)."""

    def __post_init__(self) -> None:
        check_int("BeliefNetConfig", "pool", self.pool, 1, 64)
        if not self.widths or any(int(w) < 1 for w in self.widths):
            raise CheckpointError(f"BeliefNetConfig.widths must be positive; got {self.widths}")
        object.__setattr__(self, "widths", tuple(int(w) for w in self.widths))


def _conv(c_in: int, c_out: int, stride: int = 1) -> nn.Module:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1), nn.ReLU())


class BeliefNet(nn.Module):
    """U-Net over the pooled grid: strided 3 x 3 convolutions down, 1 x 1 + 3 x 3 up."""

    def __init__(self, config: BeliefNetConfig | None = None) -> None:
        super().__init__()
        self.config = config if config is not None else BeliefNetConfig()
        w = self.config.widths
        self.down = nn.ModuleList()
        c_in = NUM_FEATURES
        for level, width in enumerate(w):
            stride = 1 if level == 0 else 2
            self.down.append(nn.Sequential(_conv(c_in, width, stride), _conv(width, width)))
            c_in = width
        self.up = nn.ModuleList()
        for level in range(len(w) - 2, -1, -1):
            self.up.append(
                nn.Sequential(
                    nn.Conv2d(c_in + w[level], w[level], 1), nn.ReLU(), _conv(w[level], w[level])
                )
            )
            c_in = w[level]
        self.head = nn.Conv2d(c_in, 1, 1)

    def forward(self, x: Tensor) -> Tensor:
        """(N, NUM_FEATURES, h, w) pooled features -> (N, 1, h, w) logits."""
        skips = []
        for block in self.down:
            x = block(x)
            skips.append(x)
        skips.pop()
        for block in self.up:
            skip = skips.pop()
            x = F.interpolate(x, size=skip.shape[-2:], mode="nearest")
            x = block(torch.cat([x, skip], dim=1))
        return self.head(x)


def edge_distance(height: int, width: int) -> np.ndarray:
    """(H, W) each cell's distance to the nearest map edge over half the shorter side."""
    rows = np.minimum(np.arange(height), np.arange(height)[::-1])
    cols = np.minimum(np.arange(width), np.arange(width)[::-1])
    dist = np.minimum(rows[:, None], cols[None, :]).astype(np.float32)
    return dist / max(min(height, width) / 2.0, 1.0)


def belief_features(seen: np.ndarray, known: np.ndarray, pool: int) -> Tensor:
    """(N, NUM_FEATURES, ceil(H/pool), ceil(W/pool)) network input from (N, H, W) knowledge.

    Args:
        seen: (N, H, W) imaged cells.
        known: (N, H, W) latest detector values (only imaged cells are read).
        pool: block side.
    """
    n, height, width = seen.shape
    s = torch.from_numpy(np.ascontiguousarray(seen, dtype=np.float32))
    k = torch.from_numpy(np.ascontiguousarray(known, dtype=np.float32)) * s
    edge = torch.from_numpy(edge_distance(height, width)).expand(n, height, width)
    stack = torch.stack([k, s, edge], dim=1)
    pooled = F.avg_pool2d(stack, pool, ceil_mode=True)
    seen_frac = pooled[:, 1:2]
    value = pooled[:, 0:1] / seen_frac.clamp_min(1e-6)
    imaged = s.mean(dim=(1, 2))
    mean_value = k.sum(dim=(1, 2)) / s.sum(dim=(1, 2)).clamp_min(1.0)
    h, w = pooled.shape[-2:]
    glob = torch.stack([imaged, mean_value], dim=1)[:, :, None, None].expand(n, 2, h, w)
    return torch.cat([value, seen_frac, pooled[:, 2:3], glob], dim=1).contiguous()


def cell_logits(net: BeliefNet, features: Tensor, height: int, width: int) -> Tensor:
    """(N, H, W) logits per cell: the network's block logits upsampled bilinearly."""
    out = net(features)
    return F.interpolate(out, size=(height, width), mode="bilinear", align_corners=False)[:, 0]


def save_belief(stem: str | Path, net: BeliefNet, record: dict[str, Any]) -> None:
    """Write ``STEM.safetensors`` and then ``STEM.json`` (which commits them), atomically."""
    stem = Path(stem)
    tensors = {k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}
    w_path, j_path = stem.with_suffix(".safetensors"), stem.with_suffix(".json")
    atomic_write_via(w_path, lambda p: save_file(tensors, p))
    doc = {"format": FORMAT, "network": dataclasses.asdict(net.config), **record}
    atomic_write_text(j_path, json.dumps(doc, indent=2, sort_keys=True) + "\n")


def load_belief(stem: str | Path) -> tuple[BeliefNet, dict[str, Any]]:
    """The belief network and its JSON record from ``STEM.safetensors`` + ``STEM.json``.

    Raises:
        CheckpointError: missing, corrupt or mismatched files (the message names them).
    """
    stem = Path(stem)
    w_path, j_path = stem.with_suffix(".safetensors"), stem.with_suffix(".json")
    try:
        doc = json.loads(j_path.read_text())
        tensors = load_file(str(w_path))
    except (OSError, ValueError, SafetensorError) as exc:
        raise CheckpointError(
            f"cannot load the belief network {str(stem)!r} ({exc}); train one with "
            f"`aoisearch train belief` or set $AOISEARCH_WEIGHTS to the shipped weights/"
        ) from exc
    if doc.get("format") != FORMAT:
        raise CheckpointError(
            f"{str(j_path)!r} is not a belief network (format {doc.get('format')!r})"
        )
    net = BeliefNet(BeliefNetConfig(**doc["network"]))
    try:
        net.load_state_dict(tensors)
    except RuntimeError as exc:
        raise CheckpointError(f"{str(w_path)!r} does not fit its network config: {exc}") from exc
    net.eval()
    return net, doc
