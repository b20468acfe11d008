"""Steps per second of one environment stepped one at a time, as a user's loop would.

``gymnasium.make(id)`` of every registered id (default configuration, random actions, reset on
the end of an episode), and the bare ``World`` of one mission with both sub-policies'
observations, after a warm-up so Numba compilation is not counted (an env takes its first
``FUSE_AFTER_STEPS`` steps through the batched task, then compiles its one-call step:
:mod:`aoisearch.envs.single`; the warm-up goes past both). Figures are steps per second of wall
time and, with ``--clock cpu``, of the process's CPU time (what holds on a shared machine).
Prints one line per figure and writes ``benchmarks/results/single_env.json`` stamped with the
git revision and the load average.

Run: ``.venv/bin/python benchmarks/single_env.py [--seconds S] [--clock wall|cpu]``
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

import aoisearch
from _common import machine_stamp, write_json
from aoisearch.envs.registration import ENV_IDS
from aoisearch.envs.single import FUSE_AFTER_STEPS
from aoisearch.scenario import load_maps
from aoisearch.sim import World, WorldConfig

TARGET = 60_000  # issue 18: every registered env via gym.make, stepped one at a time


def env_rate(env_id: str, seconds: float, clock: Callable[[], float]) -> float:
    """Steps/s of ``gym.make(env_id)`` stepped one action at a time."""
    env = gym.make(env_id)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 5, 4096).tolist()
    for a in actions * (FUSE_AFTER_STEPS // len(actions) + 2):  # warm-up past the fused call
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    steps = 0
    start, begun = time.perf_counter(), clock()
    while time.perf_counter() - start < seconds:
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        steps += len(actions)
    env.close()
    return steps / (clock() - begun)


def world_rate(seconds: float, clock: Callable[[], float]) -> float:
    """Steps/s of a World of one mission: step + observe."""
    world = World(load_maps("paper", count=2), 1, WorldConfig(budget_steps=20_000))
    world.reset([0])
    actions = np.random.default_rng(0).integers(0, 5, (4096, 1))
    for a in actions[:200]:
        world.step(a)
        world.observe()
    steps = 0
    start, begun = time.perf_counter(), clock()
    while time.perf_counter() - start < seconds:
        for a in actions:
            world.step(a)
            world.observe()
        steps += len(actions)
        if world.done[0]:
            world.reset([0])
    return steps / (clock() - begun)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall", help="cpu: the process's CPU time"
    )
    args = parser.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.process_time
    load_before = os.getloadavg()[0]
    rates = {env_id: env_rate(env_id, args.seconds, clock) for env_id in ENV_IDS}
    rates["World B=1 with observations"] = world_rate(args.seconds, clock)
    target = {env_id: TARGET for env_id in ENV_IDS}
    for name, rate in rates.items():
        verdict = ""
        if name in target:
            verdict = f" ({'meets' if rate >= TARGET else 'misses'} the {TARGET:,} target)"
        print(f"{name} stepped one at a time: {rate:,.0f} steps/s ({args.clock}){verdict}")
    record = {
        **machine_stamp(load_before),
        "package": aoisearch.__file__,
        "clock": args.clock,
        "target_steps_per_second": TARGET,
        "steps_per_second": rates,
    }
    write_json(Path(__file__).parent / "results" / "single_env.json", record)


if __name__ == "__main__":
    main()
