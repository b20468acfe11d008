"""The curiosity baseline (paper §V, Burda et al. 2018): a PPO agent trained on RND novelty alone.

At act time this is the trained actor of ``aoisearch train curiosity`` (see
:mod:`aoisearch.training.curiosity`), run batched over the world's missions. Its input is
exactly the ``aoisearch/Mission-v1`` observation, built by :class:`MissionObserver` with the
environment's own functions (:func:`aoisearch.envs.observations.observe_fresh` for ``state`` and
``ego``; the coarse ``global`` view kept up to date by the environment's kernels) rather than a
second copy of them.

Actions are *sampled* from the actor's distribution (``deterministic=False``, the policy PPO
trained), with a counter-based draw per mission and step (so a mission flies the same path alone
or in any batch, up to float rounding of the network); ``deterministic=True`` takes the argmax.

Weights are plain tensors (``.safetensors``) plus a JSON of the network and the configuration they
were trained with; the network is rebuilt from the JSON in plain PyTorch (no Stable-Baselines3
needed to act, no pickle ever read).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np
import torch
from torch import nn

from aoisearch.agents.checkpoint import load_checkpoint
from aoisearch.config import check_int
from aoisearch.envs import kernels as env_kernels
from aoisearch.envs.config import AblationConfig
from aoisearch.envs.observations import observe_fresh
from aoisearch.errors import CheckpointError
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.learned import weights_dir
from aoisearch.policies.moves import mission_random_ints
from aoisearch.sim import NUM_ACTIONS, World
from aoisearch.sim.constants import ACTION_DELTAS
from aoisearch.sim.world import PARALLEL_MIN_MISSIONS
from aoisearch.types import IntArray

TASK = "mission"
ALGORITHM = "ppo-rnd"
WEIGHTS_STEM = "curiosity"
_STREAM = 0xC0_1105
_UNIT = 1 << 24


def default_weights() -> Path:
    """The shipped weights: ``curiosity.*`` in :func:`~aoisearch.policies.learned.weights_dir`."""
    return weights_dir() / WEIGHTS_STEM


@contextmanager
def _single_threaded(num_missions: int) -> Iterator[None]:
    """Run Numba kernels and PyTorch on one thread for small batches (as the world does)."""
    if num_missions >= PARALLEL_MIN_MISSIONS:
        yield
        return
    numba_threads, torch_threads = numba.get_num_threads(), torch.get_num_threads()
    numba.set_num_threads(1)
    torch.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(numba_threads)
        torch.set_num_threads(torch_threads)


class MissionObserver:
    """The ``Mission-v1`` observation of every mission of a world, built incrementally.

    ``state`` and ``ego`` come from :func:`~aoisearch.envs.observations.observe_fresh` as in the
    environment; ``global`` is rebuilt with :func:`aoisearch.envs.kernels.full_view` for new
    missions and kept up to date as the environment keeps it: :meth:`before_step` records, for
    the actions about to be taken, the line of cells each move brings into view
    (:func:`~aoisearch.envs.kernels.snapshot_edges`), and the next :meth:`observe` adds what the
    step imaged and flew (:func:`~aoisearch.envs.kernels.update_view`). A mission that moved
    other than announced, or whose step counter jumped (several steps, a reset), is rebuilt.

    Args:
        block: side of one block of the global view (``MissionEnvConfig.global_block``).
    """

    def __init__(self, block: int = 10) -> None:
        self.block = block

    def reset(self, world: World) -> None:
        """Rebuild the global view of every mission."""
        B, s = world.num_missions, world.config.camera_half_size
        self.inv_cells = env_kernels.block_inverse_cells(world.height, world.width, self.block)
        rows, cols = self.inv_cells.shape
        self.view = np.zeros((B, env_kernels.NUM_VIEW_CHANNELS, rows, cols), np.float32)
        self._edges = np.zeros((B, 2 * s + 1), dtype=np.bool_)  # (B, 2s+1) snapshot line
        self._moves = np.full((B, 2), 0, dtype=np.int64)  # (B, 2) announced (d_row, d_col)
        self._pos = world.pos.copy()  # (B, 2) cells when last synchronised
        self._steps = world.steps.copy()  # (B,) step counters when last synchronised
        env_kernels.full_view(
            np.arange(B, dtype=np.int64), self.block, world.seen, world.visits, world.known,
            self.inv_cells, self.view,
        )  # fmt: skip

    def before_step(self, world: World, actions: IntArray) -> None:
        """Record what the moves ``actions`` (B,) would bring into view, before the world steps."""
        self._pos = world.pos.copy()
        self._steps = world.steps.copy()
        self._moves = ACTION_DELTAS[actions]
        env_kernels.snapshot_edges(
            world.config.camera_half_size, self._pos, actions.astype(np.int64), world.seen,
            self._edges,
        )  # fmt: skip

    def observe(self, world: World) -> dict[str, np.ndarray]:
        """state (B, F + 4), ego (B, E, E), global (B, 3, rows, cols), budget (B, 1)."""
        moved = world.pos - self._pos
        as_announced = np.all(moved == self._moves, axis=1) | np.all(moved == 0, axis=1)
        stepped = (world.steps == self._steps + 1) & as_announced
        stale = ~stepped & (world.steps != self._steps)
        if stepped.any():
            r, c = world.pos[:, 0], world.pos[:, 1]
            prev_visits = world.visits[np.arange(world.num_missions), r, c].astype(np.int64) - 1
            env_kernels.update_view(
                world.config.camera_half_size, self.block, self._pos, world.pos, stepped,
                prev_visits, world.known, self._edges, self.inv_cells, self.view,
            )  # fmt: skip
        if stale.any():
            env_kernels.full_view(
                np.flatnonzero(stale), self.block, world.seen, world.visits, world.known,
                self.inv_cells, self.view,
            )  # fmt: skip
        self._pos, self._steps = world.pos.copy(), world.steps.copy()
        self._moves[:] = 0
        state, ego = observe_fresh(world, AblationConfig(), with_offset=False, show_target=False)
        budget = 1.0 - world.steps.astype(np.float32) / np.float32(world.config.budget_steps)
        return {"state": state, "ego": ego, "global": self.view.copy(), "budget": budget[:, None]}


class CuriosityActor(nn.Module):
    """The actor of the trained PPO policy, rebuilt from its JSON description.

    The layout is Stable-Baselines3's ``MultiInputActorCriticPolicy`` with its default
    ``CombinedExtractor`` (each observation entry flattened, concatenated in ``obs_keys``
    order), ``mlp_extractor.policy_net`` (Linear + activation per width of ``pi``) and
    ``action_net``, so the trained state dict loads by name.

    Args:
        network: ``{"obs_keys", "obs_shapes", "pi", "activation"}`` from the checkpoint JSON.
    """

    def __init__(self, network: dict[str, Any]) -> None:
        super().__init__()
        self.obs_keys = tuple(network["obs_keys"])
        self.obs_shapes = {k: tuple(network["obs_shapes"][k]) for k in self.obs_keys}
        activation = {"tanh": nn.Tanh, "relu": nn.ReLU}[network["activation"]]
        width = sum(int(np.prod(s)) for s in self.obs_shapes.values())
        layers: list[nn.Module] = []
        for size in network["pi"]:
            layers += [nn.Linear(width, int(size)), activation()]
            width = int(size)
        self.policy_net = nn.Sequential(*layers)
        self.action_net = nn.Linear(width, NUM_ACTIONS)

    def load_policy_weights(self, weights: dict[str, torch.Tensor]) -> None:
        """Load the actor's tensors out of the whole policy's state dict."""
        prefixes = {"mlp_extractor.policy_net.": self.policy_net, "action_net.": self.action_net}
        for prefix, module in prefixes.items():
            part = {k[len(prefix) :]: v for k, v in weights.items() if k.startswith(prefix)}
            try:
                module.load_state_dict(part, strict=True)
            except RuntimeError as exc:
                raise CheckpointError(f"curiosity weights do not fit the network: {exc}") from exc

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """(n, 5) action logits."""
        n = obs[self.obs_keys[0]].shape[0]
        x = torch.cat([obs[k].reshape(n, -1).float() for k in self.obs_keys], dim=1)
        return self.action_net(self.policy_net(x))


def load_actor(stem: str | Path) -> tuple[CuriosityActor, dict[str, Any]]:
    """The actor and the checkpoint JSON of curiosity weights ``stem`` (no pickle)."""
    ckpt = load_checkpoint(stem, task=TASK, num_actions=NUM_ACTIONS)
    if ckpt.meta.get("algorithm") != ALGORITHM:
        raise CheckpointError(
            f"checkpoint {str(stem)!r} was trained by {ckpt.meta.get('algorithm')!r}, not "
            f"{ALGORITHM!r}; train one with `aoisearch train curiosity`"
        )
    actor = CuriosityActor(ckpt.meta["network"])
    actor.load_policy_weights(ckpt.weights)
    actor.eval()
    return actor, ckpt.meta


@dataclass(frozen=True, kw_only=True)
class CuriosityConfig:
    """Options of the curiosity policy."""

    weights: str | None = None
    """Checkpoint stem of ``aoisearch train curiosity``; None: the shipped weights."""
    deterministic: bool = False
    """Take the most likely action instead of sampling the trained distribution."""
    seed: int = 0
    """Mixed with each mission's seed; changes the sampled actions, not the start cells."""

    def __post_init__(self) -> None:
        check_int("CuriosityConfig", "seed", self.seed, 0)


class CuriosityPolicy:
    """The trained curiosity actor, batched over a world's missions."""

    name = "curiosity"
    uses_ground_truth = False

    def __init__(self, config: CuriosityConfig | None = None) -> None:
        self.config = config if config is not None else CuriosityConfig()
        stem = self.config.weights if self.config.weights is not None else default_weights()
        self.actor, self.meta = load_actor(stem)
        self.observer = MissionObserver(int(self.meta["global_block"]))

    def reset(self, world: World) -> None:
        """Check that the world matches the training setup and rebuild the observations."""
        want = tuple(self.meta["map_shape"]), int(self.meta["camera_half_size"])
        got = (world.height, world.width), world.config.camera_half_size
        if got != want:
            raise CheckpointError(
                f"the curiosity weights were trained on {want[0][0]} x {want[0][1]} maps with "
                f"camera_half_size {want[1]}; this world has {got[0][0]} x {got[0][1]} maps and "
                f"camera_half_size {got[1]}: train weights for it with `aoisearch train curiosity`"
            )
        with _single_threaded(world.num_missions):
            self.observer.reset(world)

    def act(self, world: World) -> IntArray:
        """(B,) actions sampled from (or the argmax of) the actor's distribution."""
        with _single_threaded(world.num_missions), torch.inference_mode():
            obs = self.observer.observe(world)
            logits = self.actor({k: torch.from_numpy(v) for k, v in obs.items()}).numpy()
        # never a move into a no-fly zone (maps without zones: every action, as trained)
        logits = np.where(world.action_mask(zoned_only=True), logits, -np.inf)
        if self.config.deterministic:
            actions = logits.argmax(axis=1).astype(np.int64)
        else:
            z = np.exp(logits.astype(np.float64) - logits.max(axis=1, keepdims=True))
            cdf = np.cumsum(z, axis=1) / z.sum(axis=1, keepdims=True)
            seeds = world.seeds + self.config.seed
            u = (mission_random_ints(seeds, world.steps, _STREAM, _UNIT) + 0.5) / _UNIT
            actions = (u[:, None] > cdf[:, :-1]).sum(axis=1).astype(np.int64)
        self.observer.before_step(world, actions)
        return actions


def make_curiosity(**options: object) -> Policy:
    """The curiosity (RND) baseline; options: :class:`CuriosityConfig` fields."""
    return CuriosityPolicy(from_options(CuriosityConfig, options))
