"""Sequence replay for the recurrent double DQN.

The buffer keeps, per lane (one lane per mission of the vector env), the stream of steps in time
order: the observation ``o_k`` seen before acting, then the action, reward and end flags of that
action. The next observation of step ``k`` is the one stored at ``k + 1``, so a window of ``L``
transitions holds ``L + 1`` observations.

With Gymnasium's next-step autoreset the step after an episode's last one only resets the lane:
it is stored with ``valid = False`` and its next observation is the new episode's first, flagged
``first``. A sampled window may therefore span an episode boundary; it never crosses one unmasked:
a transition is trained on only if it is valid, lies past the burn-in and belongs to the episode
the window starts in. The network then unrolls the whole window from a zero state in one call
(no reset inside is needed: every trained Q-value sees only steps of its own episode), and a
transition's target uses the next observation of the same episode (the final observation of a
truncated episode is stored, so its value can be bootstrapped).

Observations are stored as float32 states and egocentric maps quantised to uint8 in steps of
1/50 over [-1, 4] (exact for the map's sentinels -1, -0.5, 2 and 3; detector values to within
0.01), a sixth of the float32 memory; training sees the stored values, so an uninterrupted and a
resumed run see the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from aoisearch.config import check_int
from aoisearch.errors import ConfigError
from aoisearch.types import BoolArray, FloatArray, IntArray

EGO_STEPS = 50.0
"""Quantisation steps per unit of the stored egocentric maps."""
EGO_LOW = -1.0
"""Lowest storable egocentric-map value (OFF_MAP_VALUE)."""

_FIELDS = ("state", "ego", "action", "reward", "terminal", "truncated", "valid", "first", "episode")


@dataclass(frozen=True)
class SequenceBatch:
    """A batch of windows; ``L`` transitions each, so ``L + 1`` observations."""

    state: Tensor  # (N, L+1, state_size) float32
    ego: Tensor  # (N, L+1, side, side) float32
    first: Tensor  # (N, L+1) bool: the observation starts an episode (reset the LSTM before it)
    action: Tensor  # (N, L) int64
    reward: Tensor  # (N, L) float32
    terminal: Tensor  # (N, L) bool: the episode ended by termination (no bootstrap)
    truncated: Tensor  # (N, L) bool: the episode was cut (bootstrap from the next obs)
    mask: Tensor  # (N, L) float32: 1 for transitions that are trained on
    episode: Tensor  # (N, L+1) int64: episode id of each observation (for checks)


class SequenceReplay:
    """A ring buffer of per-lane step streams, sampled as fixed-length windows.

    Args:
        num_lanes: missions stepped together (the vector env's ``num_envs``).
        capacity: total transitions kept (split evenly over the lanes; at least ``window + 1``
            per lane).
        state_size: length of the state vector.
        map_side: side of the egocentric map.
    """

    def __init__(self, num_lanes: int, capacity: int, state_size: int, map_side: int) -> None:
        check_int("SequenceReplay", "num_lanes", num_lanes, 1)
        check_int("SequenceReplay", "capacity", capacity, num_lanes)
        self.num_lanes = num_lanes
        self.lane_capacity = capacity // num_lanes
        C, B = self.lane_capacity, num_lanes
        self.state = np.zeros((C, B, state_size), dtype=np.float32)
        self.ego = np.zeros((C, B, map_side, map_side), dtype=np.uint8)
        self.action = np.zeros((C, B), dtype=np.int64)
        self.reward = np.zeros((C, B), dtype=np.float32)
        self.terminal = np.zeros((C, B), dtype=np.bool_)
        self.truncated = np.zeros((C, B), dtype=np.bool_)
        self.valid = np.zeros((C, B), dtype=np.bool_)
        self.first = np.zeros((C, B), dtype=np.bool_)
        self.episode = np.zeros((C, B), dtype=np.int64)
        self.num_pushed = 0
        """Steps pushed so far (all lanes advance together)."""

    def __len__(self) -> int:
        """Transitions whose next observation is stored (all lanes)."""
        return max(min(self.num_pushed, self.lane_capacity) - 1, 0) * self.num_lanes

    def push(
        self,
        state: FloatArray,
        ego: FloatArray,
        first: BoolArray,
        episode: IntArray,
        action: IntArray,
        reward: FloatArray,
        terminal: BoolArray,
        truncated: BoolArray,
        valid: BoolArray,
    ) -> None:
        """Append one step of every lane: the observation before acting and what the action gave.

        Args:
            state: (B, state_size) o_k's state vector.
            ego: (B, side, side) o_k's egocentric map.
            first: (B,) o_k is the first observation of an episode.
            episode: (B,) an id of o_k's episode (unique per lane).
            action: (B,) the action taken in o_k.
            reward: (B,) its reward.
            terminal: (B,) the episode terminated with this step.
            truncated: (B,) the episode was truncated with this step.
            valid: (B,) the step was a real transition (False for an autoreset step).
        """
        k = self.num_pushed % self.lane_capacity
        self.state[k] = state
        self.ego[k] = quantise_ego(ego)
        self.first[k] = first
        self.episode[k] = episode
        self.action[k] = action
        self.reward[k] = reward
        self.terminal[k] = terminal
        self.truncated[k] = truncated
        self.valid[k] = valid
        self.num_pushed += 1

    def can_sample(self, length: int) -> bool:
        """Whether windows of ``length`` transitions can be drawn."""
        return min(self.num_pushed, self.lane_capacity) >= length + 1

    def sample(
        self, batch_size: int, length: int, burn_in: int, rng: np.random.Generator
    ) -> SequenceBatch:
        """Draw ``batch_size`` windows of ``length`` transitions, uniformly over lanes and starts.

        The first ``burn_in`` transitions of each window only warm up the recurrent state; they,
        every invalid (reset) transition and every transition of a later episode than the
        window's first observation are masked out.
        """
        if burn_in >= length:
            raise ConfigError(f"burn_in ({burn_in}) must be smaller than the window ({length})")
        if not self.can_sample(length):
            raise ConfigError(
                f"the replay holds {min(self.num_pushed, self.lane_capacity)} steps per lane; "
                f"a window needs {length + 1}"
            )
        oldest = max(self.num_pushed - self.lane_capacity, 0)
        newest_start = self.num_pushed - 1 - length
        starts = rng.integers(oldest, newest_start + 1, size=batch_size)
        lanes = rng.integers(0, self.num_lanes, size=batch_size)
        t_obs = (starts[:, None] + np.arange(length + 1)[None, :]) % self.lane_capacity
        t_tr = t_obs[:, :-1]
        lane_obs = lanes[:, None]
        episode = self.episode[t_obs, lane_obs]
        same = episode[:, :-1] == episode[:, :1]
        mask = (self.valid[t_tr, lane_obs] & same).astype(np.float32)
        mask[:, :burn_in] = 0.0
        return SequenceBatch(
            state=torch.from_numpy(self.state[t_obs, lane_obs]),
            ego=torch.from_numpy(dequantise_ego(self.ego[t_obs, lane_obs])),
            first=torch.from_numpy(self.first[t_obs, lane_obs]),
            action=torch.from_numpy(self.action[t_tr, lane_obs]),
            reward=torch.from_numpy(self.reward[t_tr, lane_obs]),
            terminal=torch.from_numpy(self.terminal[t_tr, lane_obs]),
            truncated=torch.from_numpy(self.truncated[t_tr, lane_obs]),
            mask=torch.from_numpy(mask),
            episode=torch.from_numpy(episode),
        )

    def state_dict(self) -> dict[str, Tensor]:
        """The buffer's contents as tensors (for exact resume)."""
        out = {
            name: torch.from_numpy(np.ascontiguousarray(getattr(self, name))) for name in _FIELDS
        }
        out["num_pushed"] = torch.tensor(self.num_pushed, dtype=torch.int64)
        return out

    def load_state_dict(self, tensors: dict[str, Tensor]) -> None:
        """Restore :meth:`state_dict`; refuses a buffer of another shape."""
        for name in _FIELDS:
            current = getattr(self, name)
            value = tensors[name].numpy()
            if value.shape != current.shape or value.dtype != current.dtype:
                raise ConfigError(
                    f"replay field {name!r} has shape {value.shape} {value.dtype}; "
                    f"this buffer needs {current.shape} {current.dtype}"
                )
            current[...] = value
        self.num_pushed = int(tensors["num_pushed"])


def quantise_ego(ego: np.ndarray) -> np.ndarray:
    """Egocentric-map values -> uint8 codes (see the module docstring)."""
    codes = np.rint((np.asarray(ego, dtype=np.float32) - EGO_LOW) * EGO_STEPS)
    return np.clip(codes, 0, 255).astype(np.uint8)


def dequantise_ego(codes: np.ndarray) -> FloatArray:
    """uint8 codes -> float32 egocentric-map values."""
    return (codes.astype(np.float32) / np.float32(EGO_STEPS) + np.float32(EGO_LOW)).astype(
        np.float32
    )
