"""Every method and environment on a 60 x 400 strip (a survey strip is not a square)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from aoisearch.envs.registration import ENV_IDS
from aoisearch.errors import CheckpointError
from aoisearch.policies import make_policy, policy_names
from aoisearch.scenario.types import AoiMap
from aoisearch.sim import World, WorldConfig

HEIGHT, WIDTH = 60, 400
SLOW = {name for name in policy_names() if name.startswith("adaptive")}


def strip_map(seed: int = 0) -> AoiMap:
    rng = np.random.default_rng(seed)
    truth = np.zeros((HEIGHT, WIDTH), dtype=np.float32)
    for r, c in zip(rng.integers(0, HEIGHT - 8, 12), rng.integers(0, WIDTH - 8, 12), strict=True):
        truth[r : r + 8, c : c + 8] = 1.0
    return AoiMap(truth=truth, detector=truth.copy())


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in policy_names()],
)
def test_every_method_flies_a_60_by_400_map(name: str) -> None:
    world = World([strip_map()], 2, WorldConfig(budget_steps=150))
    world.reset([0, 1])
    policy = make_policy(name)
    if name == "curiosity":  # its network sees the whole map: weights are per map size
        with pytest.raises(CheckpointError, match="trained on 180 x 180 maps"):
            policy.reset(world)
        return
    policy.reset(world)
    s = world.config.camera_half_size
    while not world.done.all():
        world.step(policy.act(world))
        assert (world.pos[:, 0] >= s).all() and (world.pos[:, 0] <= HEIGHT - 1 - s).all()
        assert (world.pos[:, 1] >= s).all() and (world.pos[:, 1] <= WIDTH - 1 - s).all()
    if name != "hover":
        assert (world.flown_coverage * HEIGHT * WIDTH > 10).all()  # it went somewhere


def test_lawnmower_and_frontier_image_the_whole_strip() -> None:
    for name in ("lawnmower", "frontier"):
        world = World([strip_map()], 1, WorldConfig(budget_steps=8000))
        world.reset([0])
        policy = make_policy(name)
        policy.reset(world)
        while not world.done.all():
            world.step(policy.act(world))
        assert world.imaged_area[0] == 1.0, name


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_environment_takes_a_strip(env_id: str) -> None:
    env = gym.make(env_id, maps=[strip_map(1), strip_map(2)])
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
