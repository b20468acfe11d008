"""CPU time per step of the PettingZoo parallel environments against the Gymnasium single env.

For Navigate and Mission (default configurations, 3 ``paper`` maps, random actions, reset at the
end of an episode): ``gymnasium.make(id)`` stepped one action at a time, and
``parallel_env(task, drones=K)`` for K = 1 and 4 stepped with one dict of actions, in alternated
repetitions after a warm-up (Numba compilation not counted). CPU time (``time.process_time``), so
that a shared machine's load weighs less; prints the median per figure and writes
``benchmarks/results/parallel_env.json`` stamped with the git revision and the load average.

Run: ``.venv/bin/python benchmarks/parallel_env.py [--steps N] [--repeats R]``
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
from aoisearch.envs.parallel import parallel_env
from aoisearch.scenario import load_maps

TASKS = {"navigate": "aoisearch/Navigate-v1", "mission": "aoisearch/Mission-v1"}
DRONES = (1, 4)


def gym_step_cpu(env_id: str, maps: list, steps: int) -> float:
    """CPU seconds per step of the single environment."""
    env = gym.make(env_id, maps=maps).unwrapped
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 5, steps).tolist()
    start = time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return (time.process_time() - start) / steps


def parallel_step_cpu(task: str, drones: int, maps: list, steps: int) -> float:
    """CPU seconds per step (one action for each of the K drones) of the parallel environment."""
    env = parallel_env(task, drones=drones, maps=maps)
    env.reset(seed=0)
    names = env.possible_agents
    actions = np.random.default_rng(0).integers(0, 5, (steps, drones)).tolist()
    start = time.process_time()
    for row in actions:
        env.step({a: row[k] for k, a in enumerate(names) if a in env.agents})
        if not env.agents:
            env.reset()
    return (time.process_time() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    maps = list(load_maps("paper", count=3))
    results: dict[str, dict[str, float]] = {}
    for task, env_id in TASKS.items():
        runs: dict[str, list[float]] = {"gymnasium": []} | {f"K={k}": [] for k in DRONES}
        gym_step_cpu(env_id, maps, 200)  # warm-up
        for k in DRONES:
            parallel_step_cpu(task, k, maps, 200)
        for _ in range(args.repeats):  # alternated, so a change of load hits every figure
            runs["gymnasium"].append(gym_step_cpu(env_id, maps, args.steps))
            for k in DRONES:
                runs[f"K={k}"].append(parallel_step_cpu(task, k, maps, args.steps))
        results[task] = {name: 1e6 * float(np.median(v)) for name, v in runs.items()}
        line = ", ".join(f"{name} {us:.1f}" for name, us in results[task].items())
        print(f"{task}: CPU us per step (median of {args.repeats}): {line}")
    record = {
        **machine_stamp(load_before),
        "package": aoisearch.__file__,
        "steps": args.steps,
        "cpu_us_per_step": results,
    }
    write_json(Path(__file__).parent / "results" / "parallel_env.json", record)


if __name__ == "__main__":
    main()
