"""The single and the native vector environment over any :class:`~aoisearch.envs.task.Task`.

:class:`TaskEnv` is a view of a task over a world of one mission; :class:`TaskVectorEnv` is the
task over a world of ``num_envs`` missions, with Gymnasium's next-step autoreset: the step after
a sub-environment ends, it is reset (its action ignored, reward 0, not terminated or truncated).
Sub-environment ``i`` of ``reset(seed=s)`` is seeded with ``s + i``, as
:class:`gymnasium.vector.SyncVectorEnv` seeds its copies, so the two give the same rollouts.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from aoisearch.envs.render import render_frame
from aoisearch.envs.task import Task
from aoisearch.errors import ConfigError
from aoisearch.sim import NUM_ACTIONS

_ONE = np.zeros(1, dtype=np.int64)
_NONE = np.zeros(0, dtype=np.int64)
RENDER_MODES = ("rgb_array",)


class TaskEnv(gym.Env[dict[str, Any], Any]):
    """A Gymnasium environment that is a view of a task over a world of one mission.

    Args:
        task: the task, built over a world with ``num_missions = 1``.
        render_mode: None or 'rgb_array' (the map, the imaged area, the flown cells, the drone).
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 10}  # noqa: RUF012

    def __init__(self, task: Task, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        self.task = task
        self.render_mode = render_mode
        self.observation_space = task.observation_space
        self.action_space = spaces.Discrete(NUM_ACTIONS)
        self._actions = np.zeros(1, dtype=np.int64)
        # the task's step, observation and info of its one mission in one compiled call
        self._single = getattr(task, "step_single", None)

    @property
    def world(self) -> Any:
        """The world of one mission this environment is a view of."""
        return self.task.world

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Begin an episode; a seeded reset always starts a new mission."""
        super().reset(seed=seed)
        seeded = np.array([seed is not None])
        self.task.reset_missions(_ONE, [self.np_random], seeded, options)
        obs = self.task.observe()
        return self._first(obs), self._first(self.task.info())

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply one action (an int in [0, 5), see :class:`aoisearch.sim.Action`)."""
        # a plain int is checked here: Discrete.contains costs as much as the world's step
        fast = type(action) is int and 0 <= action < NUM_ACTIONS
        if not fast and not self.action_space.contains(action):
            raise ConfigError(f"action must be an int in [0, {NUM_ACTIONS}); got {action!r}")
        if self._single is not None:
            single = self._single(int(action))
            if single is not None:
                return single  # type: ignore[no-any-return]
        self._actions[0] = int(action)
        reward, terminated, truncated = self.task.step(self._actions, _NONE)
        obs = self._first(self.task.observe())
        info = self._first(self.task.info())
        return obs, float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def action_masks(self) -> np.ndarray:
        """(5,) bool: the actions that move onto a flyable cell (hover always); also in
        ``info["action_mask"]``. sb3-contrib's MaskablePPO calls this method."""
        return self.task.world.action_mask()[0]

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An (H*k, W*k, 3) uint8 image of the mission, or None without a render mode."""
        if self.render_mode is None:
            return None
        return render_frame(self.task.world, 0)

    @staticmethod
    def _first(batch: dict[str, np.ndarray]) -> dict[str, Any]:
        return {key: value[0] for key, value in batch.items()}


class TaskVectorEnv(VectorEnv):
    """A native Gymnasium vector environment that is the batched task itself.

    Args:
        task: the task over a world of ``num_envs`` missions.
        copy: True: reset and step return fresh observation arrays (as
            :class:`gymnasium.vector.SyncVectorEnv`'s ``copy``); False: where nothing changes
            them, the world's and the task's own buffers -- read-only, overwritten by the next
            step, so copy what you keep (a rollout buffer that copies each observation before
            the next step needs no more; SB3's copies it after, so
            :class:`~aoisearch.envs.sb3.Sb3VecEnv` refuses ``copy=False``).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 (Gymnasium declares it an attribute)
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(self, task: Task, *, copy: bool = True) -> None:
        self.task = task
        self.copy = bool(copy)
        self.num_envs = task.world.num_missions
        self.single_observation_space = task.observation_space
        self.single_action_space = spaces.Discrete(NUM_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._all = np.arange(self.num_envs, dtype=np.int64)
        # the task's step, observation and info of every mission in one compiled call
        self._batch = getattr(task, "step_batch", None)

    @property
    def world(self) -> Any:
        """The batched world."""
        return self.task.world

    def action_masks(self) -> np.ndarray:
        """(num_envs, 5) bool: the actions that move onto a flyable cell (hover always)."""
        return self.task.world.action_mask()

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every sub-environment, or those in ``options['reset_mask']``."""
        n = self.num_envs
        if seed is None or isinstance(seed, int | np.integer):
            if seed is not None:
                super().reset(seed=int(seed))
            seeds = [None if seed is None else int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ConfigError(f"reset got {len(seeds)} seeds for {n} sub-environments")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            missions = self._all
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ConfigError(
                    f"options['reset_mask'] must be a bool array of shape ({n},) with a True "
                    f"value; got {mask!r}"
                )
            missions = np.flatnonzero(mask)
        for i in missions:
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
        seeded = np.array([seeds[i] is not None for i in missions], dtype=np.bool_)
        rngs = [self._rngs[i] for i in missions]
        self.task.reset_missions(missions, rngs, seeded, options)  # type: ignore[arg-type]
        obs = self.task.observe(copy=self.copy)
        self._autoreset[missions] = False
        present = np.zeros(n, dtype=np.bool_)
        present[missions] = True
        return obs, self._with_masks(self.task.info(), present)

    def step(
        self, actions: Any
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-environment; those that ended on the previous step are reset instead."""
        actions = np.asarray(actions)
        restart = np.flatnonzero(self._autoreset)
        if restart.size:
            rngs = [self._rngs[i] for i in restart]
            seeded = np.zeros(restart.size, dtype=np.bool_)
            self.task.reset_missions(restart, rngs, seeded, None)  # type: ignore[arg-type]
        fused = None
        if self._batch is not None:
            fused = self._batch(actions, restart, self.copy)
        if fused is None:
            reward, terminated, truncated = self.task.step(actions, restart)
            obs, info = self.task.observe(copy=self.copy), self.task.info()
        else:
            obs, reward, terminated, truncated, info = fused
        self._autoreset = terminated | truncated
        info = self._with_masks(info, np.ones(self.num_envs, dtype=np.bool_))
        return obs, reward, terminated, truncated, info

    @staticmethod
    def _with_masks(info: dict[str, np.ndarray], present: np.ndarray) -> dict[str, Any]:
        # Every key is present for the same sub-environments: one mask array serves them all.
        out: dict[str, Any] = {}
        for key, value in info.items():
            out[key] = value
            out[f"_{key}"] = present
        return out
