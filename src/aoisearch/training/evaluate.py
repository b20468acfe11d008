"""Evaluation of a sub-policy on a vector env: unbiased per-lane episode statistics.

:func:`run_episodes` runs an act function on a native vector env (next-step autoreset) until
every lane has finished ``ceil(episodes / num_envs)`` episodes and averages exactly those, so
short episodes are not over-represented. With ``carry_knowledge=False`` every episode is a new
mission drawn from the env's seeded generator, independent of the policy: two policies evaluated
with the same seed then face the very same episodes (a paired comparison).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.vector import VectorEnv
from torch import Tensor

from aoisearch.training.collectors import VectorCollector
from aoisearch.types import IntArray

ActFn = Callable[[Tensor, Tensor, Tensor, Any], tuple[IntArray, Any]]
"""(state (B, F), ego (B, E, E), first (B,), carried state) -> (actions (B,), carried state)."""


def run_episodes(
    env: VectorEnv,
    act: ActFn,
    episodes: int,
    seed: int,
    *,
    max_steps: int = 100_000,
    per_episode: bool = False,
) -> dict[str, Any]:
    """Mean return, length, success rate and AoI gain of the first episodes of every lane.

    Args:
        env: a native vector env.
        act: the policy (see :data:`ActFn`); its carried state starts as None.
        episodes: at least this many episodes are averaged (rounded up to a multiple of B).
        seed: the env's reset seed.
        max_steps: safety bound on vector steps.
        per_episode: also return the per-episode arrays (lane-major, episode order).

    Returns:
        ``episode_return``, ``episode_length``, ``success_rate`` (terminated episodes),
        ``episode_aoi_gain`` (AoI coverage gained during the episode), ``episodes``; with
        ``per_episode`` the arrays under ``per_episode``.
    """
    lanes = VectorCollector(env)
    lanes.reset(seed)
    B = lanes.num_envs
    per_lane = math.ceil(episodes / B)
    records: list[list[tuple[float, int, bool, float, float]]] = [[] for _ in range(B)]
    aoi_total = np.asarray(env.world.aoi_total, dtype=np.float64)  # type: ignore[attr-defined]
    carried: Any = None
    for _ in range(max_steps):
        if all(len(r) >= per_lane for r in records):
            break
        state, ego, first = lanes.tensors()
        actions, carried = act(state, ego, first, carried)
        map_index = np.asarray(env.world.map_index).copy()  # type: ignore[attr-defined]
        before = len(lanes.stats.returns)
        tr = lanes.step(actions)
        ended = tr.valid & (tr.terminal | tr.truncated)
        new = lanes.stats
        for k, i in enumerate(np.flatnonzero(ended)):
            j = before + k
            if len(records[i]) < per_lane:
                gain = new.aoi_gain[j]
                records[i].append(
                    (new.returns[j], new.lengths[j], new.terminated[j], gain,
                     gain * aoi_total[map_index[i]])
                )  # fmt: skip
    lanes.stats.drain()
    flat = [rec for lane in records for rec in lane[:per_lane]]
    if not flat:
        return {"episodes": 0.0}
    arr = np.array(flat, dtype=np.float64)
    out: dict[str, Any] = {
        "episode_return": float(arr[:, 0].mean()),
        "episode_length": float(arr[:, 1].mean()),
        "success_rate": float(arr[:, 2].mean()),
        "episode_aoi_gain": float(arr[:, 3].mean()),
        "episode_aoi_mass": float(arr[:, 4].mean()),
        "episodes": float(len(flat)),
    }
    if per_episode:
        out["per_episode"] = {
            "return": arr[:, 0],
            "length": arr[:, 1],
            "terminated": arr[:, 2].astype(bool),
            "aoi_gain": arr[:, 3],
            "aoi_mass": arr[:, 4],
        }
    return out
