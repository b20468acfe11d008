"""The learned belief: a small U-Net from what the drone knows to P(AoI) of every cell.

Input (:func:`belief_features`, built from ``world.seen`` and ``world.known`` only, never the
truth), pooled to blocks of ``BeliefNetConfig.pool`` x ``pool`` cells:

- the mean detector value of the imaged cells of each block (0 where none is imaged);
- the imaged fraction of each block;
- the block's distance to the map edge (over the shorter side);
- two constants per mission: the imaged fraction of the whole map and the mean imaged detector
  value (what the map holds so far);
- with ``BeliefNetConfig.family_cue``, the family cue: the fraction of the imaged cells that read
  exactly 0 (below half a quantum of ``ZERO_READING``), per block and over the whole map. The
  generated maps' detector has a noise floor (every reading >= 0.018) while the real mining
  rasters read exact zeros off the mines (73-96 % of the cells of the training and validation
  windows), so the network can tell the families apart from what the drone has seen.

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

import numba as nb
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
"""Inputs without the family cue (:func:`belief_features`)."""
NUM_CUE_FEATURES = 2
"""The family cue's inputs (per block and per map zero-reading fractions)."""
ZERO_READING = 0.5 / 255.0
"""Detector readings below this count as exact zeros (half the training data's quantum)."""
MINING_GATE = 0.1
"""With ``BeliefNetConfig.mining_expert``: the mining expert predicts a map once at least this
fraction of its imaged cells read exact zeros (never on the generated maps, whose detector has a
noise floor; 94 % of the mining validation states)."""
WEIGHTS_STEM = "belief"
FORMAT = "aoisearch-belief"


@dataclass(frozen=True, kw_only=True)
class BeliefNetConfig:
    """The belief network's shape."""

    pool: int = 4
    """Cells per block side of the network's input and output grid."""
    widths: tuple[int, ...] = (16, 32, 32, 32)
    """Channels of each level of the U-Net, finest first (each level halves the grid)."""
    family_cue: bool = False
    """Add the family cue inputs (the zero-reading fractions; False: the first shipped net)."""
    mining_expert: bool = False
    """A second U-Net of the same shape (``BeliefNet.expert``) predicts the maps the family cue
    gates to mining (``MINING_GATE``); the first one all others (trained on generated maps)."""

    @property
    def num_inputs(self) -> int:
        """Input channels of each U-Net."""
        return NUM_FEATURES + (NUM_CUE_FEATURES if self.family_cue else 0)

    @property
    def cue_features(self) -> bool:
        """:func:`belief_features` computes the cue (an input, or the expert's gate)."""
        return self.family_cue or self.mining_expert

    def __post_init__(self) -> None:
        check_int("BeliefNetConfig", "pool", self.pool, 1, 64)
        if not self.widths or any(int(w) < 1 for w in self.widths):
            raise CheckpointError(f"BeliefNetConfig.widths must be positive; got {self.widths}")
        object.__setattr__(self, "widths", tuple(int(w) for w in self.widths))
        object.__setattr__(self, "family_cue", bool(self.family_cue))
        object.__setattr__(self, "mining_expert", bool(self.mining_expert))


def _conv(c_in: int, c_out: int, stride: int = 1) -> nn.Module:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1), nn.ReLU())


class UNet(nn.Module):
    """U-Net over the pooled grid: strided 3 x 3 convolutions down, 1 x 1 + 3 x 3 up."""

    def __init__(self, widths: tuple[int, ...], c_in: int) -> None:
        super().__init__()
        w = widths
        self.down = nn.ModuleList()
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
        """(N, c_in, h, w) pooled features -> (N, 1, h, w) logits."""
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


class BeliefNet(UNet):
    """The belief: a U-Net, and with ``mining_expert`` a second one (``expert``) for the maps
    the family cue gates to mining (:func:`mining_gate`)."""

    def __init__(self, config: BeliefNetConfig | None = None) -> None:
        config = config if config is not None else BeliefNetConfig()
        super().__init__(config.widths, config.num_inputs)
        self.config = config
        self.expert = UNet(config.widths, config.num_inputs) if config.mining_expert else None

    def forward(self, x: Tensor) -> Tensor:
        """(N, C, h, w) :func:`net_features` -> (N, 1, h, w) logits."""
        trunk = x[:, : self.config.num_inputs]
        if self.expert is None:
            return super().forward(trunk)
        gate = mining_gate(x)
        if bool(gate.all()):
            return self.expert(trunk)
        if not bool(gate.any()):
            return super().forward(trunk)
        out = x.new_empty((x.shape[0], 1, *x.shape[2:]))
        out[~gate] = super().forward(trunk[~gate])
        out[gate] = self.expert(trunk[gate])
        return out


def mining_gate(x: Tensor) -> Tensor:
    """(N,) bool: the states whose zero-reading fraction (a cue feature) is >= MINING_GATE."""
    return x[:, NUM_FEATURES + 1, 0, 0] >= MINING_GATE


def edge_cells(height: int, width: int) -> np.ndarray:
    """(H, W) int64 each cell's distance, in cells, to the nearest map edge (0 on the edge)."""
    rows = np.minimum(np.arange(height), np.arange(height)[::-1])
    cols = np.minimum(np.arange(width), np.arange(width)[::-1])
    return np.minimum(rows[:, None], cols[None, :])


def edge_distance(height: int, width: int) -> np.ndarray:
    """(H, W) each cell's distance to the nearest map edge over half the shorter side."""
    dist = edge_cells(height, width).astype(np.float32)
    return dist / max(min(height, width) / 2.0, 1.0)


def belief_features(
    seen: np.ndarray, known: np.ndarray, pool: int, family_cue: bool = False
) -> Tensor:
    """(N, C, ceil(H/pool), ceil(W/pool)) network input from (N, H, W) knowledge.

    Args:
        seen: (N, H, W) imaged cells.
        known: (N, H, W) latest detector values (only imaged cells are read).
        pool: block side.
        family_cue: add the zero-reading fractions (C = NUM_FEATURES + NUM_CUE_FEATURES, else
            NUM_FEATURES).
    """
    n, height, width = seen.shape
    s = torch.from_numpy(np.ascontiguousarray(seen, dtype=np.float32))
    known_t = torch.from_numpy(np.ascontiguousarray(known, dtype=np.float32))
    k = known_t * s
    edge = torch.from_numpy(edge_distance(height, width)).expand(n, height, width)
    layers = [k, s, edge]
    if family_cue:
        layers.append((known_t < ZERO_READING).float() * s)
    pooled = F.avg_pool2d(torch.stack(layers, dim=1), pool, ceil_mode=True)
    seen_frac = pooled[:, 1:2]
    value = pooled[:, 0:1] / seen_frac.clamp_min(1e-6)
    imaged_count = s.sum(dim=(1, 2))
    imaged = s.mean(dim=(1, 2))
    mean_value = k.sum(dim=(1, 2)) / imaged_count.clamp_min(1.0)
    h, w = pooled.shape[-2:]
    glob = torch.stack([imaged, mean_value], dim=1)[:, :, None, None].expand(n, 2, h, w)
    parts = [value, seen_frac, pooled[:, 2:3], glob]
    if family_cue:
        zeros = pooled[:, 3:4] / seen_frac.clamp_min(1e-6)
        zero_frac = layers[3].sum(dim=(1, 2)) / imaged_count.clamp_min(1.0)
        parts += [zeros, zero_frac[:, None, None, None].expand(n, 1, h, w)]
    return torch.cat(parts, dim=1).contiguous()


@nb.njit(cache=True, nogil=True)
def pooled_knowledge(seen, known, pool, family_cue, edge, out):  # pragma: no cover - jitted
    """:func:`belief_features` of one mission in one pass, written into ``out`` (h, w, C).

    The act-time form of the same inputs (tested equal to :func:`belief_features` within float
    rounding: sums are taken in float64 here, in float32 there). ``edge`` (h, w) is the pooled
    edge distance (:func:`pooled_edge`); ``out``'s last axis is the channel, so a torch view of
    it permuted to (C, h, w) is channels-last.
    """
    height, width = seen.shape
    h, w = out.shape[0], out.shape[1]
    zero = np.float32(ZERO_READING)
    total_k = 0.0
    total_s = 0
    total_z = 0
    for bi in range(h):
        r0, r1 = bi * pool, min((bi + 1) * pool, height)
        for bj in range(w):
            c0, c1 = bj * pool, min((bj + 1) * pool, width)
            sk = 0.0
            ss = 0
            sz = 0
            for i in range(r0, r1):
                for j in range(c0, c1):
                    if seen[i, j]:
                        v = known[i, j]
                        ss += 1
                        sk += v
                        if v < zero:
                            sz += 1
            out[bi, bj, 0] = sk / ss if ss > 0 else 0.0
            out[bi, bj, 1] = ss / ((r1 - r0) * (c1 - c0))
            out[bi, bj, 2] = edge[bi, bj]
            if family_cue:
                out[bi, bj, NUM_FEATURES] = sz / ss if ss > 0 else 0.0
            total_k += sk
            total_s += ss
            total_z += sz
    imaged = total_s / (height * width)
    mean_value = total_k / max(total_s, 1)
    zero_frac = total_z / max(total_s, 1)
    for bi in range(h):
        for bj in range(w):
            out[bi, bj, 3] = imaged
            out[bi, bj, 4] = mean_value
            if family_cue:
                out[bi, bj, NUM_FEATURES + 1] = zero_frac


def pooled_edge(height: int, width: int, pool: int) -> np.ndarray:
    """(h, w) the edge-distance input of :func:`belief_features` (the same for every mission)."""
    edge = torch.from_numpy(edge_distance(height, width))[None, None]
    return F.avg_pool2d(edge, pool, ceil_mode=True)[0, 0].numpy()


def net_features(net: BeliefNet, seen: np.ndarray, known: np.ndarray) -> Tensor:
    """:func:`belief_features` with the network's own pool and inputs."""
    return belief_features(seen, known, net.config.pool, net.config.cue_features)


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
