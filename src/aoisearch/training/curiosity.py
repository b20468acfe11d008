"""Training of the curiosity baseline: Stable-Baselines3 PPO on ``Mission-v0`` with the RND bonus.

Why Stable-Baselines3: its PPO is well kept and tested, takes ``Dict`` observations
(``MultiInputPolicy``), and needs nothing changed inside it for RND: the bonus is a reward
transformation of whole vector steps
(:class:`~aoisearch.agents.algorithms.rnd.RndRewardWrapper`, one batched forward pass per step)
and the predictor's training is synchronised with PPO's rollouts by a callback
(:class:`~aoisearch.agents.algorithms.rnd.RndCallback`), SB3's documented extension points; no
subclass of PPO depends on its private internals.

Simplifications against Burda et al., stated so that results are read correctly: one value head
(the intrinsic return is cut at episode ends like the extrinsic one; with 18,000-step missions
that matters little), an MLP rather than a CNN on the 25 x 25 egocentric map, and observation
statistics updated online every step instead of from a random-agent warm-up.

The missions run in :class:`~aoisearch.envs.MissionVectorEnv` (one batched world), adapted to
SB3's ``VecEnv`` API by :class:`aoisearch.envs.sb3.Sb3VecEnv`. The result is written as
``OUT/curiosity.safetensors`` (the policy's state dict) + ``OUT/curiosity.json`` (network,
configuration, metrics) and ``OUT/progress.csv`` (SB3's scalars); never a pickle.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.logger import configure

from aoisearch.agents.algorithms.rnd import RndCallback, RndConfig, RndRewardWrapper
from aoisearch.agents.checkpoint import save_checkpoint
from aoisearch.config import check_int, check_range
from aoisearch.envs import MissionEnvConfig, MissionVectorEnv
from aoisearch.envs.sb3 import Sb3VecEnv
from aoisearch.policies.curiosity import ALGORITHM, TASK, WEIGHTS_STEM
from aoisearch.sim import NUM_ACTIONS, WorldConfig


@dataclass(frozen=True, kw_only=True)
class PpoConfig:
    """The PPO hyper-parameters (SB3's names)."""

    num_envs: int = 16
    """Missions collected in parallel (one batched world)."""
    n_steps: int = 128
    """Steps per mission per rollout."""
    batch_size: int = 512
    """Minibatch size of PPO's update."""
    n_epochs: int = 4
    """Passes over each rollout."""
    learning_rate: float = 2.5e-4
    """Adam learning rate."""
    gamma: float = 0.99
    """Discount of the (intrinsic) reward."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    clip_range: float = 0.1
    """PPO clipping."""
    ent_coef: float = 0.001
    """Entropy bonus."""
    net_arch: tuple[int, ...] = (64, 64)
    """Hidden widths of the actor and of the critic (separate MLPs, tanh)."""

    def __post_init__(self) -> None:
        owner = "PpoConfig"
        check_int(owner, "num_envs", self.num_envs, 1, 4096)
        check_int(owner, "n_steps", self.n_steps, 2)
        check_int(owner, "batch_size", self.batch_size, 2)
        check_int(owner, "n_epochs", self.n_epochs, 1)
        check_range(owner, "learning_rate", self.learning_rate, 0.0, 1.0, low_open=True)
        check_range(owner, "gamma", self.gamma, 0.0, 1.0)
        check_range(owner, "gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_range(owner, "clip_range", self.clip_range, 0.0, 1.0, low_open=True)
        check_range(owner, "ent_coef", self.ent_coef, 0.0, None)
        for width in self.net_arch:
            check_int(owner, "net_arch", width, 1, 65_536)


@dataclass(frozen=True, kw_only=True)
class CuriosityTrainConfig:
    """Everything ``aoisearch train curiosity`` needs."""

    steps: int = 600_000
    """Environment steps, summed over the missions."""
    seed: int = 0
    """Seed of the networks and the missions."""
    maps: str = "paper"
    """Training maps: a scenario preset or a folder of .npz maps."""
    num_maps: int = 35
    """Maps to generate from a preset (the paper trains on 35)."""
    maps_seed: int = 1000
    """Seed of the generated training maps (the 20 test maps of 'paper' use seed 0)."""
    budget_steps: int = 18_000
    """Budget of every training mission (the paper's T)."""
    ppo: PpoConfig = field(default_factory=PpoConfig)
    """PPO's hyper-parameters."""
    rnd: RndConfig = field(default_factory=RndConfig)
    """The RND bonus (``extrinsic_coef`` > 0 mixes in the AoI-coverage reward)."""
    threads: int = 1
    """Threads of PyTorch and of the Numba kernels (small batches run fastest on one)."""

    def __post_init__(self) -> None:
        owner = "CuriosityTrainConfig"
        check_int(owner, "steps", self.steps, 1)
        check_int(owner, "seed", self.seed, 0, 2**31 - 1)
        check_int(owner, "num_maps", self.num_maps, 1)
        check_int(owner, "maps_seed", self.maps_seed, 0)
        check_int(owner, "budget_steps", self.budget_steps, 1)
        check_int(owner, "threads", self.threads, 1, 1024)


def export_policy(model: PPO) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """(state dict, network description) of a trained PPO policy, for safetensors + JSON."""
    spaces = model.observation_space.spaces  # type: ignore[attr-defined]
    arch: dict[str, list[int]] = model.policy.net_arch  # type: ignore[assignment]
    network: dict[str, Any] = {
        "obs_keys": list(spaces),
        "obs_shapes": {k: list(v.shape) for k, v in spaces.items()},
        "pi": list(arch["pi"]),
        "vf": list(arch["vf"]),
        "activation": "tanh",
    }
    return dict(model.policy.state_dict()), network


def train_curiosity(config: CuriosityTrainConfig, out: str | Path) -> Path:
    """Train the curiosity agent and write its weights; return the checkpoint stem.

    Args:
        config: what to train.
        out: output folder (created).
    """
    from aoisearch.scenario import load_maps

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.threads)
    numba.set_num_threads(min(config.threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    if Path(config.maps).is_dir():
        maps = list(load_maps(config.maps))[: config.num_maps]
    else:
        maps = list(load_maps(config.maps, count=config.num_maps, seed=config.maps_seed))
    env_config = MissionEnvConfig(
        world=WorldConfig(budget_steps=config.budget_steps, record_history=False)
    )
    p = config.ppo
    mission_env = MissionVectorEnv(p.num_envs, env_config, maps=maps)
    venv = Sb3VecEnv(mission_env, config.seed)
    wrapper = RndRewardWrapper(venv, config.rnd, seed=config.seed)
    model = PPO(
        "MultiInputPolicy", wrapper, n_steps=p.n_steps, batch_size=p.batch_size,
        n_epochs=p.n_epochs, learning_rate=p.learning_rate, gamma=p.gamma,
        gae_lambda=p.gae_lambda, clip_range=p.clip_range, ent_coef=p.ent_coef,
        policy_kwargs={"net_arch": {"pi": list(p.net_arch), "vf": list(p.net_arch)}},
        seed=config.seed, device="cpu", verbose=0,
    )  # fmt: skip
    logger = configure(str(out), ["csv"])
    model.set_logger(logger)
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=config.steps, callback=RndCallback(wrapper))
    finally:
        logger.close()  # SB3 leaves progress.csv open otherwise (a ResourceWarning later)
    wall_s = time.perf_counter() - t0
    world = mission_env.world
    weights, network = export_policy(model)
    meta = {
        "task": TASK,
        "algorithm": ALGORITHM,
        "step": int(model.num_timesteps),
        "network": network,
        "state_size": int(network["obs_shapes"]["state"][0]),
        "map_side": int(world.config.ego_side),
        "num_actions": NUM_ACTIONS,
        "map_shape": [world.height, world.width],
        "camera_half_size": world.config.camera_half_size,
        "global_block": env_config.global_block,
        "config": dataclasses.asdict(config),
        "metrics": {
            "wall_s": round(wall_s, 1),
            "mean_aoi_coverage_of_running_missions": float(world.aoi_coverage.mean()),
            "mean_flown_coverage_of_running_missions": float(world.flown_coverage.mean()),
        },
    }
    stem = out / WEIGHTS_STEM
    save_checkpoint(stem, weights, meta)
    return stem
