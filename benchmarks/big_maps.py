"""World steps/s, memory per mission and each planner's time per step as the map grows.

For map sides 180, 360, 720 and 1440 (random maps from :func:`aoisearch.testing.random_map`):

- the world's env-steps/s at B = ``--missions`` (``World.step`` + ``World.observe``, random
  actions, after a warm-up), and its per-mission state in bytes (the per-cell arrays
  ``seen``, ``visits`` and ``known`` plus the rest; the shared map stack is listed apart);
- for ``greedy``, ``rde``, ``frontier`` and the adaptive controller's region selector
  (``World.select_regions``): the mean and the longest wall time of one ``act`` (one selector
  call) over ``--steps`` steps — a planner that rescans the map grows with the side squared.

Prints one line per figure and writes ``benchmarks/results/big_maps.json`` stamped with the
git revision and the load average.

Run: ``.venv/bin/python benchmarks/big_maps.py [--sides 180 360 720 1440] [--missions 4]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np

from _common import machine_stamp, write_json
from aoisearch.policies import make_policy
from aoisearch.sim import SelectorConfig, World, WorldConfig
from aoisearch.testing import random_map

PLANNERS = ("greedy", "rde", "frontier")
PER_MISSION = (
    "seen", "visits", "known", "hist_aoi", "hist_flown", "hist_imaged", "region_flown",
    "region_imaged", "region_aoi_seen",
)  # fmt: skip


def world_rate(world: World, steps: int) -> float:
    """Env-steps/s of step + observe with random actions."""
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 4, (steps, world.num_missions))
    world.reset(np.arange(world.num_missions))
    start = time.perf_counter()
    for row in actions:
        world.step(row)
        world.observe()
    return actions.size / (time.perf_counter() - start)


def act_times(name: str, world: World, steps: int) -> tuple[float, float]:
    """(mean, max) seconds of one act call of planner ``name`` (or the region selector)."""
    world.reset(np.arange(world.num_missions))
    times = []
    if name == "selector":
        config = SelectorConfig(coverage_measure="imaged")
        rng = np.random.default_rng(1)
        for _ in range(steps):
            world.step(rng.integers(0, 4, world.num_missions))
            start = time.perf_counter()
            world.select_regions(config)
            times.append(time.perf_counter() - start)
        return float(np.mean(times)), float(np.max(times))
    policy = make_policy(name)
    policy.reset(world)
    for _ in range(steps):
        start = time.perf_counter()
        actions = policy.act(world)
        times.append(time.perf_counter() - start)
        world.step(actions)
    return float(np.mean(times)), float(np.max(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[180, 360, 720, 1440])
    parser.add_argument("--missions", type=int, default=4)
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    numba.set_num_threads(1)
    load_before = os.getloadavg()[0]
    config = WorldConfig(budget_steps=args.steps + 10)
    small = [random_map(60, 60, seed=0)]
    world_rate(World(small, args.missions, config), 5)  # warm-up: compile the kernels
    for name in (*PLANNERS, "selector"):
        act_times(name, World(small, args.missions, config), 5)
    rows: dict[int, dict[str, float]] = {}
    for side in args.sides:
        maps = [random_map(side, side, seed=s) for s in range(2)]
        world = World(maps, args.missions, config)
        per_mission = sum(getattr(world, k).nbytes for k in PER_MISSION) / args.missions
        row = {
            "world_env_steps_per_s": world_rate(world, args.steps),
            "bytes_per_mission": per_mission,
            "map_stack_bytes": world.truth.nbytes + world.detector.nbytes,
        }
        rate = row["world_env_steps_per_s"]
        print(f"side {side}: world {rate:,.0f} env-steps/s (B={args.missions})")
        print(f"side {side}: {per_mission / 2**20:.1f} MiB per mission")
        for name in (*PLANNERS, "selector"):
            mean, worst = act_times(name, world, args.steps)
            row[f"{name}_mean_s"], row[f"{name}_max_s"] = mean, worst
            print(
                f"side {side}: {name} {mean * 1e3:.2f} ms per step (longest {worst * 1e3:.1f} ms)"
            )
        rows[side] = row
    record = {
        **machine_stamp(load_before),
        "missions": args.missions,
        "steps": args.steps,
        "sides": rows,
    }
    write_json(Path(__file__).parent / "results" / "big_maps.json", record)


if __name__ == "__main__":
    main()
