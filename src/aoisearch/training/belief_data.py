"""Training states for the belief: partially explored maps, made by flying existing methods.

Each method flies every (map, seed) mission of one batched :class:`~aoisearch.sim.World` at once
(so a whole data set is a few world runs); every mission is photographed at
``snapshots`` times drawn log-uniformly in [``min_step``, ``max_steps``] (random budgets), so the
belief is trained on the states the planners will ask it about. A sample is what the drone knows
(imaged mask, detector values) and, as the label only, the ground truth.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aoisearch.policies import make_policy
from aoisearch.sim import World, WorldConfig

QUANT = 255.0
"""Detector values and labels are stored as uint8 (value * 255, rounded)."""
FAMILIES = ("generated", "mining")
"""Map families of the samples (``BeliefSamples.family`` indexes this)."""


@dataclass
class BeliefSamples:
    """Partially explored maps: (N, H, W) knowledge and labels, and where each came from."""

    seen: np.ndarray  # (N, H, W) bool imaged cells
    known: np.ndarray  # (N, H, W) uint8 detector values * 255 (0 where not imaged)
    truth: np.ndarray  # (N, H, W) uint8 ground truth * 255 (the label)
    step: np.ndarray  # (N,) int64 mission step of the snapshot
    method: np.ndarray  # (N,) int64 index into the methods flown
    family: np.ndarray  # (N,) int64 index into FAMILIES

    def __len__(self) -> int:
        return int(self.seen.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields as a dict (for ``np.savez``)."""
        fields = ("seen", "known", "truth", "step", "method", "family")
        return {k: getattr(self, k) for k in fields}

    def subset(self, idx: np.ndarray) -> BeliefSamples:
        """The listed samples."""
        return BeliefSamples(**{k: v[idx] for k, v in self.arrays().items()})

    @classmethod
    def concat(cls, parts: Sequence[BeliefSamples]) -> BeliefSamples:
        """One set from several."""
        return cls(**{k: np.concatenate([p.arrays()[k] for p in parts]) for k in parts[0].arrays()})


def snapshot_times(
    num_missions: int, snapshots: int, min_step: int, max_steps: int, seed: int
) -> np.ndarray:
    """(B, snapshots) sorted distinct-ish steps, log-uniform in [min_step, max_steps]."""
    rng = np.random.default_rng(seed)
    low, high = np.log(min_step), np.log(max_steps)
    times = np.exp(rng.uniform(low, high, size=(num_missions, snapshots)))
    return np.sort(np.round(times).astype(np.int64), axis=1)


def collect(
    maps: Sequence[Any],
    methods: Sequence[str],
    *,
    num_seeds: int,
    snapshots: int,
    max_steps: int,
    min_step: int = 20,
    seed: int = 0,
    world_config: WorldConfig | None = None,
    family: int = 0,
) -> BeliefSamples:
    """Fly every method over maps x seeds and photograph each mission ``snapshots`` times.

    Args:
        maps: the maps (objects with ``truth`` and ``detector``).
        methods: registered methods that do not read the truth.
        num_seeds: missions per map and method.
        snapshots: snapshots per mission.
        max_steps: the longest budget; each mission flies until its last snapshot.
        min_step: the earliest snapshot.
        seed: base of the mission seeds and snapshot times.
        world_config: the world (its budget is replaced by ``max_steps``).
        family: the maps' family (index into FAMILIES), recorded with every sample.
    """
    base = world_config if world_config is not None else WorldConfig()
    config = WorldConfig(**{**base.__dict__, "budget_steps": max_steps, "record_history": False})
    num = len(maps) * num_seeds
    map_index = np.repeat(np.arange(len(maps)), num_seeds)
    parts = []
    for m, method in enumerate(methods):
        policy = make_policy(method)
        if policy.uses_ground_truth:
            raise ValueError(f"belief data must come from truth-blind methods; {method} is not")
        world = World(maps, num, config)
        seeds = np.asarray([seed * 1_000_003 + m * 10_007 + i for i in range(num)])
        world.reset(seeds, map_index)
        policy.reset(world)
        times = snapshot_times(num, snapshots, min_step, max_steps, seed * 31 + m)
        last = times[:, -1]
        seen, known, truth, step = [], [], [], []
        while True:
            hit = np.flatnonzero((times == world.steps[:, None]).any(axis=1))
            for b in hit:
                seen.append(world.seen[b].copy())
                known.append(np.round(world.known[b] * QUANT).astype(np.uint8))
                truth.append(np.round(world.truth[world.map_index[b]] * QUANT).astype(np.uint8))
                step.append(int(world.steps[b]))
            if (world.steps >= last).all() or world.done.all():
                break
            world.step(policy.act(world))
        parts.append(
            BeliefSamples(
                seen=np.stack(seen),
                known=np.stack(known),
                truth=np.stack(truth),
                step=np.asarray(step, dtype=np.int64),
                method=np.full(len(step), m, dtype=np.int64),
                family=np.full(len(step), family, dtype=np.int64),
            )
        )
    return BeliefSamples.concat(parts)
