"""Stable-Baselines3 over the PettingZoo parallel environments: parameter-shared PPO for K drones.

:class:`Sb3ParallelVecEnv` makes M parallel environments of K drones one SB3 ``VecEnv`` of
M x K slots: slot ``m * K + k`` is ``drone_k`` of environment m. One policy acts for every slot,
so PPO (or sb3-contrib's ``MaskablePPO``) trains one set of parameters on all drones' steps::

    from sb3_contrib import MaskablePPO
    from aoisearch.envs.sb3_parallel import parallel_vec_env

    venv = parallel_vec_env("navigate", num_envs=4, drones=2, seed=0)  # 8 slots
    MaskablePPO("MultiInputPolicy", venv).learn(100_000)

Agents end at different times (a drone reaches its region while the others fly on), which a
fixed-size ``VecEnv`` cannot show as a missing slot. So:

- The step an agent's episode ends, its slot reports ``done`` with SB3's end-of-episode info
  (``terminal_observation``, ``TimeLimit.truncated`` -- PPO bootstraps a truncated leg --, the
  task's info values, and ``episode`` = the agent's return ``r``, length ``l`` and time ``t``).
- Until its environment ends, the slot is a **placeholder**: its observation is
  :meth:`~Sb3ParallelVecEnv.placeholder_observation` (zeros, clipped into the space), its
  reward 0, its action ignored (the drone holds, as the parallel env holds a done drone), its
  mask allows only ``HOVER`` and every placeholder step is ``done`` (a one-step episode with
  info ``{"placeholder": True}``). Being done, a placeholder step never enters the advantage of
  a real step; with ``MaskablePPO`` its only allowed action has log-probability 0, so it adds
  nothing to the policy gradient or the entropy (the value head learns V = 0 for it).
- When no agent of an environment is left, that environment resets at once (the next
  mission or leg; unseeded, its generator goes on), and all its slots get the new episode's
  first observations.

Because placeholder steps are dones, do **not** wrap this in SB3's ``VecMonitor`` (it would
count each as an episode): the adapter writes ``info["episode"]`` itself, for real agent
episodes only, which is what SB3's logger (``ep_rew_mean``) reads. Likewise SB3's
``evaluate_policy`` counts placeholder dones; evaluate on the parallel environment instead.

Importing this module imports ``stable_baselines3`` (the ``rl`` extra).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from aoisearch.envs.parallel import TaskParallelEnv, parallel_env
from aoisearch.envs.sb3 import end_info
from aoisearch.errors import ConfigError
from aoisearch.sim import NUM_ACTIONS, Action

PLACEHOLDER_INFO = "placeholder"
"""Info key set (True) on the steps of a slot whose agent is done while its mission goes on."""


class Sb3ParallelVecEnv(VecEnv):
    """M PettingZoo parallel environments of K agents as one SB3 ``VecEnv`` of M x K slots.

    Args:
        envs: the parallel environments (:class:`~aoisearch.envs.parallel.TaskParallelEnv`),
            all with the same agents and spaces, or one such environment.
        seed: seed of the first reset (environment m gets seed + m); SB3's ``seed()``
            overrides it for the next reset. None: unseeded.

    Raises:
        ConfigError: no environment, one that is not an aoisearch parallel environment, the
            same object twice, or environments whose agents or spaces differ.
    """

    def __init__(
        self, envs: TaskParallelEnv | Sequence[TaskParallelEnv], seed: int | None = None
    ) -> None:
        envs = [envs] if isinstance(envs, TaskParallelEnv) else list(envs)
        _check_envs(envs)
        first = envs[0]
        self.envs = envs  # before VecEnv.__init__, which reads render_mode through get_attr
        self.agents_per_env = len(first.possible_agents)
        self._row = {agent: k for k, agent in enumerate(first.possible_agents)}
        obs_space = first.observation_space(first.possible_agents[0])
        super().__init__(len(envs) * self.agents_per_env, obs_space, spaces.Discrete(NUM_ACTIONS))
        self._first_seed = None if seed is None else int(seed)
        self._actions = np.zeros(self.num_envs, dtype=np.int64)
        self._placeholder = _placeholder(obs_space)
        self._obs = _empty_batch(obs_space, self.num_envs)
        self._live = np.zeros(self.num_envs, dtype=np.bool_)  # (M*K,) the slot's agent acts
        self._return = np.zeros(self.num_envs, dtype=np.float64)  # (M*K,) episode so far
        self._length = np.zeros(self.num_envs, dtype=np.int64)
        self._started = time.perf_counter()
        self._ready = False

    def placeholder_observation(self) -> Any:
        """The observation of a placeholder slot: zeros, clipped into the observation space."""
        return _copy(self._placeholder)

    def reset(self) -> Any:
        """Begin an episode in every environment (seeded by the constructor's or SB3's seed)."""
        seed = self._seeds[0] if self._seeds[0] is not None else self._first_seed
        for m in range(len(self.envs)):
            self._reset_env(m, None if seed is None else seed + m)
        self._first_seed = None
        self._reset_seeds()
        self._ready = True
        return _copy(self._obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions of the next step: one int in [0, 5) per slot."""
        acts = np.asarray(actions)
        if acts.size != self.num_envs or not np.issubdtype(acts.dtype, np.integer):
            raise ConfigError(
                f"actions must be {self.num_envs} integers (one per slot = environment x "
                f"agent); got {acts.dtype} of shape {acts.shape}"
            )
        self._actions = acts.astype(np.int64).reshape(self.num_envs)

    def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every environment; placeholders for done agents, reset environments that ended."""
        if not self._ready:
            raise ConfigError("call reset() before step()")
        K = self.agents_per_env
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = ~self._live  # placeholder steps are done
        infos: list[dict[str, Any]] = [{PLACEHOLDER_INFO: True} if done else {} for done in dones]
        for m, env in enumerate(self.envs):
            base = m * K
            live = list(env.agents)
            actions = {a: int(self._actions[base + self._row[a]]) for a in live}
            obs, rew, term, trunc, info = env.step(actions)
            for agent in live:
                slot = base + self._row[agent]
                rewards[slot] = rew[agent]
                self._return[slot] += rew[agent]
                self._length[slot] += 1
                if term[agent] or trunc[agent]:
                    dones[slot] = True
                    infos[slot] = end_info(
                        info[agent], obs[agent], bool(trunc[agent] and not term[agent])
                    )
                    infos[slot]["episode"] = {
                        "r": float(self._return[slot]),
                        "l": int(self._length[slot]),
                        "t": round(time.perf_counter() - self._started, 6),
                    }
                    self._live[slot] = False
                    self._set_obs(slot, self._placeholder)
                else:
                    self._set_obs(slot, obs[agent])
            if not env.agents:
                self._reset_env(m, None)
        return _copy(self._obs), rewards, dones, infos

    def action_masks(self) -> np.ndarray:
        """(M*K, 5) bool: each live agent's mask (moves onto flyable cells, hover); a
        placeholder slot allows only ``HOVER``. sb3-contrib's ``MaskablePPO`` reads it."""
        masks = np.zeros((self.num_envs, NUM_ACTIONS), dtype=np.bool_)
        masks[:, int(Action.HOVER)] = True
        K = self.agents_per_env
        for m, env in enumerate(self.envs):
            for agent, mask in env.action_masks().items():
                masks[m * K + self._row[agent]] = mask.astype(np.bool_)
        return masks

    def close(self) -> None:
        """Close every environment."""
        for env in self.envs:
            env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The attribute of the environment of each (selected) slot."""
        return [getattr(self._env_of(i), attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the environments of the (selected) slots."""
        for m in sorted({i // self.agents_per_env for i in self._get_indices(indices)}):
            setattr(self.envs[m], attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list:
        """``action_masks``: one (5,) mask per slot (as MaskablePPO asks); any other method is
        called once per environment of the selected slots, its result given to each slot."""
        selected = list(self._get_indices(indices))
        if method_name == "action_masks":
            return list(self.action_masks()[selected])
        K = self.agents_per_env
        results = {
            m: getattr(self.envs[m], method_name)(*args, **kw)
            for m in sorted({i // K for i in selected})
        }
        return [results[i // K] for i in selected]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """No Gymnasium wrappers sit between SB3 and the parallel environments."""
        return [False] * len(list(self._get_indices(indices)))

    def _env_of(self, slot: int) -> TaskParallelEnv:
        return self.envs[slot // self.agents_per_env]

    def _reset_env(self, m: int, seed: int | None) -> None:
        env, base = self.envs[m], m * self.agents_per_env
        obs, _ = env.reset(seed=seed)
        slots = slice(base, base + self.agents_per_env)
        self._live[slots], self._return[slots], self._length[slots] = False, 0.0, 0
        for agent, agent_obs in obs.items():
            slot = base + self._row[agent]
            self._live[slot] = True
            self._set_obs(slot, agent_obs)

    def _set_obs(self, slot: int, obs: Any) -> None:
        if isinstance(self._obs, dict):
            for key, buffer in self._obs.items():
                buffer[slot] = obs[key]
        else:
            self._obs[slot] = obs


def parallel_vec_env(
    task: str, num_envs: int = 1, seed: int | None = None, **kwargs: Any
) -> Sb3ParallelVecEnv:
    """``num_envs`` parallel environments of ``task`` as one SB3 VecEnv of num_envs x K slots.

    Args:
        task: 'navigate', 'exploit' or 'mission'.
        num_envs: M, the parallel environments (missions stepped side by side), >= 1.
        seed: seed of the first reset (environment m gets seed + m).
        **kwargs: the parallel environment's arguments (config, drones, maps, share_cells).
    """
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise ConfigError(f"num_envs must be an integer >= 1; got {num_envs!r}")
    return Sb3ParallelVecEnv([parallel_env(task, **kwargs) for _ in range(num_envs)], seed=seed)


def _check_envs(envs: list[Any]) -> None:
    if not envs:
        raise ConfigError("Sb3ParallelVecEnv needs at least one parallel environment; got none")
    for env in envs:
        if not isinstance(env, TaskParallelEnv):
            raise ConfigError(
                "Sb3ParallelVecEnv takes aoisearch parallel environments (NavigateParallelEnv, "
                f"ExploitParallelEnv, MissionParallelEnv or parallel_env(...)); got "
                f"{type(env).__name__}"
            )
    if len({id(env) for env in envs}) != len(envs):
        raise ConfigError("Sb3ParallelVecEnv got the same environment object twice; build one each")
    first = envs[0]
    space = first.observation_space(first.possible_agents[0])
    for m, env in enumerate(envs):
        if env.possible_agents != first.possible_agents:
            raise ConfigError(
                f"every environment must have the same agents; environment 0 has "
                f"{len(first.possible_agents)}, environment {m} {len(env.possible_agents)}"
            )
        if any(env.observation_space(a) != space for a in env.possible_agents):
            raise ConfigError(
                f"every agent must have the same observation space (parameter sharing); "
                f"environment {m} differs from drone_0 of environment 0"
            )


def _placeholder(space: spaces.Space[Any]) -> Any:
    if isinstance(space, spaces.Dict):
        return {key: _placeholder(sub) for key, sub in space.spaces.items()}
    if isinstance(space, spaces.Box):
        return np.clip(np.zeros(space.shape, dtype=space.dtype), space.low, space.high)
    raise ConfigError(f"Sb3ParallelVecEnv takes Box or Dict-of-Box observations; got {space}")


def _empty_batch(space: spaces.Space[Any], n: int) -> Any:
    if isinstance(space, spaces.Dict):
        return {key: _empty_batch(sub, n) for key, sub in space.spaces.items()}
    assert isinstance(space, spaces.Box)  # _placeholder refused the others first
    return np.zeros((n, *space.shape), dtype=space.dtype)


def _copy(obs: Any) -> Any:
    if isinstance(obs, dict):
        return {key: value.copy() for key, value in obs.items()}
    return obs.copy()
