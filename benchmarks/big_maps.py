"""World steps/s, memory per mission and each planner's time per step as the map grows.

For map sides 180, 360, 720 and 1440 (random maps from :func:`aoisearch.testing.random_map`):

- the world's env-steps/s at B = ``--missions`` (``World.step`` + ``World.observe``, random
  actions, after a warm-up), and its per-mission state in bytes (the per-cell arrays
  ``seen``, ``visits`` and ``known`` plus the rest; the shared map stack is listed apart);
- for ``greedy``, ``rde``, ``frontier`` and the adaptive controller's region selector
  (``World.select_regions``): the mean and the longest time of one ``act`` (one selector
  call) over ``--steps`` steps — a planner that rescans the map grows with the side squared —
  and the bytes of its own per-mission state (its NumPy arrays / B).

Times are the CPU time of the one thread that runs everything (Numba on one thread), so they
hold on a loaded machine; ``--clock wall`` times wall-clock instead. Prints one line per figure,
then the table, and writes ``benchmarks/results/big_maps.json``
stamped with the git revision and the load average.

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
CLOCK = time.thread_time
"""The clock of every figure: this thread's CPU time (Numba runs on one thread here), so the
figures hold on a shared, loaded machine; ``--clock wall`` for wall time."""
PER_MISSION = (
    "seen", "visits", "known", "hist_aoi", "hist_flown", "hist_imaged", "region_flown",
    "region_imaged", "region_aoi_seen",
)  # fmt: skip


def world_rate(world: World, steps: int) -> float:
    """Env-steps/s of step + observe with random actions."""
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 4, (steps, world.num_missions))
    world.reset(np.arange(world.num_missions))
    start = CLOCK()
    for row in actions:
        world.step(row)
        world.observe()
    return actions.size / (CLOCK() - start)


def state_bytes(policy: object, missions: int) -> float:
    """Bytes of the NumPy arrays a planner keeps, per mission."""
    arrays = [v for v in vars(policy).values() if isinstance(v, np.ndarray)]
    return sum(a.nbytes for a in arrays) / missions


def act_times(name: str, world: World, steps: int) -> tuple[float, float, float]:
    """(mean, max) seconds of one act call of planner ``name`` (or the region selector), and
    the bytes of the planner's own state per mission."""
    world.reset(np.arange(world.num_missions))
    times = []
    if name == "selector":
        config = SelectorConfig(coverage_measure="imaged")
        rng = np.random.default_rng(1)
        for _ in range(steps):
            world.step(rng.integers(0, 4, world.num_missions))
            start = CLOCK()
            world.select_regions(config)
            times.append(CLOCK() - start)
        return float(np.mean(times)), float(np.max(times)), 0.0
    policy = make_policy(name)
    policy.reset(world)
    for _ in range(steps):
        start = CLOCK()
        actions = policy.act(world)
        times.append(CLOCK() - start)
        world.step(actions)
    return float(np.mean(times)), float(np.max(times)), state_bytes(policy, world.num_missions)


def print_table(rows: dict[int, dict[str, float]], missions: int, names: list[str]) -> None:
    """The figures as one Markdown table (sides as rows)."""
    head = ["side", f"world env-steps/s (B={missions})", "world MiB/mission"]
    planners = [n for n in names if n in PLANNERS]
    head += [f"{n} ms/step (max)" for n in names] + [f"{n} MiB" for n in planners]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for side, row in rows.items():
        cells = [str(side), f"{row['world_env_steps_per_s']:,.0f}"]
        cells.append(f"{row['bytes_per_mission'] / 2**20:.1f}")
        for n in names:
            cells.append(f"{row[f'{n}_mean_s'] * 1e3:.2f} ({row[f'{n}_max_s'] * 1e3:.1f})")
        cells += [f"{row[f'{n}_bytes_per_mission'] / 2**20:.1f}" for n in planners]
        print("| " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[180, 360, 720, 1440])
    parser.add_argument("--missions", type=int, default=4)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu")
    parser.add_argument("--planners", nargs="+", default=[*PLANNERS, "selector"])
    args = parser.parse_args()
    global CLOCK
    CLOCK = time.thread_time if args.clock == "cpu" else time.perf_counter
    numba.set_num_threads(1)
    load_before = os.getloadavg()[0]
    config = WorldConfig(budget_steps=args.steps + 10)
    small = [random_map(60, 60, seed=s) for s in range(2)]  # as many maps as below
    world_rate(World(small, args.missions, config), 5)  # warm-up: compile the kernels
    for name in args.planners:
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
        for name in args.planners:
            mean, worst, nbytes = act_times(name, world, args.steps)
            row[f"{name}_mean_s"], row[f"{name}_max_s"] = mean, worst
            row[f"{name}_bytes_per_mission"] = nbytes
            print(
                f"side {side}: {name} {mean * 1e3:.2f} ms per step (longest {worst * 1e3:.1f} ms"
                f", state {nbytes / 2**20:.1f} MiB per mission)"
            )
        rows[side] = row
    print_table(rows, args.missions, args.planners)
    record = {
        **machine_stamp(load_before),
        "missions": args.missions,
        "steps": args.steps,
        "clock": args.clock,
        "sides": rows,
    }
    write_json(Path(__file__).parent / "results" / "big_maps.json", record)


if __name__ == "__main__":
    main()
