"""Wall time of 100 adaptive missions of 18,000 steps (issue target: at most 2 minutes).

Flies the ``adaptive`` method (shipped weights) over the 20 ``paper`` test maps x 5 seeds in one
batched world in this process, after a short warm-up so Numba compilation and torch start-up are
not counted; prints the wall time, the env-steps/s, the CPU time (what to compare on a loaded
machine) and the mission metrics (in full: a faster path must fly the same missions), and writes
``benchmarks/results/<method>_missions.json`` stamped with the git revision.

Run: ``.venv/bin/python benchmarks/adaptive_missions.py [--missions 100] [--steps 18000]
[--method viewplan]`` (``viewplan``'s target: at most 60 s).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from _common import revision, write_json
from aoisearch.policies import make_policy
from aoisearch.scenario import load_maps
from aoisearch.sim import World, WorldConfig


def fly(policy, world: World, seeds: np.ndarray) -> tuple[float, float]:
    """Fly every mission to the end of its budget; returns the wall and CPU seconds."""
    start, cpu = time.perf_counter(), time.process_time()
    world.reset(seeds)
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    return time.perf_counter() - start, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", type=int, default=100)
    parser.add_argument("--steps", type=int, default=18_000)
    parser.add_argument("--method", default="adaptive")
    args = parser.parse_args()
    torch.set_num_threads(1)  # tiny matrices: threads cost more than they give
    maps = load_maps("paper", count=20)
    seeds = np.arange(args.missions, dtype=np.int64)
    policy = make_policy(args.method)
    fly(policy, World(maps, args.missions, WorldConfig(budget_steps=50)), seeds)  # warm-up
    world = World(maps, args.missions, WorldConfig(budget_steps=args.steps))
    seconds, cpu_seconds = fly(policy, world, seeds)
    rate = args.missions * args.steps / seconds
    record = {
        "revision": revision(),
        "method": args.method,
        "missions": args.missions,
        "steps": args.steps,
        "seconds": seconds,
        "cpu_seconds": cpu_seconds,
        "env_steps_per_second": rate,
        "aoi_coverage": float(world.aoi_coverage.mean()),
        "flown_coverage": float(world.flown_coverage.mean()),
    }
    out = Path(__file__).parent / "results" / f"{args.method}_missions.json"
    out.parent.mkdir(exist_ok=True)
    write_json(out, record)
    print(
        f"{args.missions} {args.method} missions x {args.steps} steps: {seconds:.1f} s "
        f"({rate:,.0f} env-steps/s; CPU {cpu_seconds:.1f} s); AoI {record['aoi_coverage']!r}, "
        f"flown {record['flown_coverage']!r}"
    )


if __name__ == "__main__":
    main()
