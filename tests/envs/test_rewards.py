"""Every reward term on a scripted path over a hand-built map, with the exact expected reward."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.envs.config import AblationConfig, ExploitEnvConfig, MissionEnvConfig
from aoisearch.envs.config import NavigateEnvConfig as NavCfg
from aoisearch.envs.exploit import ExploitEnv
from aoisearch.envs.mission import MissionEnv
from aoisearch.envs.navigate import NavigateEnv
from aoisearch.envs.rewards import ExploitRewardConfig, NavigateRewardConfig
from aoisearch.sim import Action, HandoverConfig, WorldConfig

from .conftest import grid

F, R, B, L, H = Action.FORWARD, Action.RIGHT, Action.BACK, Action.LEFT, Action.HOVER
WORLD = WorldConfig(budget_steps=1000)

# 40 x 40 cells, 3 x 3 regions: rows/cols 0-13, 14-26, 27-39. Start (10, 10) in region 0.
CELLS = {(10, 11): 0.8, (10, 12): 0.3, (10, 13): 0.9}
START = {"start": (10, 10)}


def run(env, actions, options) -> list[float]:
    env.reset(seed=0, options=options)
    rewards = []
    for a in actions:
        _, reward, terminated, truncated, _ = env.step(int(a))
        rewards.append(reward)
    assert terminated or truncated or len(actions) > 0
    return rewards


def test_navigate_reward_terms() -> None:
    """+100 p new AoI cell, -25 hover, -25 V(x) revisit, 0 for p <= epsilon, +100 region."""
    env = NavigateEnv(NavCfg(world=WORLD), maps=[grid(40, CELLS)])
    rewards = run(env, [R, H, L, R, R, R, R], {**START, "target_region": 1})
    expected = [
        100 * np.float32(0.8),  # new cell, AoI
        -25.0,  # hover
        -25.0 * 1 / 2,  # back onto the start cell: visited once before, V = 1/2
        -25.0 * 2 / 3,  # (10, 11) visited twice (the hover counts), V = 2/3
        0.0,  # new cell below the AoI threshold
        100 * np.float32(0.9),
        100.0,  # (10, 14) lies in region 1: reached, episode over
    ]
    assert rewards == pytest.approx(expected, abs=1e-9)


def test_navigate_local_target_bonus() -> None:
    """+700 when T_L comes inside the footprint; T_L sits 12 cells ahead after re-centring."""
    cfg = NavCfg(world=WORLD)
    env = NavigateEnv(cfg, maps=[grid(80)])  # regions: cols 0-26, 27-53, 54-79
    obs, _ = env.reset(seed=0, options={"start": (13, 13), "target_region": 2})
    assert obs["state"][-2:].tolist() == [0.0, 12.0]  # T_L = (13, 25)
    rewards = [env.step(R)[1] for _ in range(10)]
    assert rewards == [0.0] * 9 + [700.0]  # at (13, 23), T_L (13, 25) is 2 cells away
    assert env.unwrapped.world.local_target[0].tolist() == [13, 35]


def test_navigate_blocked_move_and_flat_and_binary_revisits() -> None:
    maps = [grid(40)]
    env = NavigateEnv(NavCfg(world=WORLD), maps=maps)
    assert run(env, [B], {"start": (2, 10), "target_region": 4}) == [-25.0]  # off the area
    flat = NavCfg(world=WORLD, reward=NavigateRewardConfig(revisit_scaling="flat"))
    env = NavigateEnv(flat, maps=maps)
    assert run(env, [R, L, R, L], {**START, "target_region": 8}) == [0.0, -25.0, -25.0, -25.0]
    binary = NavCfg(world=WORLD, ablation=AblationConfig(binary_visits=True))
    env = NavigateEnv(binary, maps=maps)
    assert run(env, [R, L], {**START, "target_region": 8}) == [0.0, -25.0]


def test_reward_source_truth_against_detector() -> None:
    truth = grid(40, {(10, 11): 0.8}).truth
    detector = np.zeros_like(truth)  # the detector misses it
    maps = [type(grid())(truth, detector)]
    seen = NavigateEnv(NavCfg(world=WORLD), maps=maps)
    assert run(seen, [R], {**START, "target_region": 8}) == [0.0]
    true = NavigateEnv(NavCfg(world=WORLD, reward_source="truth"), maps=maps)
    assert run(true, [R], {**START, "target_region": 8}) == [pytest.approx(80.0)]


def test_exploit_reward_terms_and_end_bonus() -> None:
    """+400 p new AoI cell, -10 hover, -10 V(x) revisit; +200 x region fraction at the end."""
    handover = HandoverConfig(exploit_max_steps=4, check_every=100)
    env = ExploitEnv(ExploitEnvConfig(world=WORLD, handover=handover), maps=[grid(40, CELLS)])
    env.reset(seed=0, options=START)
    out = [env.step(a) for a in (R, H, L, R)]
    # imaged in region 0 (rows/cols 0-13): the 5 x 5 at (10, 10) and column 13 from (10, 11)
    bonus = 200.0 * 30 / (14 * 14)
    expected = [400 * np.float32(0.8), -10.0, -10.0 / 2, -10.0 * 2 / 3 + bonus]
    assert [o[1] for o in out] == pytest.approx(expected, abs=1e-9)
    assert [o[3] for o in out] == [False, False, False, True]  # truncated at the step limit
    scaled = ExploitRewardConfig(aoi_scale=10.0, coverage_bonus=0.0, hover_penalty=1.0)
    env = ExploitEnv(
        ExploitEnvConfig(world=WORLD, handover=handover, reward=scaled), maps=[grid(40, CELLS)]
    )
    env.reset(seed=0, options=START)
    assert [env.step(a)[1] for a in (R, H)] == pytest.approx([8.0, -1.0])


def test_mission_reward_is_aoi_coverage_gained() -> None:
    cells = {(10, 13): 1.0, (10, 20): 3.0 / 4}
    env = MissionEnv(MissionEnvConfig(world=WORLD, reward_scale=2.0), maps=[grid(40, cells)])
    env.reset(seed=0, options=START)
    rewards = [env.step(R)[1] for _ in range(9)]
    total = 1.0 + 0.75
    expected = [2 * 1.0 / total] + [0.0] * 6 + [2 * 0.75 / total] + [0.0]
    assert rewards == pytest.approx(expected)
    assert env.step(R)[4]["aoi_coverage"] == pytest.approx(1.0)
