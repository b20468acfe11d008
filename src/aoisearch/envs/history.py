"""The last k observations stacked: the paper's [5, 31] and [5, 625] inputs (BRIEF §3).

Gymnasium's ``FrameStackObservation`` stacks every key of a Dict space with its original shape;
the paper's networks want the egocentric map flattened and only some keys stacked, so these
wrappers stack the chosen keys flattened to one row per step, oldest first, zero-padded at the
start of an episode, and pass the other keys (Mission-v1's ``global`` and ``budget``) through.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space

from aoisearch.config import check_int
from aoisearch.errors import ConfigError

DEFAULT_KEYS = ("state", "ego")


def _stacked_space(space: spaces.Space, length: int, keys: Sequence[str]) -> spaces.Dict:
    if not isinstance(space, spaces.Dict):
        raise ConfigError(f"HistoryStack needs a Dict observation space; got {space}")
    missing = [k for k in keys if k not in space.spaces]
    if missing:
        raise ConfigError(
            f"HistoryStack keys {missing} are not in the observation space "
            f"(keys: {', '.join(space.spaces)})"
        )
    out: dict[str, spaces.Space] = {}
    for key, sub in space.spaces.items():
        if key in keys:
            assert isinstance(sub, spaces.Box)
            low = np.tile(sub.low.reshape(1, -1), (length, 1))
            high = np.tile(sub.high.reshape(1, -1), (length, 1))
            # zero padding must lie inside the space
            out[key] = spaces.Box(np.minimum(low, 0), np.maximum(high, 0), dtype=sub.dtype)
        else:
            out[key] = sub
    return spaces.Dict(out)


def _shapes(space: spaces.Dict, keys: Sequence[str]) -> dict[str, tuple[int, int]]:
    """(length, n) of every stacked key."""
    out = {}
    for key in keys:
        shape = space.spaces[key].shape
        assert shape is not None and len(shape) == 2
        out[key] = (int(shape[0]), int(shape[1]))
    return out


class HistoryStack(gym.Wrapper):
    """Stack the last ``length`` observations of a single environment.

    Observation:
        For each key in ``keys``: ``(length, n)`` with n the key's size (state (5, 31), ego
        (5, 625) for Navigate-v1), oldest row first, rows before the episode's first step zero;
        other keys unchanged.

    Args:
        env: an environment with a Dict observation space.
        length: k, the number of steps stacked (5 in the paper).
        keys: the keys to stack.
    """

    def __init__(self, env: gym.Env, length: int = 5, keys: Sequence[str] = DEFAULT_KEYS) -> None:
        super().__init__(env)
        check_int("HistoryStack", "length", length, 1, 10_000)
        self.length = length
        self.keys = tuple(keys)
        self.observation_space = _stacked_space(env.observation_space, length, self.keys)
        self._shapes = _shapes(self.observation_space, self.keys)
        self._history: dict[str, np.ndarray] = {}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset the environment and clear the history."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._history = {k: np.zeros(shape, dtype=np.float32) for k, shape in self._shapes.items()}
        return self._push(obs), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], Any, bool, bool, dict[str, Any]]:
        """Step the environment and append its observation to the history."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._push(obs), reward, terminated, truncated, info

    def _push(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = dict(obs)
        for key in self.keys:
            buf = self._history[key]
            buf[:-1] = buf[1:]
            buf[-1] = np.asarray(obs[key]).reshape(-1)
            out[key] = buf.copy()
        return out


class HistoryStackVector(VectorWrapper):
    """Stack the last ``length`` observations of every sub-environment of a vector env.

    The vector environment must autoreset on the next step (as the aoisearch vector envs and
    Gymnasium's defaults do): the observation returned one step after an episode ended starts a
    new, zero-padded history.

    Observation:
        For each key in ``keys``: ``(num_envs, length, n)``; other keys unchanged.
    """

    def __init__(self, env: VectorEnv, length: int = 5, keys: Sequence[str] = DEFAULT_KEYS) -> None:
        super().__init__(env)
        mode = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if mode != AutoresetMode.NEXT_STEP:
            raise ConfigError(f"HistoryStackVector needs next-step autoreset; the env uses {mode}")
        check_int("HistoryStackVector", "length", length, 1, 10_000)
        self.length = length
        self.keys = tuple(keys)
        self.single_observation_space = _stacked_space(
            env.single_observation_space, length, self.keys
        )
        self.observation_space = batch_space(self.single_observation_space, env.num_envs)
        n = env.num_envs
        shapes = _shapes(self.single_observation_space, self.keys)
        self._history = {k: np.zeros((n, *shape), dtype=np.float32) for k, shape in shapes.items()}
        self._ended = np.zeros(env.num_envs, dtype=np.bool_)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset (all or ``options['reset_mask']``) and clear those histories."""
        mask = None if options is None else options.get("reset_mask")
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        cleared = np.ones(self.num_envs, dtype=np.bool_) if mask is None else np.asarray(mask)
        self._ended[cleared] = False
        return self._push(obs, cleared), info

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], Any, Any, Any, dict[str, Any]]:
        """Step; sub-environments autoreset this step start a new history."""
        obs, reward, terminated, truncated, info = self.env.step(actions)
        restarted = self._ended
        self._ended = np.logical_or(terminated, truncated)
        return self._push(obs, restarted), reward, terminated, truncated, info

    def _push(self, obs: dict[str, np.ndarray], cleared: np.ndarray) -> dict[str, np.ndarray]:
        out = dict(obs)
        for key in self.keys:
            buf = self._history[key]
            buf[:, :-1] = buf[:, 1:]
            buf[cleared, :-1] = 0.0
            buf[:, -1] = np.asarray(obs[key]).reshape(self.num_envs, -1)
            out[key] = buf.copy()
        return out
