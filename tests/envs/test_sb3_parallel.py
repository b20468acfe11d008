"""SB3 over the PettingZoo parallel environments: the M x K-slot VecEnv equals the parallel
envs step for step (placeholders for done agents, auto-reset), and parameter-shared MaskablePPO
really trains on two drones, never sending a masked action."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.envs.parallel import parallel_env
from aoisearch.errors import ConfigError
from aoisearch.scenario import AoiMap
from aoisearch.sim import Action

from .conftest import blob_maps, small_configs
from .test_sb3 import one_thread  # noqa: F401  (torch and numba on one thread)

pytest.importorskip("stable_baselines3")

NAVIGATE = small_configs()["aoisearch/Navigate-v1"]


def _navigate(drones: int = 2, maps=None):
    return parallel_env("navigate", config=NAVIGATE, maps=maps or blob_maps(), drones=drones)


def _slot_obs(obs: dict, slot: int) -> dict:
    return {key: value[slot] for key, value in obs.items()}


def _assert_obs_equal(got: dict, want: dict) -> None:
    assert got.keys() == want.keys()
    for key in want:
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)


def test_slots_equal_the_parallel_envs_with_placeholders_for_done_agents() -> None:
    from aoisearch.envs.sb3_parallel import PLACEHOLDER_INFO, Sb3ParallelVecEnv

    M, K, seed = 2, 2, 3
    venv = Sb3ParallelVecEnv([_navigate(K) for _ in range(M)], seed=seed)
    refs = [_navigate(K) for _ in range(M)]
    assert venv.num_envs == M * K
    placeholder = venv.placeholder_observation()
    obs = venv.reset()
    ref_obs = [ref.reset(seed=seed + m)[0] for m, ref in enumerate(refs)]
    returns = np.zeros(M * K)
    rng = np.random.default_rng(0)
    seen = {"ended": 0, "truncated": 0, "placeholder": 0, "resets": 0}
    for _ in range(300):
        for m, ref in enumerate(refs):
            for k, agent in enumerate(ref.possible_agents):
                slot = m * K + k
                if agent in ref.agents:
                    _assert_obs_equal(_slot_obs(obs, slot), ref_obs[m][agent])
                else:
                    _assert_obs_equal(_slot_obs(obs, slot), placeholder)
        masks = venv.action_masks()
        actions = rng.integers(0, 5, M * K)
        live_before = [list(ref.agents) for ref in refs]
        obs, rewards, dones, infos = venv.step(actions)
        assert rewards.dtype == np.float32 and dones.dtype == np.bool_
        for m, ref in enumerate(refs):
            ref_masks = ref.action_masks()
            step = ref.step(
                {a: int(actions[m * K + ref.possible_agents.index(a)]) for a in ref.agents}
            )
            r_obs, r_rew, r_term, r_trunc, r_info = step
            for k, agent in enumerate(ref.possible_agents):
                slot = m * K + k
                if agent not in live_before[m]:  # a placeholder step
                    seen["placeholder"] += 1
                    assert rewards[slot] == 0.0 and dones[slot]
                    assert infos[slot] == {PLACEHOLDER_INFO: True}
                    np.testing.assert_array_equal(masks[slot], np.eye(5)[int(Action.HOVER)] > 0)
                    continue
                np.testing.assert_array_equal(masks[slot], ref_masks[agent] > 0)
                assert rewards[slot] == np.float32(r_rew[agent])
                returns[slot] += r_rew[agent]
                ended = r_term[agent] or r_trunc[agent]
                assert dones[slot] == ended
                if ended:
                    seen["ended"] += 1
                    seen["truncated"] += int(r_trunc[agent] and not r_term[agent])
                    info = infos[slot]
                    _assert_obs_equal(info["terminal_observation"], r_obs[agent])
                    assert info["TimeLimit.truncated"] == (r_trunc[agent] and not r_term[agent])
                    assert info["episode"]["r"] == pytest.approx(returns[slot])
                    assert info["aoi_coverage"] == pytest.approx(
                        float(r_info[agent]["aoi_coverage"])
                    )
                    returns[slot] = 0.0
                else:
                    assert infos[slot] == {}
            ref_obs[m] = r_obs
            if not ref.agents:  # the adapter resets at once, unseeded: the generator goes on
                seen["resets"] += 1
                ref_obs[m] = ref.reset()[0]
    assert seen["placeholder"] > 0 and seen["resets"] >= M and seen["truncated"] > 0, seen


def _zoned_maps(count: int = 2, size: int = 40) -> list[AoiMap]:
    maps = []
    for i, grid in enumerate(blob_maps(count, size=size)):
        nofly = np.zeros((size, size), dtype=np.bool_)
        nofly[6 + i : 16 + i, 8:14] = True  # a block beside the start box
        maps.append(AoiMap(grid.truth, grid.detector, nofly=nofly))
    return maps


@pytest.mark.slow
@pytest.mark.usefixtures("one_thread")
def test_maskable_ppo_shares_one_policy_over_two_drones_and_keeps_the_rules() -> None:
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from aoisearch.envs.sb3_parallel import Sb3ParallelVecEnv

    class RuleCheck(VecEnvWrapper):
        """Checks every action PPO sends against the masks, and the world after every step."""

        def __init__(self, venv: Sb3ParallelVecEnv) -> None:
            super().__init__(venv)
            self.checked = self.blocked = self.placeholders = 0

        def reset(self):
            return self.venv.reset()

        def step_async(self, actions: np.ndarray) -> None:
            masks = self.venv.action_masks()
            assert masks[np.arange(masks.shape[0]), actions].all(), (masks, actions)
            self.checked += actions.size
            self.blocked += int((~masks).sum())
            self._before = [
                (e.world.pos.copy(), e.world.steps.copy(), list(e.agents)) for e in self.venv.envs
            ]
            self.venv.step_async(actions)

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            K = self.venv.agents_per_env
            for m, (env, (pos, steps, live)) in enumerate(
                zip(self.venv.envs, self._before, strict=True)
            ):
                w = env.world
                for k in range(K):
                    assert w.flyable[w.map_index[k]][tuple(w.pos[k])]
                reset = dones[m * K : (m + 1) * K].all()  # its last agents ended: reset at once
                for k, agent in enumerate(env.possible_agents):
                    if agent not in live and not reset:  # a done drone holds: no move, no budget
                        self.placeholders += 1
                        np.testing.assert_array_equal(w.pos[k], pos[k])
                        assert w.steps[k] == steps[k]
            return obs, rewards, dones, infos

    torch.manual_seed(0)
    venv = RuleCheck(Sb3ParallelVecEnv([_navigate(2, _zoned_maps())], seed=0))
    model = MaskablePPO(
        "MultiInputPolicy", venv, n_steps=64, batch_size=64, n_epochs=2, seed=0, device="cpu"
    )
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=384)  # 192 steps of the mission, two drones each
    assert model.num_timesteps >= 384 and venv.checked >= 384
    changed = [
        not torch.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True)
    ]
    assert all(changed), changed  # the shared policy and value nets all learned
    assert venv.blocked > 0  # the masks did forbid moves (the zone, the edges, placeholders)
    returns = [ep["r"] for ep in model.ep_info_buffer]
    lengths = [ep["l"] for ep in model.ep_info_buffer]
    assert len(returns) >= 4 and np.all(np.isfinite(returns))
    assert max(lengths) <= NAVIGATE.handover.navigate_max_steps  # agent legs, not placeholders


def test_bad_input_gets_clear_errors() -> None:
    from aoisearch.envs.sb3_parallel import Sb3ParallelVecEnv, parallel_vec_env

    with pytest.raises(ConfigError, match="at least one"):
        Sb3ParallelVecEnv([])
    with pytest.raises(ConfigError, match="takes aoisearch parallel environments"):
        Sb3ParallelVecEnv(["navigate"])  # type: ignore[list-item]
    env = _navigate(2)
    with pytest.raises(ConfigError, match="same environment object twice"):
        Sb3ParallelVecEnv([env, env])
    with pytest.raises(ConfigError, match="same agents"):
        Sb3ParallelVecEnv([_navigate(2), _navigate(3)])
    with pytest.raises(ConfigError, match="num_envs must be an integer >= 1"):
        parallel_vec_env("navigate", num_envs=0, config=NAVIGATE, maps=blob_maps())
    with pytest.raises(ConfigError, match="task"):
        parallel_vec_env("fly", config=NAVIGATE, maps=blob_maps())
    venv = Sb3ParallelVecEnv(_navigate(2), seed=0)
    with pytest.raises(ConfigError, match="reset"):
        venv.step(np.zeros(2, dtype=np.int64))
    venv.reset()
    with pytest.raises(ConfigError, match="2 integers"):
        venv.step_async(np.zeros(3, dtype=np.int64))
    with pytest.raises(ConfigError, match="2 integers"):
        venv.step_async(np.zeros(2, dtype=np.float32))
