"""Stable-Baselines3's ``VecEnv`` over a native vector environment of any task.

SB3's usual route — ``make_vec_env`` of single environments — steps B copies of a world of one
mission in a Python loop; :class:`Sb3VecEnv` hands SB3 the batched world itself (one kernel call
per step for all B missions), for Navigate, Exploit and Mission alike::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from aoisearch.envs import NavigateVectorEnv
    from aoisearch.envs.sb3 import Sb3VecEnv

    venv = VecMonitor(Sb3VecEnv(NavigateVectorEnv(64), seed=0))
    PPO("MultiInputPolicy", venv).learn(100_000)

Gymnasium's native vector envs reset an ended sub-environment on the *next* step; SB3 expects the
reset in the same step, with the last observation in ``info["terminal_observation"]``. So an
ended mission is reset at once (``reset_mask``), and only the ended missions get an info dict
(their last observation, ``TimeLimit.truncated`` and the task's info values as Python scalars):
building B dicts every step would cost more than the step. Wrap it in SB3's ``VecMonitor`` for
episode returns and lengths.

Importing this module imports ``stable_baselines3`` (the ``rl`` extra).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium.vector import VectorEnv
from stable_baselines3.common.vec_env import VecEnv

from aoisearch.errors import ConfigError


def end_info(values: Mapping[str, Any], last_obs: Any, truncated: bool) -> dict[str, Any]:
    """SB3's info of an ended episode: the task's info values (scalars as Python values, arrays
    such as the (5,) action mask as copies), ``terminal_observation`` and
    ``TimeLimit.truncated`` (True when a limit cut the episode short, so PPO bootstraps)."""
    info: dict[str, Any] = {
        key: np.asarray(value).item() if np.ndim(value) == 0 else np.array(value, copy=True)
        for key, value in values.items()
    }
    info["terminal_observation"] = last_obs
    info["TimeLimit.truncated"] = truncated
    return info


class Sb3VecEnv(VecEnv):
    """A native vector environment (:class:`~aoisearch.envs.task_env.TaskVectorEnv`) for SB3.

    Args:
        env: a ``NavigateVectorEnv``, ``ExploitVectorEnv`` or ``MissionVectorEnv`` (any native
            vector environment of this package), with fresh observations (``copy=True``, the
            default).
        seed: seed of the first reset (mission i gets seed + i); SB3's ``seed()`` overrides it
            for the next reset. None: unseeded.
    """

    def __init__(self, env: VectorEnv, seed: int | None = None) -> None:
        if not hasattr(env, "task"):
            raise ConfigError(
                f"Sb3VecEnv needs a native vector environment of aoisearch (NavigateVectorEnv, "
                f"ExploitVectorEnv or MissionVectorEnv); got {type(env).__name__}"
            )
        if getattr(env, "copy", True) is False:
            raise ConfigError(
                "Sb3VecEnv needs a vector environment built with copy=True: SB3 stores the "
                "previous step's observation in its rollout buffer only after the next step, "
                "which overwrites the buffers a copy=False environment hands out"
            )
        self.env = env  # before VecEnv.__init__, which reads render_mode through get_attr
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._first_seed = None if seed is None else int(seed)
        self._actions = np.zeros(env.num_envs, dtype=np.int64)

    def reset(self) -> Any:
        """Start every mission (seeded by the constructor's or SB3's seed, once)."""
        seed = self._seeds[0] if self._seeds[0] is not None else self._first_seed
        obs, _ = self.env.reset(seed=seed)
        self._first_seed = None
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions of the next step."""
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every mission; reset those that ended, keeping their last observation."""
        obs, reward, terminated, truncated, info = self.env.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if not dones.any():
            return obs, reward.astype(np.float32), dones, infos
        keys = [k for k in info if not k.startswith("_")]
        for i in np.flatnonzero(dones):
            last = {k: v[i].copy() for k, v in obs.items()} if isinstance(obs, dict) else obs[i]
            row = {key: info[key][i] for key in keys}
            infos[i] = end_info(row, last, bool(truncated[i] and not terminated[i]))
        obs, _ = self.env.reset(options={"reset_mask": dones})
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        """Close the vector environment."""
        self.env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The attribute of the vector environment, once per (selected) mission."""
        return [getattr(self.env, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the vector environment (shared by all missions)."""
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list:
        """Call a method of the vector environment once."""
        return [getattr(self.env, method_name)(*args, **kw)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """No Gymnasium wrappers sit between SB3 and the batched task."""
        return [False] * len(list(self._get_indices(indices)))
