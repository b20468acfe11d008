"""Random navigation targets for training pi_n (the ``fast`` preset's ``random_target_fraction``).

Navigate-v0 carries a mission's knowledge from one leg to the next and lets the region selector
pick each leg's target. Without the exploitation phase that follows every leg in a real mission,
the selector's choice right after arriving is usually the region just left, one step back across
the border, and the missions fall into one-step legs back and forth. This wrapper replaces the
selector's target of a share of the legs by a region drawn uniformly among the others, so that
training sees legs of every length and direction; the mission itself (map, flown cells,
knowledge) goes on unchanged. The draws come from the wrapper's own generator, seeded at reset.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper

from aoisearch.sim import World


class RandomTargetVectorEnv(VectorWrapper):
    """Re-targets a fraction of the legs of a native ``NavigateVectorEnv`` at random.

    Args:
        env: the navigation vector env (next-step autoreset, ``target_region`` reset option).
        fraction: probability that a new leg gets a random target instead of the selector's.
    """

    def __init__(self, env: VectorEnv, fraction: float) -> None:
        super().__init__(env)
        self.fraction = float(fraction)
        self._pending = np.zeros(env.num_envs, dtype=np.bool_)
        self._rng = np.random.default_rng(0)

    @property
    def world(self) -> World:
        """The wrapped env's batched world."""
        return self.env.world  # type: ignore[attr-defined, no-any-return]

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env; a seed also seeds the target draws."""
        seed = kwargs.get("seed")
        self._rng = np.random.default_rng(None if seed is None else [int(seed), 0x7A59])
        self._pending[:] = False
        obs, info = self.env.reset(**kwargs)
        if kwargs.get("options") is None:
            obs = self._retarget(np.ones(self.num_envs, dtype=np.bool_), obs)
        return obs, info

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step; lanes the env just reset (autoreset) may get a random target."""
        restarted = self._pending.copy()
        obs, reward, terminated, truncated, info = self.env.step(actions)
        self._pending = np.asarray(terminated) | np.asarray(truncated)
        if restarted.any():
            obs = self._retarget(restarted, obs)
        return obs, reward, terminated, truncated, info

    def _retarget(self, lanes: np.ndarray, obs: Any) -> Any:
        world = self.world
        n = world.segmentation.num_regions
        idx = np.flatnonzero(lanes)
        draw = self._rng.random(idx.size) < self.fraction
        offset = self._rng.integers(1, n, size=idx.size)  # never the current region
        picked = idx[draw]
        if picked.size == 0:
            return obs
        regions = (world.current_region[picked] + offset[draw]) % n
        for region in np.unique(regions):
            mask = np.zeros(self.num_envs, dtype=np.bool_)
            mask[picked[regions == region]] = True
            obs, _ = self.env.reset(options={"reset_mask": mask, "target_region": int(region)})
        return obs
