"""Training pi_n: recurrent double DQN on the native ``NavigateVectorEnv``."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import Tensor

from aoisearch.agents.algorithms.ddqn import DDQNConfig, DDQNLearner
from aoisearch.agents.buffers import SequenceReplay
from aoisearch.agents.checkpoint import Checkpoint, load_rng_tensors, rng_tensors
from aoisearch.envs.config import NavigateEnvConfig
from aoisearch.envs.navigate import NavigateVectorEnv
from aoisearch.errors import ConfigError
from aoisearch.sim.world import MapLike
from aoisearch.training.collectors import VectorCollector
from aoisearch.training.evaluate import run_episodes
from aoisearch.training.wrappers.random_targets import RandomTargetVectorEnv
from aoisearch.types import IntArray


class NavigateTrainer:
    """Collects from many navigation missions at once and learns from sequence replay.

    Args:
        config: the DDQN hyper-parameters.
        env_config: the Navigate-v0 configuration used for training and evaluation.
        maps: training maps.
        eval_maps: held-out maps for the periodic evaluation.
        seed: seeds the network initialisation, exploration and replay sampling.
        eval_episodes: navigation episodes per evaluation.
    """

    task = "navigate"
    algorithm = "ddqn"

    def __init__(
        self,
        config: DDQNConfig,
        env_config: NavigateEnvConfig,
        maps: Sequence[MapLike],
        eval_maps: Sequence[MapLike],
        seed: int,
        eval_episodes: int = 64,
    ) -> None:
        if config.network.state_size != env_config.world.state_size:
            raise ConfigError(
                f"DDQNConfig.network.state_size = {config.network.state_size} but Navigate-v0 "
                f"gives {env_config.world.state_size} state entries"
            )
        self.config = config
        self.env_config = env_config
        torch.manual_seed(seed)
        self.learner = DDQNLearner(config)
        self.rng = np.random.default_rng(seed)
        self.collector = VectorCollector(
            self._env(config.num_envs, maps, config.random_target_fraction)
        )
        self.eval_env = self._env(min(eval_episodes, 64), eval_maps, 0.0)
        self.eval_episodes = eval_episodes
        net = config.network
        self.replay = SequenceReplay(
            config.num_envs, config.buffer_size, net.state_size, net.map_side
        )
        self.env_steps = 0
        self.vector_steps = 0
        self.hidden = self.learner.online.initial_state(config.num_envs)

    def _env(self, num_envs: int, maps: Sequence[MapLike], random_targets: float) -> Any:
        shaping = self.config.shaping
        env: Any = NavigateVectorEnv(num_envs, self.env_config, maps=list(maps), shaping=shaping)
        if random_targets > 0:
            env = RandomTargetVectorEnv(env, random_targets)
        return env

    @property
    def num_envs(self) -> int:
        """Missions stepped per vector step."""
        return self.config.num_envs

    @property
    def num_updates(self) -> int:
        """Gradient updates made so far."""
        return self.learner.num_updates

    @property
    def first_update_step(self) -> int:
        """Environment steps before the first update (``learning_starts``)."""
        return self.config.learning_starts

    def begin_round(self, seed: int) -> None:
        """Start every mission afresh (rounds make a checkpoint an exact restart point)."""
        self.collector.reset(seed)
        self.hidden = self.learner.online.initial_state(self.num_envs)

    def step(self) -> dict[str, float]:
        """One vector step of collection, then the updates that fall due; diagnostics."""
        c = self.config
        state, ego, first = self.collector.tensors()
        eps = self.learner.epsilon(self.env_steps)
        actions, self.hidden = self.learner.act(state, ego, self.hidden, first, eps, self.rng)
        tr = self.collector.step(actions)
        self.replay.push(
            tr.state, tr.ego, tr.first, tr.episode, tr.action,
            tr.reward.astype(np.float32), tr.terminal, tr.truncated, tr.valid,
        )  # fmt: skip
        self.env_steps += self.num_envs
        self.vector_steps += 1
        out: dict[str, float] = {"epsilon": eps}
        if (
            self.env_steps >= c.learning_starts
            and self.vector_steps % c.train_every == 0
            and self.replay.can_sample(c.seq_len)
        ):
            for _ in range(c.updates_per_train):
                batch = self.replay.sample(c.batch_size, c.seq_len, c.burn_in, self.rng)
                out.update(self.learner.update(batch))
        return out

    def greedy_fn(self) -> Any:
        """An act function for :func:`run_episodes` using the greedy online network."""
        net = self.learner.online

        def act(state: Tensor, ego: Tensor, first: Tensor, hidden: Any) -> tuple[IntArray, Any]:
            if hidden is None:
                hidden = net.initial_state(state.shape[0])
            with torch.inference_mode():
                q, hidden = net(state[:, None], ego[:, None], hidden, first[:, None])
            return q[:, 0].argmax(-1).numpy().astype(np.int64), hidden

        return act

    def evaluate(self) -> dict[str, float]:
        """Greedy episodes on the held-out maps (fixed seed, so every evaluation is comparable)."""
        return run_episodes(self.eval_env, self.greedy_fn(), self.eval_episodes, seed=12345)

    # ------------------------------------------------------------------ checkpoints
    def weights(self) -> dict[str, Tensor]:
        """The online network's weights (what pi_n acts with)."""
        return dict(self.learner.online.state_dict())

    def meta(self) -> dict[str, Any]:
        """Checkpoint description (config, shapes, env config)."""
        net = self.config.network
        return {
            "task": self.task,
            "algorithm": self.algorithm,
            "network": net.to_dict(),
            "head": "q",
            "state_size": net.state_size,
            "map_side": net.map_side,
            "num_actions": self.learner.num_actions,
            "config": self.config.to_dict(),
            "env": dataclasses.asdict(self.env_config),
        }

    def train_state(self) -> dict[str, Tensor]:
        """Everything besides the weights that an exact resume needs."""
        out = self.learner.train_state()
        out.update({f"replay.{k}": v for k, v in self.replay.state_dict().items()})
        out.update(rng_tensors(self.rng, "rng"))
        out["env_steps"] = torch.tensor(self.env_steps, dtype=torch.int64)
        out["vector_steps"] = torch.tensor(self.vector_steps, dtype=torch.int64)
        return out

    def load(self, checkpoint: Checkpoint) -> None:
        """Restore a checkpoint written by :meth:`train_state` (at a round boundary)."""
        state = checkpoint.state
        if state is None:
            raise ConfigError("resuming needs a checkpoint with training state")
        self.learner.load_train_state(checkpoint.weights, state)
        prefix = "replay."
        self.replay.load_state_dict(
            {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}
        )
        load_rng_tensors(self.rng, state, "rng")
        self.env_steps = int(state["env_steps"])
        self.vector_steps = int(state["vector_steps"])
