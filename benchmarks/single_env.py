"""Steps per second of one environment stepped one at a time, as a user's loop would.

``gymnasium.make(id)`` of every registered id (default configuration, random actions, reset on
the end of an episode), and the bare ``World`` of one mission with both sub-policies'
observations, after a warm-up so Numba compilation is not counted. Prints one line per figure and
writes ``benchmarks/results/single_env.json`` stamped with the git revision and the load average.

Run: ``.venv/bin/python benchmarks/single_env.py [--seconds S]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import aoisearch
from _common import machine_stamp, write_json
from aoisearch.envs.registration import ENV_IDS
from aoisearch.scenario import load_maps
from aoisearch.sim import World, WorldConfig


def env_rate(env_id: str, seconds: float) -> float:
    """Steps/s of ``gym.make(env_id)`` stepped one action at a time."""
    env = gym.make(env_id)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 5, 4096).tolist()
    for a in actions[:200]:  # warm-up
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        steps += len(actions)
    return steps / (time.perf_counter() - start)


def world_rate(seconds: float) -> float:
    """Steps/s of a World of one mission: step + observe."""
    world = World(load_maps("paper", count=2), 1, WorldConfig(budget_steps=20_000))
    world.reset([0])
    actions = np.random.default_rng(0).integers(0, 5, (4096, 1))
    for a in actions[:200]:
        world.step(a)
        world.observe()
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions:
            world.step(a)
            world.observe()
        steps += len(actions)
        if world.done[0]:
            world.reset([0])
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    rates = {env_id: env_rate(env_id, args.seconds) for env_id in ENV_IDS}
    rates["World B=1 with observations"] = world_rate(args.seconds)
    for name, rate in rates.items():
        print(f"{name} stepped one at a time: {rate:,.0f} steps/s")
    record = {
        **machine_stamp(load_before),
        "package": aoisearch.__file__,
        "steps_per_second": rates,
    }
    write_json(Path(__file__).parent / "results" / "single_env.json", record)


if __name__ == "__main__":
    main()
