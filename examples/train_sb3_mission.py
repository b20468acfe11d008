"""Train a Stable-Baselines3 agent end to end on ``aoisearch/Mission-v1``, then evaluate it.

The agent sees the 29-number state, the 25 x 25 egocentric map, the coarse global view and the
remaining budget, and is rewarded with the AoI coverage it gains each step. Training maps and
test maps come from different seeds of the same preset, so the evaluation is on unseen maps; a
random policy is evaluated on the same test missions for reference.

Quick run (small maps, about a minute on a laptop)::

    .venv/bin/python examples/train_sb3_mission.py --map-size 40 --budget 500 --timesteps 20000

The paper's setting (180 x 180 maps, 18,000-step budget) is the default and needs millions of
steps; ``--recurrent`` trains sb3-contrib's RecurrentPPO (an LSTM policy) instead of PPO (about
ten times slower per step on a CPU: it back-propagates through whole sequences), and
``--history 5`` stacks the last 5 states and egocentric maps as the paper's networks do.

Outputs in ``--out``: ``policy.pt`` (the policy's state dict; load it with
``torch.load(path, weights_only=True)``), ``config.json`` (the run's arguments and environment
config) and ``evaluation.json`` (AoI coverage, flown coverage and imaged area per test mission).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import aoisearch  # noqa: F401  (registers the environments)
from aoisearch.config import to_dict
from aoisearch.envs import HistoryStack, MissionEnvConfig
from aoisearch.sim import WorldConfig


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=200_000, help="training env-steps")
    parser.add_argument("--n-envs", type=int, default=4, help="environments stepped together")
    parser.add_argument("--preset", default="paper", help="scenario preset of the maps")
    parser.add_argument("--map-size", type=int, default=180, help="map side in cells")
    parser.add_argument("--train-maps", type=int, default=35, help="maps to train on")
    parser.add_argument("--test-maps", type=int, default=5, help="unseen maps to test on")
    parser.add_argument("--budget", type=int, default=18_000, help="steps per mission")
    parser.add_argument("--reward-scale", type=float, default=100.0, help="reward multiplier")
    parser.add_argument("--history", type=int, default=0, help="stack the last k steps (0: off)")
    parser.add_argument("--recurrent", action="store_true", help="RecurrentPPO (sb3-contrib)")
    parser.add_argument("--n-steps", type=int, default=512, help="rollout length per env")
    parser.add_argument("--learning-rate", type=float, default=3e-4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="Torch threads")
    parser.add_argument("--out", type=Path, default=Path("runs/sb3_mission"))
    return parser.parse_args()


def make_maps(preset: str, size: int, count: int, seed: int) -> list:
    """``count`` maps of the preset, generated at ``size`` x ``size`` cells from ``seed``."""
    from aoisearch.scenario import generate_maps, get_preset

    config = dataclasses.replace(get_preset(preset), height=size, width=size)
    return generate_maps(config, count, seed)


def evaluate(policy: Any, maps: list, config: MissionEnvConfig, history: int) -> list[dict]:
    """One mission per test map; ``policy(obs, state, start) -> (action, state)``."""
    results = []
    for index in range(len(maps)):
        env = gym.make("aoisearch/Mission-v1", config=config, maps=maps)
        if history:
            env = HistoryStack(env, history)
        obs, _ = env.reset(seed=1000 + index, options={"map_index": index})
        state, start, done = None, True, False
        while not done:
            action, state = policy(obs, state, start)
            obs, _, terminated, truncated, info = env.step(int(action))
            start, done = False, terminated or truncated
        results.append(
            {k: float(info[k]) for k in ("aoi_coverage", "flown_coverage", "imaged_area")}
        )
    return results


def summary(name: str, results: list[dict]) -> str:
    aoi = np.array([r["aoi_coverage"] for r in results])
    flown = np.array([r["flown_coverage"] for r in results])
    return (
        f"{name:>8}: AoI coverage {aoi.mean():.3f} ± {aoi.std():.3f}, "
        f"flown {flown.mean():.3f} ± {flown.std():.3f} ({len(results)} missions)"
    )


def main() -> None:
    args = parse_args()
    import numba
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    # A single mission per env gains nothing from threads; Torch's small nets neither.
    numba.set_num_threads(1)
    torch.set_num_threads(args.threads)
    world = WorldConfig(budget_steps=args.budget, record_history=False)
    config = MissionEnvConfig(world=world, reward_scale=args.reward_scale)
    train = make_maps(args.preset, args.map_size, args.train_maps, seed=1)
    test = make_maps(args.preset, args.map_size, args.test_maps, seed=0)
    wrapper = (lambda env: HistoryStack(env, args.history)) if args.history else None
    envs = make_vec_env(
        "aoisearch/Mission-v1",
        n_envs=args.n_envs,
        seed=args.seed,
        env_kwargs={"config": config, "maps": train},
        wrapper_class=wrapper,
    )
    kwargs = dict(
        n_steps=args.n_steps,
        batch_size=min(256, args.n_steps * args.n_envs),
        learning_rate=args.learning_rate,
        seed=args.seed,
        device="cpu",
        verbose=1,
    )
    if args.recurrent:
        from sb3_contrib import RecurrentPPO

        model = RecurrentPPO("MultiInputLstmPolicy", envs, **kwargs)
    else:
        model = PPO("MultiInputPolicy", envs, **kwargs)
    model.learn(total_timesteps=args.timesteps)

    def learned(obs: dict, state: Any, start: bool) -> tuple[int, Any]:
        action, state = model.predict(
            obs, state=state, episode_start=np.array([start]), deterministic=True
        )
        return int(action), state

    rng = np.random.default_rng(args.seed)

    def random_policy(obs: dict, state: Any, start: bool) -> tuple[int, Any]:
        return int(rng.integers(0, 5)), None

    trained = evaluate(learned, test, config, args.history)
    baseline = evaluate(random_policy, test, config, args.history)
    print(summary("trained", trained))
    print(summary("random", baseline))
    args.out.mkdir(parents=True, exist_ok=True)
    torch.save(model.policy.state_dict(), args.out / "policy.pt")
    run = {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}
    (args.out / "config.json").write_text(
        json.dumps({"args": run, "env": to_dict(config)}, indent=2)
    )
    (args.out / "evaluation.json").write_text(
        json.dumps({"trained": trained, "random": baseline}, indent=2)
    )
    print(f"wrote {args.out}/policy.pt, config.json, evaluation.json")


if __name__ == "__main__":
    main()
