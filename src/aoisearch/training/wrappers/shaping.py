"""Reward shaping of the tuned presets, as a wrapper of the native vector envs.

- pi_r (``A2CConfig.imaged_reward``, ``imaged_cell_reward``): the paper's R_e rewards flying
  *over* new AoI cells; what pi_r is judged by is the AoI it *images*, so ``fast`` adds a reward
  per unit of detector mass (sum of detector values) of the cells a step images for the first
  time, and a small one per newly imaged cell of the exploited region (so that it covers its
  region rather than flying straight out of it).
- pi_n (``DDQNConfig.progress_reward``): a reward per cell of progress towards the local target
  T_L (Manhattan distance to the cells from which T_L is inside the footprint, measured against
  the T_L of before the step). T_L is what the policy observes (its offset is in the state and it
  is marked in m_t), and following it always leads to the region; going away and back nets zero.
  A shaping towards the region itself would fight a T_L the drone has passed by (T_L is only
  re-centred when reached), which the policy cannot see past.

Both are computed from what the drone knows (its position, target region, ``world.seen`` before
the step and ``world.known`` after it), never from the ground truth.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper

from aoisearch.sim import World
from aoisearch.types import BoolArray, Float64Array


class ImagedMass:
    """Call :meth:`before` just before stepping the world and :meth:`after` just after."""

    def before(self, world: World) -> None:
        """Record the seen flags around every drone (a step moves at most one cell)."""
        s = world.config.camera_half_size
        k = s + 1
        offs = np.arange(-k, k + 1)
        rows = world.pos[:, 0, None] + offs[None, :]  # (B, 2k+1)
        cols = world.pos[:, 1, None] + offs[None, :]
        rr = np.clip(rows, 0, world.height - 1)[:, :, None]
        cc = np.clip(cols, 0, world.width - 1)[:, None, :]
        b = np.arange(world.num_missions)[:, None, None]
        inside = ((rows >= 0) & (rows < world.height))[:, :, None] & (
            (cols >= 0) & (cols < world.width)
        )[:, None, :]
        self._seen = world.seen[b, rr, cc] | ~inside  # (B, 2k+1, 2k+1)
        self._pos = world.pos.copy()
        self._k = k

    def after(
        self, world: World, valid: BoolArray
    ) -> tuple[Float64Array, Float64Array, Float64Array]:
        """(B,) detector mass and number of the cells the step imaged for the first time, and
        how many of those lie in the mission's target region.

        All are 0 where ``valid`` is False (held or autoreset lanes).
        """
        s, k = world.config.camera_half_size, self._k
        delta = np.clip(world.pos - self._pos, -1, 1)  # (B, 2); held/reset lanes are masked
        offs = np.arange(-s, s + 1)
        wi = (delta[:, 0, None] + offs[None, :] + k)[:, :, None]  # (B, 2s+1, 1)
        wj = (delta[:, 1, None] + offs[None, :] + k)[:, None, :]
        b = np.arange(world.num_missions)[:, None, None]
        new = ~self._seen[b, wi, wj]
        rr = np.clip(world.pos[:, 0, None] + offs[None, :], 0, world.height - 1)[:, :, None]
        cc = np.clip(world.pos[:, 1, None] + offs[None, :], 0, world.width - 1)[:, None, :]
        values = world.known[b, rr, cc].astype(np.float64)
        mass = (values * new).sum(axis=(1, 2))
        count = new.sum(axis=(1, 2)).astype(np.float64)
        region = world.segmentation.region_id[rr, cc] == world.target_region[:, None, None]
        inside = (new & region).sum(axis=(1, 2)).astype(np.float64)
        return np.where(valid, mass, 0.0), np.where(valid, count, 0.0), np.where(valid, inside, 0)


def target_distance(pos: np.ndarray, target: np.ndarray, s: int) -> Float64Array:
    """(B,) Manhattan distance from ``pos`` to the cells whose footprint holds ``target``."""
    d = np.maximum(np.abs(target - pos) - s, 0)
    return d.sum(axis=1).astype(np.float64)


class ShapedVectorEnv(VectorWrapper):
    """Adds a shaping term to a native vector env's reward (next-step autoreset aware).

    Args:
        env: ``NavigateVectorEnv`` or ``ExploitVectorEnv`` (anything with a ``world``).
        kind: ``'imaged'`` (``weight`` x detector mass of the cells newly imaged plus
            ``cell_weight`` x the number of those inside the exploited region, for pi_r) or
            ``'progress'`` (``weight`` x the decrease of the distance to the T_L of before the
            step, for pi_n; see the module docstring).
        weight: reward per unit of mass, or per cell of progress.
        cell_weight: reward per newly imaged cell of the region (``'imaged'`` only).
    """

    def __init__(
        self,
        env: VectorEnv,
        kind: str,
        weight: float,
        cell_weight: float = 0.0,
    ) -> None:
        super().__init__(env)
        if kind not in ("imaged", "progress"):
            raise ValueError(f"unknown shaping {kind!r}")
        self.kind, self.weight = kind, float(weight)
        self.cell_weight = float(cell_weight)
        self._mass = ImagedMass()
        self._pending = np.zeros(env.num_envs, dtype=np.bool_)

    @property
    def world(self) -> World:
        """The wrapped env's batched world."""
        return self.env.world  # type: ignore[attr-defined, no-any-return]

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env (and the autoreset bookkeeping)."""
        self._pending[:] = False
        return self.env.reset(**kwargs)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step the env and add the shaping term to every real transition's reward."""
        world = self.world
        valid = ~self._pending
        if self.kind == "imaged":
            self._mass.before(world)
        else:
            s = world.config.camera_half_size
            target = world.local_target.copy()
            before = target_distance(world.pos, target, s)
        obs, reward, terminated, truncated, info = self.env.step(actions)
        if self.kind == "imaged":
            mass, _, inside = self._mass.after(world, valid)
            bonus = self.weight * mass + self.cell_weight * inside
        else:
            after = target_distance(world.pos, target, s)
            bonus = self.weight * np.where(valid, before - after, 0.0)
        self._pending = np.asarray(terminated) | np.asarray(truncated)
        return obs, np.asarray(reward) + bonus, terminated, truncated, info
