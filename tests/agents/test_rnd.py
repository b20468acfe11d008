"""RND: novelty falls on trained states and stays on new ones; the SB3 glue and the export."""

from __future__ import annotations

import gc
import warnings

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch

from aoisearch.agents.algorithms.rnd import (
    RandomNetworkDistillation,
    RndConfig,
    RndRewardWrapper,
)
from aoisearch.envs import MissionEnvConfig, MissionVectorEnv
from aoisearch.envs.sb3 import Sb3VecEnv
from aoisearch.errors import ConfigError
from aoisearch.policies.curiosity import CuriosityActor, CuriosityConfig, CuriosityPolicy
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import check_policy, random_map
from aoisearch.training.curiosity import (
    CuriosityTrainConfig,
    PpoConfig,
    export_policy,
    train_curiosity,
)


@pytest.fixture
def one_thread():
    """Torch and Numba on one thread (tiny batches on shared cores)."""
    import numba

    before = numba.get_num_threads(), torch.get_num_threads()
    numba.set_num_threads(1)
    torch.set_num_threads(1)
    yield
    numba.set_num_threads(before[0])
    torch.set_num_threads(before[1])


def test_bonus_falls_on_trained_states_and_stays_high_on_new_ones(one_thread) -> None:
    rng = np.random.default_rng(0)
    dim = 24
    familiar = rng.normal(size=(128, dim)).astype(np.float32)
    novel = rng.normal(size=(128, dim)).astype(np.float32)
    novel[:, : dim // 2] += 3.0  # states unlike any the predictor is trained on
    config = RndConfig(hidden_size=64, learning_rate=1e-3, minibatch_size=64)
    rnd = RandomNetworkDistillation(dim, 1, config, seed=0)
    rnd.update_obs_stats(familiar)  # the normaliser too has seen only the familiar states
    before = rnd.prediction_error(familiar).mean()
    for _ in range(25):
        rnd.train_predictor(familiar)
    after_familiar = rnd.prediction_error(familiar).mean()
    after_novel = rnd.prediction_error(novel).mean()
    assert after_familiar < 0.2 * before
    assert after_novel > 5 * after_familiar
    assert after_novel > before  # still more novel than the familiar states ever were


def test_intrinsic_reward_is_the_error_over_the_running_return_deviation() -> None:
    rnd = RandomNetworkDistillation(6, 2, RndConfig(hidden_size=16, intrinsic_gamma=0.5), seed=1)
    x = np.random.default_rng(1).normal(size=(2, 6)).astype(np.float32)
    rnd.update_obs_stats(x)
    errors = []
    for _ in range(3):
        errors.append(rnd.prediction_error(x))
        reward = rnd.intrinsic_reward(x)
    e = errors[0]
    returns = np.stack([e, 1.5 * e, 1.75 * e])  # R <- 0.5 R + e, never reset
    np.testing.assert_allclose(rnd.returns, returns[-1], rtol=1e-6)
    np.testing.assert_allclose(reward, e / np.sqrt(returns.var() + 1e-8), rtol=1e-3)


def _vec_env(num: int, budget: int, seed: int = 0) -> Sb3VecEnv:
    maps = [random_map(30, 30, seed=i) for i in range(2)]
    cfg = MissionEnvConfig(world=WorldConfig(budget_steps=budget, record_history=False))
    return Sb3VecEnv(MissionVectorEnv(num, cfg, maps=maps), seed)


def test_vec_env_resets_ended_missions_at_once() -> None:
    env = _vec_env(2, budget=5)
    env.reset()
    for t in range(5):
        env.step_async(np.array([1, 0]))
        obs, _, dones, infos = env.step_wait()
        assert dones.all() == (t == 4)
    assert "terminal_observation" in infos[0]
    assert infos[0]["terminal_observation"]["budget"][0] == pytest.approx(0.0)
    np.testing.assert_allclose(obs["budget"], 1.0)  # already the next missions


@pytest.mark.parametrize("ext_coef", [0.0, 2.0])
def test_reward_wrapper_mixes_the_bonus_and_the_aoi_reward(one_thread, ext_coef: float) -> None:
    config = RndConfig(hidden_size=16, intrinsic_coef=0.5, extrinsic_coef=ext_coef)
    wrapper = RndRewardWrapper(_vec_env(3, budget=50), config, seed=0)
    wrapper.reset()
    for _ in range(10):
        wrapper.step_async(np.array([0, 1, 4]))
        _, reward, _, infos = wrapper.step_wait()
        expected = [0.5 * i["intrinsic_reward"] + ext_coef * i["extrinsic_reward"] for i in infos]
        np.testing.assert_allclose(reward, expected, rtol=1e-5)
    stats = wrapper.train_predictor()
    assert stats["predictor_loss"] > 0 and wrapper.train_predictor() == {}


def test_wrapper_refuses_unknown_input_keys() -> None:
    with pytest.raises(ConfigError, match="input_keys"):
        RndRewardWrapper(_vec_env(1, budget=5), RndConfig(input_keys=("pixels",)))


def test_exported_actor_acts_like_the_sb3_policy(one_thread) -> None:
    from stable_baselines3 import PPO

    model = PPO(
        "MultiInputPolicy", _vec_env(2, budget=20), n_steps=8, batch_size=8, seed=0,
        policy_kwargs={"net_arch": {"pi": [16, 8], "vf": [16]}}, device="cpu",
    )  # fmt: skip
    weights, network = export_policy(model)
    actor = CuriosityActor(network)
    actor.load_policy_weights(weights)
    obs = model.env.reset()
    tensors = {k: torch.from_numpy(v) for k, v in obs.items()}
    with torch.no_grad():
        expected = model.policy.get_distribution(model.policy.obs_to_tensor(obs)[0])
        np.testing.assert_allclose(
            torch.log_softmax(actor(tensors), dim=1).numpy(),
            expected.distribution.logits.numpy(),
            rtol=1e-5,
            atol=1e-6,
        )


def test_train_curiosity_writes_weights_the_policy_flies(tmp_path, one_thread) -> None:
    from aoisearch.scenario import save_map
    from aoisearch.scenario.types import AoiMap

    folder = tmp_path / "maps"
    folder.mkdir()
    for i in range(2):
        m = random_map(30, 30, seed=i)
        save_map(folder / f"m{i}.npz", AoiMap(truth=m.truth, detector=m.detector))
    config = CuriosityTrainConfig(
        steps=512, maps=str(folder), budget_steps=100,
        ppo=PpoConfig(num_envs=4, n_steps=64, batch_size=128, n_epochs=1),
        rnd=RndConfig(hidden_size=16),
    )  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stem = train_curiosity(config, tmp_path / "out")
        gc.collect()  # an unclosed progress.csv would warn here, when its logger is collected
    assert not [str(w.message) for w in caught if issubclass(w.category, ResourceWarning)]
    assert (tmp_path / "out" / "curiosity.safetensors").is_file()
    assert (tmp_path / "out" / "progress.csv").is_file()
    policy = CuriosityPolicy(CuriosityConfig(weights=str(stem)))
    maps = [random_map(30, 30, seed=i) for i in range(2)]
    check_policy(policy, maps, num_missions=2, steps=100)
    with pytest.raises(Exception, match="trained on 30 x 30"):
        policy.reset(World([random_map(40, 40, seed=0)], 1))
