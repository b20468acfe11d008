"""The PettingZoo parallel environments: API tests, K = 1 against Gymnasium, K drones' rules."""

from __future__ import annotations

import pickle
import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test
from pettingzoo.utils import parallel_to_aec

from aoisearch.envs.fleet_start import build_world
from aoisearch.envs.parallel import PARALLEL_ENVS, TaskParallelEnv, parallel_env
from aoisearch.envs.registration import ENV_IDS as REGISTERED
from aoisearch.errors import ConfigError
from aoisearch.sim import Action, WorldConfig

from .conftest import blob_maps, small_configs

TASK_IDS = {
    "navigate": "aoisearch/Navigate-v1",
    "exploit": "aoisearch/Exploit-v1",
    "mission": "aoisearch/Mission-v1",
}
OPTION_WARNING = "reset ignores unknown option"


def make(task: str, drones: int, **kw) -> TaskParallelEnv:
    config = kw.pop("config", small_configs()[TASK_IDS[task]])
    return parallel_env(task, config=config, maps=blob_maps(), drones=drones, **kw)


@pytest.fixture(params=sorted(PARALLEL_ENVS))
def task(request: pytest.FixtureRequest) -> str:
    return request.param


def test_every_registered_task_has_a_parallel_env() -> None:
    assert {TASK_IDS[t] for t in PARALLEL_ENVS} == set(REGISTERED)


@pytest.mark.parametrize("drones", [1, 2, 4])
def test_parallel_api_test_passes(task: str, drones: int) -> None:
    env = make(task, drones)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=400)
    # PettingZoo's test resets with options={"options": 1}: the one warning allowed
    assert {str(w.message).split(" (")[0][: len(OPTION_WARNING)] for w in caught} <= {
        OPTION_WARNING
    }
    assert env.possible_agents == [f"drone_{k}" for k in range(drones)]


@pytest.mark.parametrize("drones", [1, 2, 4])
def test_parallel_seed_test_passes(task: str, drones: int) -> None:
    parallel_seed_test(lambda: make(task, drones), num_cycles=100)


def test_the_aec_form_passes_the_aec_api_test(task: str) -> None:
    """A random policy through parallel_to_aec, the form turn-based MARL libraries take."""
    env = parallel_to_aec(make(task, 3))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=OPTION_WARNING)
        api_test(env, num_cycles=150)


def _gym_rollout(env: gym.Env, seed: int, actions: list[int], episodes: int) -> list:
    out = [env.reset(seed=seed)]
    done, t = 0, 0
    while done < episodes:
        obs, reward, terminated, truncated, info = env.step(actions[t % len(actions)])
        t += 1
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            done += 1
            if done < episodes:
                out.append(env.reset())
    return out


def _pz_rollout(env: TaskParallelEnv, seed: int, actions: list[int], episodes: int) -> list:
    def first(d: dict) -> object:
        assert list(d) == ["drone_0"]
        return d["drone_0"]

    def info(d: dict) -> dict:
        i = dict(first(d))  # type: ignore[call-overload]
        i["action_mask"] = i["action_mask"].astype(np.bool_)  # int8 in PettingZoo's form
        return i

    obs, infos = env.reset(seed=seed)
    out = [(first(obs), info(infos))]
    done, t = 0, 0
    while done < episodes:
        obs, rewards, terms, truncs, infos = env.step({"drone_0": actions[t % len(actions)]})
        t += 1
        out.append((first(obs), first(rewards), first(terms), first(truncs), info(infos)))
        if first(terms) or first(truncs):
            assert env.agents == []
            done += 1
            if done < episodes:
                obs, infos = env.reset()
                out.append((first(obs), info(infos)))
    return out


@pytest.mark.parametrize(
    ("task", "warmup"),
    [("navigate", 0), ("navigate", 15), ("exploit", 0), ("exploit", 15), ("mission", 0)],
)
def test_one_drone_is_the_gymnasium_env_bit_for_bit(task: str, warmup: int) -> None:
    config = small_configs()[TASK_IDS[task]]
    if warmup:  # the leg tasks' random-walk start (Mission-v1 has none)
        config = replace(config, start=replace(config.start, warmup_max_steps=warmup))
    rng = np.random.default_rng(7)
    actions = [int(a) for a in rng.integers(0, 5, size=97)]
    single = gym.make(TASK_IDS[task], config=config, maps=blob_maps()).unwrapped
    expected = _gym_rollout(single, 11, actions, episodes=3)
    got = _pz_rollout(make(task, 1, config=config), 11, actions, episodes=3)
    assert len(got) == len(expected)
    assert data_equivalence(got, expected, exact=True)


def test_a_done_drone_is_removed_and_holds_still() -> None:
    env = make("navigate", 4)
    env.reset(seed=3)
    w = env.world
    ended: dict[str, tuple[np.ndarray, int]] = {}
    while env.agents:
        live = list(env.agents)
        # the actions of drones already done are ignored
        actions = {a: int(Action.RIGHT) for a in env.possible_agents}
        _, rewards, terms, truncs, infos = env.step(actions)
        assert set(rewards) == set(terms) == set(truncs) == set(infos) == set(live)
        for a in live:
            if terms[a] or truncs[a]:
                assert a not in env.agents
                k = int(a.split("_")[1])
                ended[a] = (w.pos[k].copy(), int(w.steps[k]))
        for a, (pos, steps) in ended.items():
            k = int(a.split("_")[1])
            np.testing.assert_array_equal(w.pos[k], pos)
            assert w.steps[k] == steps
    assert set(ended) == set(env.possible_agents)
    with pytest.raises(ConfigError, match="episode is over"):
        env.step({})


def test_navigate_carries_the_mission_on_to_the_next_legs() -> None:
    env = make("navigate", 2)
    env.reset(seed=1)
    seeds = env.world.seeds.copy()
    while env.agents:
        env.step({a: int(Action.FORWARD) for a in env.agents})
    imaged, steps = env.world.imaged_count.copy(), env.world.steps.copy()
    _, infos = env.reset()
    np.testing.assert_array_equal(env.world.seeds, seeds)
    np.testing.assert_array_equal(env.world.imaged_count, imaged)
    np.testing.assert_array_equal(env.world.steps, steps)
    assert all(infos[a]["episode_step"] == 0 for a in env.agents)
    env.reset(seed=2)
    assert env.world.steps.max() == 0


def test_mission_drones_share_knowledge_and_their_rewards_sum_to_its_gain() -> None:
    env = make("mission", 3, share_cells=False)
    obs, _ = env.reset(seed=4)
    w, rng = env.world, np.random.default_rng(0)
    before = float(w.mission_coverage[0])
    while env.agents:
        obs, rewards, _, _, infos = env.step({a: int(rng.integers(5)) for a in env.agents})
        views = [obs[a]["global"] for a in obs]
        for v in views[1:]:  # the mission's known and imaged channels, each drone's flown
            np.testing.assert_array_equal(v[:2], views[0][:2])
        assert len({infos[a]["aoi_coverage"] for a in infos}) == 1
        after = float(w.mission_coverage[0])
        assert sum(rewards.values()) == pytest.approx(after - before, abs=1e-12)
        before = after
        cells = {tuple(p) for p in w.pos}
        assert len(cells) == 3  # share_cells=False: never two drones on one cell
    assert w.overlap[0] >= 0


def test_exploit_drones_start_on_distinct_aoi_cells() -> None:
    env = make("exploit", 4)
    env.reset(seed=8)
    w = env.world
    cells = {tuple(p) for p in w.pos}
    assert len(cells) == 4
    thr = w.config.aoi_threshold
    assert (w.detector[w.map_index, w.pos[:, 0], w.pos[:, 1]] > thr).all()
    np.testing.assert_array_equal(w.target_region, w.current_region)


def test_the_start_option_places_every_drone() -> None:
    env = make("mission", 2)
    starts = [[5, 6], [9, 12]]
    env.reset(seed=0, options={"start": starts, "map_index": 2})
    np.testing.assert_array_equal(env.world.pos, starts)
    assert (env.world.map_index == 2).all()
    with pytest.raises(ConfigError, match=r"one integer \(row, col\) per drone, shape \(2, 2\)"):
        env.reset(seed=0, options={"start": [5, 6]})
    with pytest.raises(ConfigError, match="map_index must be an int in"):
        env.reset(seed=0, options={"map_index": 9})
    env = make("navigate", 3)
    env.reset(seed=0, options={"target_region": [1, 5, 8]})
    np.testing.assert_array_equal(env.world.target_region, [1, 5, 8])
    with pytest.raises(ConfigError, match=r"target_region must be an int \(or one per listed"):
        env.reset(seed=0, options={"target_region": [1, 5]})


def test_render_draws_every_drone() -> None:
    env = make("mission", 3, render_mode="rgb_array")
    env.reset(seed=2)
    env.step(dict.fromkeys(env.agents, int(Action.RIGHT)))
    frame = env.render()
    assert frame is not None and frame.dtype == np.uint8 and frame.shape == (120, 120, 3)
    for r, c in env.world.pos:
        np.testing.assert_array_equal(frame[3 * r + 1, 3 * c + 1], [255, 30, 30])
    assert make("mission", 1).render() is None


def test_a_pickled_env_continues_identically() -> None:
    env = make("exploit", 3)
    env.reset(seed=5)
    env.step(dict.fromkeys(env.agents, 1))
    clone = pickle.loads(pickle.dumps(env))
    rng = np.random.default_rng(1)
    while env.agents:
        actions = {a: int(rng.integers(5)) for a in env.agents}
        assert data_equivalence(env.step(actions), clone.step(actions), exact=True)
    assert clone.agents == []


def test_bad_input_is_refused_with_clear_messages() -> None:
    with pytest.raises(ConfigError, match="drones per mission must be an integer in"):
        make("navigate", 0)
    with pytest.raises(ConfigError, match=r"parallel_env.task = 'swarm' is not allowed; choose"):
        parallel_env("swarm")
    small_box = replace(
        small_configs()[TASK_IDS["mission"]], world=WorldConfig(start_low=5, start_high=6)
    )
    with pytest.raises(ConfigError, match=r"5 drones need 5 distinct start cells.*only 4"):
        make("mission", 5, config=small_box)
    with pytest.raises(ConfigError, match="render_mode must be None or 'rgb_array'"):
        make("mission", 2, render_mode="human")
    env = make("mission", 2)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"missing \['drone_1'\]"):
        env.step({"drone_0": 1})
    with pytest.raises(ConfigError, match=r"unknown \['drone_7'\]"):
        env.step({"drone_0": 1, "drone_1": 1, "drone_7": 1})
    with pytest.raises(ConfigError, match=r"the action of drone_1 must be an int in \[0, 5\)"):
        env.step({"drone_0": 1, "drone_1": 5})
    with pytest.raises(ConfigError, match="unknown agent 'drone_2'"):
        env.observation_space("drone_2")
    with pytest.raises(ConfigError, match="share_cells=False needs several drones"):
        build_world(blob_maps(), 1, WorldConfig(), None, False)


@pytest.mark.slow
def test_the_shipped_single_drone_navigator_flies_every_drone() -> None:
    """pi_n (weights/navigate.*) acts per drone row on the shared map, as it acts alone."""
    from aoisearch.policies.learned import load_default_navigator
    from aoisearch.scenario import load_maps

    env = parallel_env("navigate", drones=3, maps=list(load_maps("paper", count=3, seed=0)))
    navigator = load_default_navigator()
    reached = legs = 0
    for episode in range(3):
        env.reset(seed=1000 + episode)
        while env.agents:
            acts = navigator(env.world, np.isin(env.possible_agents, env.agents))
            row = env.possible_agents.index
            _, _, terms, truncs, _ = env.step({a: int(acts[row(a)]) for a in env.agents})
            legs += sum(terms[a] or truncs[a] for a in terms)
            reached += sum(terms.values())
    assert legs == 9 and reached >= 7  # measured 72 of 80 legs on 20 test maps x 4 drones


def test_the_state_is_the_missions_global_view_and_the_drones(task: str) -> None:
    from pettingzoo.test.state_test import test_parallel_env as state_in_its_space

    env = make(task, 3)
    state_in_its_space(env, seed=1)
    rng = np.random.default_rng(3)
    obs, _ = env.reset(seed=2)
    for _ in range(30):
        if not env.agents:
            break
        obs, *_ = env.step({a: int(rng.integers(5)) for a in env.agents})
    state, w = env.state(), env.world
    assert state.shape == env.state_space.shape == (8, 4, 4) and env.state_space.contains(state)
    assert state[1].mean() == pytest.approx(w.imaged_area[0], abs=1e-5)
    for k in range(3):
        assert state[2 + k].mean() == pytest.approx(w.flown_coverage[k], abs=1e-5)
        block = tuple(w.pos[k] // 10)
        assert state[5 + k].sum() == 1.0 and state[5 + k][block] == 1.0
    if task == "mission":  # the same channels as each agent's incrementally kept global view
        for k, a in enumerate(obs):
            np.testing.assert_allclose(obs[a]["global"][:2], state[:2], atol=1e-5)
            np.testing.assert_allclose(obs[a]["global"][2], state[2 + k], atol=1e-5)
