"""The paper's two-stream network (Fig. 2) and its no-LSTM ablation.

State stream ``[T, n_state] -> FC 64 -> FC 10``; map stream ``[T, 625] -> FC 100 -> FC 100``;
both concatenated (110) -> LSTM 110 -> a linear head (5 Q-values, 5 action logits or 1 value).
Every width is a :class:`NetworkConfig` field. Inputs are sequences ``(B, T, ...)``; the recurrent
state ``(h, c)`` (each ``(1, B, lstm_size)``) is carried across calls at acting time and reset to
zero wherever ``starts`` marks the first step of an episode, so one call can also train on a stored
sequence that spans an episode boundary.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn

from aoisearch.config import check_int, check_range, from_mapping
from aoisearch.errors import ConfigError
from aoisearch.sim.config import WorldConfig
from aoisearch.sim.constants import DRONE_VALUE, UNSEEN_VALUE
from aoisearch.sim.layout import StateLayout

NAVIGATE_LAYOUT = WorldConfig().state_layout(with_offset=True)
"""The paper's navigation state (s = 2): o_t (25), V of 4 neighbours, the offset to T_L: 31."""
EXPLOIT_LAYOUT = NAVIGATE_LAYOUT.without_offset()
"""The paper's exploitation state: o_t and V, 29 entries."""

RecurrentState = tuple[Tensor, Tensor]
"""(h, c) of the LSTM, each (1, B, lstm_size); (1, B, 0) tensors for the no-LSTM variant."""


@dataclass(frozen=True, kw_only=True)
class NetworkConfig:
    """Shape of the two-stream network; the defaults are the paper's navigation network."""

    state_size: int = NAVIGATE_LAYOUT.size
    """n_state: 31 for pi_n (o_t, V, offset to T_L), 29 for pi_r (o_t, V): a StateLayout's size."""
    map_side: int = 25
    """Side of the egocentric map m_t; the map stream sees map_side**2 inputs."""
    state_hidden: tuple[int, ...] = (64, 10)
    """Widths of the state stream's fully-connected layers."""
    map_hidden: tuple[int, ...] = (100, 100)
    """Widths of the map stream's fully-connected layers."""
    lstm_size: int = 110
    """Width of the recurrent layer (a fully-connected layer of this width when recurrent=False)."""
    recurrent: bool = True
    """LSTM after the streams (the paper); False gives the ablation's plain feed-forward net."""
    offset_features: int = StateLayout.NUM_OFFSET
    """Trailing state entries that are cell offsets (d_row, d_col to T_L); 0 for pi_r."""
    offset_scale: float = 1.0 / 12.0
    """Offsets are multiplied by this before the network (cells -> about [-2, 2])."""
    center_on_drone: bool = False
    """Shift m_t so the drone's cell (marked DRONE_VALUE) is at its centre before the map stream
    (cells shifted in from outside the window read UNSEEN_VALUE). m_t is re-centred only on
    reaching T_L or leaving the window, so without this the same surroundings reach the
    fully-connected map stream at a different place every step. The paper: False."""

    def __post_init__(self) -> None:
        owner = "NetworkConfig"
        check_int(owner, "state_size", self.state_size, 1, 100_000)
        check_int(owner, "map_side", self.map_side, 1, 1000)
        check_int(owner, "lstm_size", self.lstm_size, 1, 100_000)
        check_int(owner, "offset_features", self.offset_features, 0, self.state_size)
        check_range(owner, "offset_scale", self.offset_scale, 0.0, None, low_open=True)
        for name in ("state_hidden", "map_hidden"):
            widths = getattr(self, name)
            if not isinstance(widths, tuple) or not widths:
                raise ConfigError(
                    f"{owner}.{name} must be a non-empty tuple of layer widths, got {widths!r}"
                )
            for w in widths:
                check_int(owner, f"{name}[]", w, 1, 100_000)

    @property
    def map_size(self) -> int:
        """Inputs of the map stream, map_side**2 (625)."""
        return self.map_side**2

    @property
    def feature_size(self) -> int:
        """Width of the concatenated streams (110 for the paper's net)."""
        return self.state_hidden[-1] + self.map_hidden[-1]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready field values (tuples become lists)."""
        return {
            k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NetworkConfig:
        """Inverse of :meth:`to_dict`."""
        return from_mapping(cls, data)


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for n_in, n_out in itertools.pairwise(sizes):
        layers += [nn.Linear(n_in, n_out), nn.ReLU()]
    return nn.Sequential(*layers)


class TwoStreamTrunk(nn.Module):
    """State stream + map stream -> concatenation -> LSTM (or FC): features of width lstm_size."""

    state_scale: Tensor  # (state_size,) a registered buffer

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        self.config = config
        self.state_stream = _mlp([config.state_size, *config.state_hidden])
        self.map_stream = _mlp([config.map_size, *config.map_hidden])
        scale = torch.ones(config.state_size)
        if config.offset_features:
            scale[-config.offset_features :] = config.offset_scale
        self.register_buffer("state_scale", scale, persistent=False)
        self.lstm: nn.LSTM | None = None
        self.fc: nn.Sequential | None = None
        if config.recurrent:
            self.lstm = nn.LSTM(config.feature_size, config.lstm_size, batch_first=True)
        else:
            self.fc = _mlp([config.feature_size, config.lstm_size])

    @property
    def hidden_size(self) -> int:
        """Width of each of h and c (0 for the no-LSTM variant)."""
        return self.config.lstm_size if self.config.recurrent else 0

    def initial_state(self, batch: int) -> RecurrentState:
        """Zero recurrent state for ``batch`` sequences."""
        device = self.state_scale.device
        zeros = torch.zeros(1, batch, self.hidden_size, device=device)
        return zeros, zeros.clone()

    def forward(
        self,
        state: Tensor,
        ego: Tensor,
        hidden: RecurrentState | None = None,
        starts: Tensor | None = None,
    ) -> tuple[Tensor, RecurrentState]:
        """Features of a batch of sequences.

        Args:
            state: (B, T, state_size) float.
            ego: (B, T, map_side, map_side) or (B, T, map_size) float.
            hidden: the recurrent state before the first step; zeros when None.
            starts: (B, T) bool, True where a step is the first of an episode: the recurrent
                state is zeroed before that step.

        Returns:
            features (B, T, lstm_size) and the recurrent state after the last step.
        """
        B, T = state.shape[0], state.shape[1]
        side = self.config.map_side
        ego = ego.reshape(B, T, side, side)
        if self.config.center_on_drone:
            ego = center_on_drone(ego)
        x = torch.cat(
            [self.state_stream(state * self.state_scale), self.map_stream(ego.reshape(B, T, -1))],
            dim=-1,
        )
        if hidden is None:
            hidden = self.initial_state(B)
        if self.lstm is None:
            assert self.fc is not None
            return self.fc(x), hidden
        if starts is None:
            out, hidden = self.lstm(x, hidden)
            return out, hidden
        keep = (~starts.bool()).to(x.dtype)  # (B, T)
        # Split the sequence at the steps where any lane starts an episode; in between one fused
        # LSTM call runs the whole segment.
        cut_steps = [0, *[t for t in range(1, T) if bool(starts[:, t].any())], T]
        outs = []
        h, c = hidden
        for t0, t1 in itertools.pairwise(cut_steps):
            mask = keep[:, t0].view(1, B, 1)
            out, (h, c) = self.lstm(x[:, t0:t1], (h * mask, c * mask))
            outs.append(out)
        return torch.cat(outs, dim=1), (h, c)


class TwoStreamNet(nn.Module):
    """The trunk with one linear head: Q-values, action logits or a value.

    Args:
        config: the network's shape.
        num_outputs: width of the head (5 actions, or 1 for a value network).
    """

    def __init__(self, config: NetworkConfig, num_outputs: int) -> None:
        super().__init__()
        check_int("TwoStreamNet", "num_outputs", num_outputs, 1, 100_000)
        self.config = config
        self.num_outputs = num_outputs
        self.trunk = TwoStreamTrunk(config)
        self.head = nn.Linear(config.lstm_size, num_outputs)

    def initial_state(self, batch: int) -> RecurrentState:
        """Zero recurrent state for ``batch`` sequences."""
        return self.trunk.initial_state(batch)

    def forward(
        self,
        state: Tensor,
        ego: Tensor,
        hidden: RecurrentState | None = None,
        starts: Tensor | None = None,
    ) -> tuple[Tensor, RecurrentState]:
        """Head outputs (B, T, num_outputs) and the recurrent state (see TwoStreamTrunk)."""
        features, hidden = self.trunk(state, ego, hidden, starts)
        return self.head(features), hidden


def center_on_drone(ego: Tensor) -> Tensor:
    """Shift each egocentric map (..., S, S) so its DRONE_VALUE cell is at the centre.

    Cells shifted in from beyond the window read UNSEEN_VALUE; a map without a drone mark is
    returned unchanged.
    """
    shape = ego.shape
    side = shape[-1]
    half = side // 2
    padded_side = side + 2 * half
    flat = ego.reshape(-1, side * side)
    # DRONE_VALUE is the largest value m_t holds, so the maximum finds the mark
    top, where = flat.max(dim=-1)
    has = top == DRONE_VALUE
    d_row = torch.where(has, where // side - half, 0)
    d_col = torch.where(has, where % side - half, 0)
    padded = torch.nn.functional.pad(
        flat.reshape(-1, side, side), (half, half, half, half), value=UNSEEN_VALUE
    ).reshape(-1, padded_side * padded_side)
    offs = torch.arange(side, device=ego.device) + half
    base = (offs[:, None] * padded_side + offs[None, :]).reshape(1, -1)  # the unshifted window
    index = base + (d_row * padded_side + d_col)[:, None]
    return padded.gather(1, index).reshape(shape)
