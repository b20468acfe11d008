"""The per-phase recording pieces of the joint fine-tuning inside full missions.

:class:`~aoisearch.training.finetune.trainer.MissionTrainer` flies both sub-policies through
:class:`PhaseActor` s (a ``navigate_fn`` / ``exploit_fn`` that acts with a learner, restarts its
recurrent state as :class:`~aoisearch.policies.learned.LearnedSubPolicy` does and records what it
saw), stores each mission's navigate legs in its own lane of a :class:`LaneReplays` (so replay
windows hold no other phase's steps) and counts the finished legs of both phases in a
:class:`LegStats` (the ``lanes.stats`` of the Trainer protocol).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch
from torch import Tensor

from aoisearch.agents.buffers import SequenceBatch, SequenceReplay
from aoisearch.envs.config import AblationConfig
from aoisearch.envs.observations import observe_fresh
from aoisearch.policies.learned import leg_memory, leg_starts, remember_legs
from aoisearch.sim import Action, World
from aoisearch.training.collectors import EpisodeStats
from aoisearch.training.finetune.config import TASKS
from aoisearch.types import BoolArray, IntArray

HOVER = int(Action.HOVER)


class LaneReplays:
    """One single-lane :class:`SequenceReplay` per mission: its navigate legs, back to back."""

    def __init__(self, num_lanes: int, capacity: int, state_size: int, map_side: int) -> None:
        per_lane = max(capacity // num_lanes, 1)
        self.lanes = [SequenceReplay(1, per_lane, state_size, map_side) for _ in range(num_lanes)]

    def push(self, lanes: IntArray, rows: dict[str, np.ndarray]) -> None:
        """Append row j of every field to lane ``lanes[j]``'s stream."""
        for j, b in enumerate(lanes):
            self.lanes[int(b)].push(**{k: v[j : j + 1] for k, v in rows.items()})

    def sample(
        self, batch: int, length: int, burn_in: int, rng: np.random.Generator
    ) -> SequenceBatch | None:
        """Windows drawn uniformly over the stored steps of all lanes (None: none fits yet)."""
        sizes = np.array(
            [min(r.num_pushed, r.lane_capacity) if r.can_sample(length) else 0 for r in self.lanes]
        )
        if sizes.sum() == 0:
            return None
        counts = rng.multinomial(batch, sizes / sizes.sum())
        lanes = np.flatnonzero(counts)
        parts = [self.lanes[b].sample(int(counts[b]), length, burn_in, rng) for b in lanes]
        return SequenceBatch(
            **{f.name: torch.cat([getattr(p, f.name) for p in parts]) for f in _BATCH_FIELDS}
        )

    def state_dict(self) -> dict[str, Tensor]:
        return {f"{b}.{k}": v for b, r in enumerate(self.lanes) for k, v in r.state_dict().items()}

    def load_state_dict(self, tensors: dict[str, Tensor]) -> None:
        for b, r in enumerate(self.lanes):
            head = f"{b}."
            r.load_state_dict({k[len(head) :]: v for k, v in tensors.items() if k.startswith(head)})


_BATCH_FIELDS = dataclasses.fields(SequenceBatch)


class PhaseActor:
    """A ``navigate_fn`` / ``exploit_fn`` that acts with a learner and records what it saw.

    It observes and restarts the recurrent state exactly as :class:`LearnedSubPolicy` does.
    """

    def __init__(self, model: Any, ablation: AblationConfig, navigate: bool, act: Any) -> None:
        self.model, self.ablation, self.navigate, self._act = model, ablation, navigate, act

    def begin(self, num_missions: int) -> None:
        with torch.no_grad():
            self.h, self.c = (x.clone() for x in self.model.initial_state(num_missions))
        self.legs = leg_memory(num_missions)
        self.clear()

    def clear(self) -> None:
        """Forget the last step's records (call before every controller step)."""
        B = self.legs[0].shape[0]
        self.acted = np.zeros(B, dtype=np.bool_)  # (B,) acted through this actor
        self.first = np.zeros(B, dtype=np.bool_)  # (B,) its recurrent state restarted
        self.state: np.ndarray | None = None  # (B, F) the observation it acted on
        self.ego: np.ndarray | None = None  # (B, E, E)

    def hidden(self) -> tuple[Tensor, Tensor]:
        """A copy of every mission's recurrent state."""
        return self.h.clone(), self.c.clone()

    def __call__(self, world: World, mask: BoolArray) -> IntArray:
        nav = self.navigate
        state, ego = observe_fresh(world, self.ablation, with_offset=nav, show_target=nav)
        idx = np.flatnonzero(mask)
        new = leg_starts(world, idx, self.legs)
        tidx = torch.from_numpy(idx)
        chosen, (h, c) = self._act(
            torch.from_numpy(state[idx]), torch.from_numpy(ego[idx]),
            (self.h[:, tidx], self.c[:, tidx]), torch.from_numpy(new),
        )  # fmt: skip
        with torch.no_grad():
            self.h[:, tidx], self.c[:, tidx] = h, c
        remember_legs(world, idx, self.legs)
        self.acted[idx], self.first[idx] = True, new
        self.state, self.ego = state, ego
        actions = np.full(world.num_missions, HOVER, dtype=np.int64)
        actions[idx] = chosen
        return actions


class LegStats:
    """Finished navigate and exploit legs (``lanes.stats`` of the Trainer protocol)."""

    def __init__(self) -> None:
        self.legs = {t: EpisodeStats() for t in TASKS}
        self.stats = self

    def add(
        self, task: str, ret: np.ndarray, length: np.ndarray, ok: np.ndarray, gain: Any
    ) -> None:
        s = self.legs[task]
        s.returns += ret.tolist()
        s.lengths += length.tolist()
        s.terminated += ok.tolist()
        s.aoi_gain += np.asarray(gain).tolist()

    def drain(self) -> dict[str, float]:
        return {f"{t}_{k}": v for t, s in self.legs.items() for k, v in s.drain().items()}
