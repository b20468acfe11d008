"""Random Network Distillation (Burda et al. 2018): the curiosity baseline's intrinsic reward.

A fixed, randomly initialised *target* network maps an observation to a feature vector; a
*predictor* network is trained to reproduce it on the observations the agent collects. The
prediction error is large on observations unlike those trained on, so it serves as a novelty
bonus. As in the paper:

- the network input is normalised per feature by a running mean / standard deviation and
  clipped to ``[-obs_clip, obs_clip]``;
- the squared error is divided by a running standard deviation of the *discounted intrinsic
  return* (a per-environment forward filter ``R <- gamma_int * R + r``, never reset at episode
  ends), so the bonus keeps a stable scale while novelty fades;
- the predictor is trained once per rollout, for a few epochs, on (a proportion of) the
  observations of that rollout.

The Stable-Baselines3 glue is two small objects: :class:`RndRewardWrapper`, a ``VecEnvWrapper``
that replaces the reward of every step by ``intrinsic_coef * r_int + extrinsic_coef * r_ext``
(one batched forward pass per vector step), and :class:`RndCallback`, whose
``_on_rollout_end`` trains the predictor on the rollout just collected (after PPO has computed
its advantages with the rewards of the predictor that produced them, before PPO's update).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from torch import nn

from aoisearch.config import check_int, check_range
from aoisearch.errors import ConfigError
from aoisearch.types import Float64Array, FloatArray


@dataclass(frozen=True, kw_only=True)
class RndConfig:
    """Options of the RND bonus (defaults close to Burda et al.'s, scaled to small inputs)."""

    input_keys: tuple[str, ...] = ("state", "ego", "global")
    """Observation entries fed to the networks, flattened and concatenated: Mission-v0's whole
    observation except the clock (``budget``), which would make every step novel."""
    feature_dim: int = 64
    """Width of the target's output (the features the predictor must reproduce)."""
    hidden_size: int = 128
    """Width of the hidden layers of both networks."""
    learning_rate: float = 1e-4
    """Adam learning rate of the predictor."""
    epochs: int = 4
    """Passes over each rollout's observations when training the predictor."""
    minibatch_size: int = 256
    """Observations per predictor gradient step."""
    update_proportion: float = 1.0
    """Fraction of each minibatch that trains the predictor (Burda et al. use 0.25 with 128
    environments; with few environments every sample counts)."""
    intrinsic_gamma: float = 0.99
    """Discount of the intrinsic return whose running deviation normalises the bonus."""
    obs_clip: float = 5.0
    """Normalised inputs are clipped to [-obs_clip, obs_clip]."""
    intrinsic_coef: float = 1.0
    """Weight of the normalised intrinsic reward in the reward PPO sees."""
    extrinsic_coef: float = 0.0
    """Weight of the environment's (AoI coverage) reward; 0 is the paper's pure curiosity."""

    def __post_init__(self) -> None:
        owner = "RndConfig"
        if not self.input_keys or not all(isinstance(k, str) for k in self.input_keys):
            raise ConfigError(
                f"{owner}.input_keys must name observation entries; got {self.input_keys!r}"
            )
        check_int(owner, "feature_dim", self.feature_dim, 1, 65_536)
        check_int(owner, "hidden_size", self.hidden_size, 1, 65_536)
        check_range(owner, "learning_rate", self.learning_rate, 0.0, 1.0, low_open=True)
        check_int(owner, "epochs", self.epochs, 1, 1000)
        check_int(owner, "minibatch_size", self.minibatch_size, 1)
        check_range(owner, "update_proportion", self.update_proportion, 0.0, 1.0, low_open=True)
        check_range(owner, "intrinsic_gamma", self.intrinsic_gamma, 0.0, 1.0, high_open=True)
        check_range(owner, "obs_clip", self.obs_clip, 0.0, None, low_open=True)
        check_range(owner, "intrinsic_coef", self.intrinsic_coef, 0.0, None)
        check_range(owner, "extrinsic_coef", self.extrinsic_coef, 0.0, None)


def _mlp(sizes: list[int], generator: torch.Generator) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
        linear = nn.Linear(n_in, n_out)
        last = i == len(sizes) - 2
        nn.init.orthogonal_(linear.weight, gain=1.0 if last else np.sqrt(2), generator=generator)
        nn.init.zeros_(linear.bias)
        layers.append(linear)
        if not last:
            layers.append(nn.LeakyReLU())
    return nn.Sequential(*layers)


def flatten_inputs(obs: dict[str, np.ndarray], keys: tuple[str, ...]) -> FloatArray:
    """(n, D) float32: the entries ``keys`` of a batched observation, flattened and joined."""
    n = next(iter(obs.values())).shape[0]
    return np.concatenate(
        [np.asarray(obs[k], dtype=np.float32).reshape(n, -1) for k in keys], axis=1
    )


class RandomNetworkDistillation:
    """The RND target, predictor, normalisers and predictor optimiser.

    Args:
        input_dim: D, the length of a flattened network input.
        num_envs: environments whose intrinsic returns are filtered separately.
        config: the bonus's options.
        seed: seed of both networks' initialisation and of the predictor's minibatches.
    """

    def __init__(self, input_dim: int, num_envs: int, config: RndConfig, seed: int = 0) -> None:
        self.config = config
        gen = torch.Generator().manual_seed(int(seed))
        c = config
        self.target = _mlp([input_dim, c.hidden_size, c.hidden_size, c.feature_dim], gen)
        self.target.requires_grad_(False)
        self.predictor = _mlp(
            [input_dim, c.hidden_size, c.hidden_size, c.hidden_size, c.feature_dim], gen
        )
        self.optimizer = torch.optim.Adam(self.predictor.parameters(), lr=c.learning_rate)
        self.obs_rms = RunningMeanStd(shape=(input_dim,))
        self.return_rms = RunningMeanStd(shape=())
        self.returns = np.zeros(num_envs, dtype=np.float64)  # (n_envs,) filtered returns
        self._rng = np.random.default_rng(seed)

    def update_obs_stats(self, x: FloatArray) -> None:
        """Fold a batch (n, D) of raw inputs into the running input statistics."""
        self.obs_rms.update(x.astype(np.float64))

    def _normalise(self, x: FloatArray) -> torch.Tensor:
        mean = self.obs_rms.mean.astype(np.float32)
        std = np.sqrt(self.obs_rms.var + 1e-8).astype(np.float32)
        clip = self.config.obs_clip
        return torch.from_numpy(np.clip((x - mean) / std, -clip, clip).astype(np.float32))

    def prediction_error(self, x: FloatArray) -> Float64Array:
        """(n,) mean squared error of the predictor on raw inputs ``x`` (n, D): the raw bonus."""
        with torch.no_grad():
            z = self._normalise(x)
            err = (self.predictor(z) - self.target(z)).pow(2).mean(dim=1)
        return err.numpy().astype(np.float64)

    def intrinsic_reward(self, x: FloatArray) -> Float64Array:
        """(n_envs,) normalised bonus of one vector step's next observations (updates the filter).

        Args:
            x: (n_envs, D) raw inputs, row i from environment i.
        """
        err = self.prediction_error(x)
        self.returns = self.returns * self.config.intrinsic_gamma + err
        self.return_rms.update(self.returns)
        return err / np.sqrt(self.return_rms.var + 1e-8)

    def train_predictor(self, x: FloatArray) -> float:
        """Train the predictor on raw inputs ``x`` (N, D); return the mean training loss."""
        c = self.config
        z_all = self._normalise(x)
        with torch.no_grad():
            target_all = self.target(z_all)
        losses = []
        for _ in range(c.epochs):
            order = torch.from_numpy(self._rng.permutation(len(x)))
            for lo in range(0, len(x), c.minibatch_size):
                idx = order[lo : lo + c.minibatch_size]
                err = (self.predictor(z_all[idx]) - target_all[idx]).pow(2).mean(dim=1)
                if c.update_proportion < 1.0:
                    keep = torch.from_numpy(self._rng.random(len(idx)) < c.update_proportion)
                    loss = (err * keep).sum() / keep.sum().clamp(min=1)
                else:
                    loss = err.mean()
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                losses.append(float(loss.detach()))
        return float(np.mean(losses)) if losses else 0.0


class RndRewardWrapper(VecEnvWrapper):
    """Replaces each step's reward by ``intrinsic_coef * r_int + extrinsic_coef * r_ext``.

    The bonus is that of the observation the step led to (for an environment whose episode just
    ended, its ``terminal_observation``). Each step's raw inputs are kept until
    :meth:`train_predictor` (called by :class:`RndCallback` at the end of every rollout). Every
    info dict gains ``intrinsic_reward`` (normalised) and ``extrinsic_reward``.

    Args:
        venv: a Stable-Baselines3 vector environment with a ``Dict`` observation space.
        config: the bonus's options.
        seed: seed of the RND networks.
    """

    def __init__(self, venv: VecEnv, config: RndConfig, seed: int = 0) -> None:
        super().__init__(venv)
        spaces: dict[str, Any] = dict(getattr(venv.observation_space, "spaces", None) or {})
        missing = [k for k in config.input_keys if k not in spaces]
        if missing:
            raise ConfigError(
                f"RndConfig.input_keys names {missing}, which the environment does not observe; "
                f"choose among {sorted(spaces) if spaces else '(no Dict observation)'}"
            )
        dim = int(sum(int(np.prod(spaces[k].shape)) for k in config.input_keys))
        self.config = config
        self.rnd = RandomNetworkDistillation(dim, venv.num_envs, config, seed)
        self._buffer: list[FloatArray] = []
        self._last: dict[str, float] = {}

    def reset(self) -> Any:
        """Reset the wrapped environments (the bonus's statistics are kept)."""
        return self.venv.reset()

    def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step, then swap in the bonus."""
        obs, ext, dones, infos = self.venv.step_wait()
        assert isinstance(obs, dict)  # checked at construction: a Dict observation space
        reached = {k: np.array(obs[k], copy=True) for k in self.config.input_keys}
        for i in np.flatnonzero(dones):
            terminal = infos[i].get("terminal_observation")
            if terminal is not None:
                for k in self.config.input_keys:
                    reached[k][i] = terminal[k]
        x = flatten_inputs(reached, self.config.input_keys)
        self.rnd.update_obs_stats(x)
        r_int = self.rnd.intrinsic_reward(x)
        self._buffer.append(x)
        c = self.config
        reward = c.intrinsic_coef * r_int + c.extrinsic_coef * np.asarray(ext, np.float64)
        for j, info in enumerate(infos):
            info["intrinsic_reward"] = float(r_int[j])
            info["extrinsic_reward"] = float(ext[j])
        return obs, reward.astype(np.float32), dones, infos

    def train_predictor(self) -> dict[str, float]:
        """Train on the inputs kept since the last call; return diagnostics to log."""
        if not self._buffer:
            return {}
        x = np.concatenate(self._buffer, axis=0)
        self._buffer.clear()
        raw = float(self.rnd.prediction_error(x).mean())
        loss = self.rnd.train_predictor(x)
        return {
            "prediction_error": raw,
            "predictor_loss": loss,
            "intrinsic_return_std": float(np.sqrt(self.rnd.return_rms.var)),
        }


class RndCallback(BaseCallback):
    """Trains the RND predictor at the end of every PPO rollout and logs its diagnostics.

    Args:
        wrapper: the reward wrapper whose predictor to train.
    """

    def __init__(self, wrapper: RndRewardWrapper) -> None:
        super().__init__()
        self.wrapper = wrapper

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        for key, value in self.wrapper.train_predictor().items():
            self.logger.record(f"rnd/{key}", value)
