"""The kappa_2 hand-over rule in Exploit-v1 and each ablation switch of the paper."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from aoisearch.envs.config import AblationConfig, ExploitEnvConfig
from aoisearch.envs.exploit import ExploitEnv
from aoisearch.sim import Action, HandoverConfig, WorldConfig

from .conftest import blob_maps, grid, small_configs

R, L, H = Action.RIGHT, Action.LEFT, Action.HOVER
WORLD = WorldConfig(budget_steps=2000)
KAPPA2 = HandoverConfig(check_every=5, exploit_max_steps=12, min_gain=0.005)


def exploit(cells: dict, start: tuple[int, int], actions: list[int]) -> list[tuple]:
    env = ExploitEnv(ExploitEnvConfig(world=WORLD, handover=KAPPA2), maps=[grid(40, cells)])
    env.reset(seed=0, options={"start": start})
    out = []
    for a in actions:
        out.append(env.step(int(a)))
        if out[-1][2] or out[-1][3]:
            break
    return out


def test_kappa2_ends_when_no_gain_and_another_region_is_better() -> None:
    out = exploit({}, (7, 7), [H] * 12)
    assert len(out) == 5 and out[-1][2] and not out[-1][3]  # terminated at the first check
    assert out[-1][4]["gain"] == 0.0
    bonus = 200.0 * 25 / 196  # the start footprint is all that was imaged of region 0
    assert out[-1][1] == pytest.approx(-10.0 + bonus)


def test_kappa2_goes_on_while_aoi_is_being_imaged() -> None:
    strip = {(9, c): 1.0 for c in range(0, 14)}  # one new AoI cell of region 0 per step
    out = exploit(strip, (7, 2), [R] * 12)
    assert len(out) == 12 and not any(o[2] for o in out) and out[-1][3]  # truncated at 12
    assert out[4][4]["gain"] == pytest.approx(5 / 196)  # >= 0.005: keep exploiting


def test_kappa2_goes_on_while_the_current_region_is_the_best() -> None:
    blob = {(r, c): 1.0 for r in range(5, 10) for c in range(5, 10)}  # all seen at the start
    out = exploit(blob, (7, 7), [H] * 12)
    assert len(out) == 12 and not any(o[2] for o in out)  # no gain, but beta keeps it best
    assert out[4][4]["gain"] == 0.0


def make(env_id: str, **ablation: bool) -> gym.Env:
    cfg = small_configs()[env_id]
    cfg = type(cfg)(**{**cfg.__dict__, "ablation": AblationConfig(**ablation)})
    return gym.make(env_id, config=cfg, maps=blob_maps())


def walk(env: gym.Env) -> list[dict]:
    obs, _ = env.reset(seed=3)
    seen = [obs]
    for a in [1, 3, 1, 3, 0, 2, 4, 1]:  # revisits and a hover
        seen.append(env.step(a)[0])
    return seen


def test_no_visits_zeroes_the_neighbours_v(env_id: str) -> None:
    full = np.stack([o["state"][25:29] for o in walk(make(env_id))])
    none = walk(make(env_id, no_visits=True))
    assert np.any(full > 0)
    assert all(np.all(o["state"][25:29] == 0.0) for o in none)
    assert all(
        np.array_equal(o["state"][:25], f["state"][:25])
        for o, f in zip(none, walk(make(env_id)), strict=True)
    )


def test_binary_visits_gives_zero_or_one(env_id: str) -> None:
    graded = np.stack([o["state"][25:29] for o in walk(make(env_id))])
    binary = np.stack([o["state"][25:29] for o in walk(make(env_id, binary_visits=True))])
    assert set(np.unique(binary)) <= {0.0, 1.0}
    assert np.any((graded > 0) & (graded < 1))
    assert np.array_equal(binary, (graded > 0).astype(np.float32))
    assert make(env_id, binary_visits=True).unwrapped.world.config.visit_encoding == "binary"


def test_no_ego_map_zeroes_m(env_id: str) -> None:
    plain, none = walk(make(env_id)), walk(make(env_id, no_ego_map=True))
    assert all(np.any(o["ego"] != 0.0) for o in plain)
    assert all(np.all(o["ego"] == 0.0) for o in none)
    assert all(np.array_equal(o["state"], p["state"]) for o, p in zip(none, plain, strict=True))


def test_binary_visits_over_a_graded_world_equal_a_binary_world() -> None:
    """A binary-V policy flown in the common (graded) world sees what its training world showed."""
    from aoisearch.envs.observations import observe_fresh
    from aoisearch.sim import World

    rng = np.random.default_rng(5)
    actions = rng.integers(0, 5, size=(60, 3))
    states = {}
    for encoding in ("graded", "binary"):
        world = World(blob_maps(), 3, WorldConfig(budget_steps=100, visit_encoding=encoding))
        world.reset([1, 2, 3])
        rows = []
        for a in actions:
            world.step(a)
            rows.append(
                observe_fresh(
                    world, AblationConfig(binary_visits=True), with_offset=True, show_target=True
                )[0]
            )
        states[encoding] = np.stack(rows)
    visits = states["binary"][:, :, 25:29]
    assert np.any(visits == 0.0) and np.any(visits == 1.0)
    np.testing.assert_array_equal(states["graded"], states["binary"])
