"""Train one parameter-shared MaskablePPO policy for K drones on Navigate; test it on unseen maps.

Every drone of a mission gets its own target region (the selector, in drone order, each skipping
the regions taken before it) and must reach it within kappa_1 steps; all drones of all missions
share one policy (:mod:`aoisearch.envs.sb3_parallel`: ``--envs`` missions x K drones = the
slots of one SB3 VecEnv). Training and test maps are different seeds of the preset, so the test
is on maps the policy never saw; the untrained policy is tested on the same legs for reference.

Quick run (40 x 40 maps, kappa_1 = 40; about 20 s of CPU)::

    .venv/bin/python examples/train_sb3_fleet.py --drones 2 --timesteps 100000

It prints, for the untrained and the trained policy, the share of test legs that reached their
region (terminated, not truncated) and the mean return per leg.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drones", type=int, default=2, help="K, drones per mission")
    parser.add_argument("--envs", type=int, default=4, help="missions stepped side by side")
    parser.add_argument("--timesteps", type=int, default=100_000, help="training slot-steps")
    parser.add_argument("--preset", default="paper", help="scenario preset of the maps")
    parser.add_argument("--map-size", type=int, default=40, help="map side in cells")
    parser.add_argument("--train-maps", type=int, default=8)
    parser.add_argument("--test-maps", type=int, default=4)
    parser.add_argument("--max-steps", type=int, default=40, help="kappa_1, steps per leg")
    parser.add_argument("--test-legs", type=int, default=20, help="test missions (x K legs)")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    import numba
    import torch
    from sb3_contrib import MaskablePPO

    from aoisearch.envs import NavigateEnvConfig, parallel_env
    from aoisearch.envs.sb3_parallel import parallel_vec_env
    from aoisearch.scenario import generate_maps, get_preset
    from aoisearch.sim import HandoverConfig, WorldConfig

    numba.set_num_threads(1)  # one small mission per env: threads only cost
    torch.set_num_threads(1)  # small nets: on busy cores the default threads cost many times more
    maps_config = dataclasses.replace(
        get_preset(args.preset), height=args.map_size, width=args.map_size
    )
    train = generate_maps(maps_config, args.train_maps, seed=1)
    test = generate_maps(maps_config, args.test_maps, seed=0)
    high = args.map_size // 2
    config = NavigateEnvConfig(
        world=WorldConfig(budget_steps=400, start_low=2, start_high=high, record_history=False),
        handover=HandoverConfig(navigate_max_steps=args.max_steps, check_every=10),
    )
    venv = parallel_vec_env(
        "navigate", num_envs=args.envs, seed=args.seed, config=config, maps=train,
        drones=args.drones,
    )  # fmt: skip
    model = MaskablePPO(
        "MultiInputPolicy", venv, n_steps=256, batch_size=256, n_epochs=4, seed=args.seed,
        device="cpu",
    )  # fmt: skip

    def test_legs() -> tuple[float, float]:
        """(share of legs that reached their region, mean return per leg) on the test maps."""
        env = parallel_env("navigate", config=config, maps=test, drones=args.drones)
        returns, reached = [], []
        for episode in range(args.test_legs):
            obs, infos = env.reset(seed=10_000 + episode)
            ret = dict.fromkeys(env.agents, 0.0)
            while env.agents:
                actions = {}
                for agent in env.agents:
                    batch = {key: value[None] for key, value in obs[agent].items()}
                    mask = infos[agent]["action_mask"][None] > 0
                    action, _ = model.predict(batch, action_masks=mask, deterministic=True)
                    actions[agent] = int(action[0])
                obs, rewards, terminated, truncated, infos = env.step(actions)
                for agent, reward in rewards.items():
                    ret[agent] += reward
                    if terminated[agent] or truncated[agent]:
                        reached.append(terminated[agent])
            returns += list(ret.values())
        return float(np.mean(reached)), float(np.mean(returns))

    before = test_legs()
    model.learn(total_timesteps=args.timesteps)
    after = test_legs()
    legs = args.test_legs * args.drones
    for name, (reached, ret) in (("untrained", before), ("trained", after)):
        print(f"{name:>9}: {reached:.0%} of {legs} test legs reached their region, "
              f"mean return {ret:.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
