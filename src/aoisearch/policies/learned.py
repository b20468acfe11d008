"""Act-time wrappers of the trained sub-policies for a batched :class:`~aoisearch.sim.World`.

:class:`LearnedSubPolicy` is a ``navigate_fn`` / ``exploit_fn`` of the region controller
(``(world, mask) -> (B,) actions``): it observes the world as the training environment did,
keeps one recurrent state per mission, zeroes it when a mission starts a new leg, and runs the
network on the masked missions only, as one compiled call
(:class:`~aoisearch.agents.inference.FusedActor`: torch's per-call overhead would cost more than
the arithmetic).

A mission starts a new leg when it did not act through this policy on the previous world step,
or its target region or seed changed since; :meth:`LearnedSubPolicy.reset` forces it.

:func:`load_default_navigator` / :func:`load_default_exploiter` load the shipped weights
(``weights/navigate.*`` and ``weights/exploit.*``; the folder can be moved with the
``AOISEARCH_WEIGHTS`` environment variable).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np
import torch

from aoisearch.agents.algorithms.a2c import ActorCritic
from aoisearch.agents.checkpoint import Checkpoint, load_checkpoint
from aoisearch.agents.inference import FusedActor
from aoisearch.agents.networks import NetworkConfig, TwoStreamNet
from aoisearch.envs.config import AblationConfig
from aoisearch.envs.observations import observe_fresh
from aoisearch.errors import CheckpointError
from aoisearch.policies.moves import mission_random_ints_at
from aoisearch.sim import NUM_ACTIONS, World
from aoisearch.types import BoolArray, FloatArray, IntArray

WEIGHTS_ENV = "AOISEARCH_WEIGHTS"
_SAMPLE_STREAM = 0x7A11
_RESOLUTION = 1 << 24
_NO_ABLATION = AblationConfig()  # made once (one built per call costs 0.7 us more)


NetworkBuilder = Callable[[dict[str, Any], NetworkConfig], torch.nn.Module]


def _q_network(meta: dict[str, Any], network: NetworkConfig) -> torch.nn.Module:
    return TwoStreamNet(network, NUM_ACTIONS)


def _actor_critic(meta: dict[str, Any], network: NetworkConfig) -> torch.nn.Module:
    return ActorCritic(network, NUM_ACTIONS, bool(meta.get("shared_trunk", True)))


#: A checkpoint's ``algorithm`` -> (its acting network built from the checkpoint's JSON, whether it
#: acts only by argmax). A value-based learner acts greedily; a policy-gradient one samples unless
#: the checkpoint's ``act_mode`` or the caller says greedy. Every network returns
#: ``(head, ..., hidden)`` with the action scores first.
ACTING_NETWORKS: dict[str, tuple[NetworkBuilder, bool]] = {
    "ddqn": (_q_network, True),
    "a2c": (_actor_critic, False),
}


def weights_dir() -> Path:
    """The folder of the shipped weights (``$AOISEARCH_WEIGHTS`` or the repository's weights/)."""
    env = os.environ.get(WEIGHTS_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / "weights"


def leg_memory(num_missions: int) -> tuple[IntArray, IntArray, IntArray]:
    """(last step, last target region, last seed) of every mission, before it has acted."""
    return (
        np.full(num_missions, -2, dtype=np.int64),
        np.full(num_missions, -1, dtype=np.int64),
        np.zeros(num_missions, dtype=np.int64),
    )


def leg_starts(
    world: World, idx: IntArray, memory: tuple[IntArray, IntArray, IntArray]
) -> BoolArray:
    """(len(idx),) whether each mission in ``idx`` starts a new leg now (see the module doc)."""
    out = np.empty(len(idx), dtype=np.bool_)
    _leg_starts(
        np.ascontiguousarray(idx, dtype=np.int64), world.steps, world.target_region, world.seeds,
        *memory, out,
    )  # fmt: skip
    return out


def remember_legs(world: World, idx: IntArray, memory: tuple[IntArray, IntArray, IntArray]) -> None:
    """Record that the missions ``idx`` acted on this step (for :func:`leg_starts`)."""
    _remember_legs(
        np.ascontiguousarray(idx, dtype=np.int64), world.steps, world.target_region, world.seeds,
        *memory,
    )  # fmt: skip


def begin_step(
    world: World, idx: IntArray, memory: tuple[IntArray, IntArray, IntArray]
) -> BoolArray:
    """:func:`leg_starts` then :func:`remember_legs` for the missions ``idx`` in one pass (a
    policy that acts on them now)."""
    out = np.empty(len(idx), dtype=np.bool_)
    _begin_step(
        np.ascontiguousarray(idx, dtype=np.int64), world.steps, world.target_region, world.seeds,
        *memory, out,
    )  # fmt: skip
    return out


@nb.njit(cache=True, nogil=True)
def _begin_step(
    idx, steps, target, seeds, last_step, last_target, last_seed, out
):  # pragma: no cover - jitted
    """:func:`_leg_starts` then :func:`_remember_legs` (``idx`` holds each mission once)."""
    _leg_starts(idx, steps, target, seeds, last_step, last_target, last_seed, out)
    _remember_legs(idx, steps, target, seeds, last_step, last_target, last_seed)


@nb.njit(cache=True, nogil=True)
def _leg_starts(
    idx, steps, target, seeds, last_step, last_target, last_seed, out
):  # pragma: no cover - jitted
    """out[r]: mission idx[r] did not act on the previous step, or its target or seed changed."""
    for r in range(idx.shape[0]):
        b = idx[r]
        out[r] = (
            last_step[b] != steps[b] - 1 or last_target[b] != target[b] or last_seed[b] != seeds[b]
        )


@nb.njit(cache=True, nogil=True)
def _remember_legs(
    idx, steps, target, seeds, last_step, last_target, last_seed
):  # pragma: no cover - jitted
    for r in range(idx.shape[0]):
        b = idx[r]
        last_step[b] = steps[b]
        last_target[b] = target[b]
        last_seed[b] = seeds[b]


class LearnedSubPolicy:
    """A trained pi_n or pi_r acting on the masked missions of a world.

    Args:
        checkpoint: a loaded checkpoint (``task`` 'navigate' or 'exploit').
        greedy: act by argmax (True) or sample from the policy (False); None takes the
            checkpoint's recommended ``act_mode`` (navigation is always greedy).
        name: shown in errors and tables.
    """

    def __init__(
        self, checkpoint: Checkpoint, *, greedy: bool | None = None, name: str | None = None
    ) -> None:
        meta = checkpoint.meta
        self.task = str(meta["task"])
        self.name = name or f"learned_{self.task}"
        self.network_config = NetworkConfig.from_dict(meta["network"])
        self.ablation = AblationConfig(**meta.get("env", {}).get("ablation", {}))
        if int(meta["num_actions"]) != NUM_ACTIONS:
            raise CheckpointError(f"checkpoint has {meta['num_actions']} actions; need 5")
        if self.task not in ("navigate", "exploit"):
            raise CheckpointError(f"checkpoint task {self.task!r} is not navigate or exploit")
        algorithm = str(meta.get("algorithm"))
        if algorithm not in ACTING_NETWORKS:
            raise CheckpointError(
                f"checkpoint algorithm {algorithm!r} has no acting network; "
                f"known: {', '.join(sorted(ACTING_NETWORKS))} (add a row to ACTING_NETWORKS)"
            )
        build, greedy_only = ACTING_NETWORKS[algorithm]
        self.model: torch.nn.Module = build(meta, self.network_config)
        if greedy_only:
            self.greedy = True
        else:
            self.greedy = greedy if greedy is not None else meta.get("act_mode") == "greedy"
        try:
            self.model.load_state_dict(checkpoint.weights)
        except RuntimeError as exc:
            raise CheckpointError(f"weights do not fit the checkpoint's network: {exc}") from exc
        self.model.eval()
        self.actor = FusedActor(self.model)
        self._world_id: int | None = None

    @classmethod
    def load(
        cls, path: str | Path, *, task: str | None = None, greedy: bool | None = None
    ) -> LearnedSubPolicy:
        """Load from a checkpoint path (``X.safetensors`` / ``X.json`` / stem)."""
        return cls(load_checkpoint(path, task=task, num_actions=NUM_ACTIONS), greedy=greedy)

    # ------------------------------------------------------------------ state
    def _bind(self, world: World) -> None:
        B = world.num_missions
        self._world_id = id(world)
        self._batch = B
        self._h, self._c = self.actor.initial_state(B)  # (B, H) recurrent state per mission
        self._legs = leg_memory(B)
        self._last_step = self._legs[0]  # (B,) the step each mission last acted on
        world_cfg = world.config
        if world_cfg.visit_encoding == "binary" and not self.ablation.binary_visits:
            warnings.warn(
                f"{self.name} was trained with graded visit counts but the world uses binary ones",
                stacklevel=3,
            )
        layout = world_cfg.state_layout(with_offset=self.task == "navigate")
        if layout.size != self.network_config.state_size:
            raise CheckpointError(
                f"{self.name} expects {self.network_config.state_size} state entries; this "
                f"world's camera gives {layout.size} ({self.task} layout)"
            )

    def reset(self, missions: IntArray | BoolArray | None = None) -> None:
        """Forget the recurrent state of some (default all) missions: they start a new leg."""
        if self._world_id is None:
            return
        idx = np.arange(self._batch) if missions is None else np.asarray(missions)
        self._last_step[idx] = -2

    # ------------------------------------------------------------------ acting
    def __call__(self, world: World, mask: BoolArray) -> IntArray:
        """(B,) actions; only the entries under ``mask`` are computed (others hover)."""
        if self._world_id != id(world) or self._batch != world.num_missions:
            self._bind(world)
        idx = np.flatnonzero(mask)
        actions = np.full(self._batch, 4, dtype=np.int64)
        if idx.size == 0:
            return actions
        navigate = self.task == "navigate"
        state, ego, rows = self._observe(world, idx, navigate)
        new = begin_step(world, idx, self._legs)  # the memory is written for the next step now
        logits = self.actor(state, ego, idx, new, (self._h, self._c), rows=rows)
        if world.zoned.any() and world.zoned[world.map_index[idx]].any():
            # never a move into a no-fly zone (maps without zones: every action, as trained)
            logits = np.where(world.action_mask(zoned_only=True, missions=idx), logits, -np.inf)
        actions[idx] = logits.argmax(-1) if self.greedy else self._sample(logits, world, idx)
        return actions

    def _observe(
        self, world: World, idx: IntArray, navigate: bool
    ) -> tuple[FloatArray, FloatArray, IntArray | None]:
        """(state, ego, rows): the observations of the missions ``idx`` as the task's env sees
        them (:func:`observe_fresh`); ``rows`` says which row is which mission (None: row r).

        Without an ablation the world hands its own buffers (brought up to date in place for the
        missions ``idx`` only, a fleet's rows with every drone's footprint, :meth:`World.observe`,
        with T_L's mark for the navigator and without it for the exploiter; the network reads
        the state's prefix it needs): the same values as observing the listed missions afresh,
        bit for bit.
        """
        if self.ablation != _NO_ABLATION:
            state, ego = observe_fresh(
                world, self.ablation, with_offset=navigate, show_target=navigate, missions=idx
            )
            return state, ego, None
        own = world.observe(show_target=navigate, update_only=idx)
        return own.state, own.ego, idx

    @staticmethod
    def _sample(logits: FloatArray, world: World, idx: IntArray) -> IntArray:
        """Inverse-CDF draws from per-mission streams (seed, step): batch-independent."""
        ints = mission_random_ints_at(world.seeds, world.steps, idx, _SAMPLE_STREAM, _RESOLUTION)
        return sample_logits(logits, ints, _RESOLUTION)


def sample_logits(logits: FloatArray, ints: IntArray, resolution: int) -> IntArray:
    """(n,) actions drawn from softmax(logits) (n, K) by inverse CDF at u = (ints + 0.5) / res.

    The softmax and its running sum are taken in float64, summing in index order (what
    :func:`sample_logits_numpy` computes with NumPy, bit for bit: a test holds them equal).
    """
    z = np.empty(logits.shape, dtype=np.float64)
    _shifted(logits, z)
    np.exp(z, out=z)  # NumPy's exp, as the reference
    out = np.empty(logits.shape[0], dtype=np.int64)
    _inverse_cdf(z, ints, float(resolution), out)
    return out


def sample_logits_numpy(logits: FloatArray, ints: IntArray, resolution: int) -> IntArray:
    """The plain NumPy form of :func:`sample_logits` (the reference it is tested against)."""
    z = logits.astype(np.float64)
    probs = np.exp(z - z.max(axis=-1, keepdims=True))
    probs /= probs.sum(axis=-1, keepdims=True)
    cdf = np.cumsum(probs, axis=-1)
    u = (ints.astype(np.float64) + 0.5) / resolution * cdf[:, -1]
    return np.minimum((u[:, None] > cdf).sum(-1), probs.shape[1] - 1).astype(np.int64)


@nb.njit(cache=True, nogil=True)
def _shifted(logits, out):  # pragma: no cover - jitted
    """out = logits - their row maximum, in float64."""
    for r in range(logits.shape[0]):
        top = np.float64(logits[r, 0])
        for k in range(1, logits.shape[1]):
            top = max(top, np.float64(logits[r, k]))
        for k in range(logits.shape[1]):
            out[r, k] = np.float64(logits[r, k]) - top


@nb.njit(cache=True, nogil=True)
def _inverse_cdf(weights, ints, resolution, out):  # pragma: no cover - jitted
    """out[r]: the first k whose running share of ``weights[r]`` reaches u_r (overwrites them)."""
    K = weights.shape[1]
    for r in range(weights.shape[0]):
        total = weights[r, 0]
        for k in range(1, K):
            total += weights[r, k]
        running = 0.0
        for k in range(K):
            running += weights[r, k] / total
            weights[r, k] = running
        u = (ints[r] + 0.5) / resolution * weights[r, K - 1]
        below = 0
        for k in range(K):
            below += u > weights[r, k]
        out[r] = min(below, K - 1)


def _load_default(task: str, path: str | Path | None, **kwargs: Any) -> LearnedSubPolicy:
    stem = Path(path) if path is not None else weights_dir() / task
    try:
        checkpoint = load_checkpoint(stem, task=task, num_actions=NUM_ACTIONS)
    except CheckpointError as exc:
        raise CheckpointError(
            f"{exc}\nThe shipped weights live in {weights_dir()} (set ${WEIGHTS_ENV} to use "
            f"another folder), or train new ones with `aoisearch train {task} --out DIR`."
        ) from exc
    return LearnedSubPolicy(checkpoint, **kwargs)


def load_default_navigator(path: str | Path | None = None) -> LearnedSubPolicy:
    """pi_n from ``weights/navigate.safetensors`` + ``.json`` (or ``path``)."""
    return _load_default("navigate", path)


def load_default_exploiter(
    path: str | Path | None = None, *, greedy: bool | None = None
) -> LearnedSubPolicy:
    """pi_r from ``weights/exploit.safetensors`` + ``.json`` (or ``path``)."""
    return _load_default("exploit", path, greedy=greedy)
