"""Mission-steps per second of every baseline (world + policy) on 180 x 180 maps.

For each registered baseline and B = 1, 16, 64 missions, flies ``--steps`` steps from the start
after a warm-up mission (so Numba compilation is not counted) and reports mission-steps/s. The
planners' cost depends on the state of the mission (greedy plans more cheaply early on), so the
numbers are for the first ``--steps`` steps of a mission. Prints a table and writes
``benchmarks/results/baselines.json`` stamped with the git revision.

Run: ``.venv/bin/python benchmarks/baselines.py [--steps 2000] [--methods sweep,greedy]``
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from _common import revision, write_json
from aoisearch.errors import AoiSearchError
from aoisearch.policies import BUILTIN_POLICIES, make_policy
from aoisearch.scenario import generate_maps, get_preset
from aoisearch.sim import World, WorldConfig

BATCHES = (1, 16, 64)


def _fly(name: str, maps: list, batch: int, steps: int) -> float:
    """Seconds to fly ``steps`` steps of ``batch`` missions (policy and world together)."""
    world = World(maps, batch, WorldConfig(budget_steps=steps))
    world.reset(np.arange(batch))
    policy = make_policy(name)
    policy.reset(world)
    start = time.perf_counter()
    while not world.done.all():
        world.step(policy.act(world))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="steps per mission")
    parser.add_argument("--methods", default=",".join(BUILTIN_POLICIES), help="comma-separated")
    args = parser.parse_args()
    maps = generate_maps(get_preset("paper"), 8, seed=0)
    rows = []
    for name in args.methods.split(","):
        try:
            _fly(name, maps, 2, 50)  # warm-up: compile or load the cached kernels
        except AoiSearchError as exc:  # e.g. a learned method without its weights
            print(f"skipping {name}: {exc}")
            continue
        for batch in BATCHES:
            seconds = _fly(name, maps, batch, args.steps)
            rows.append({"method": name, "batch": batch, "rate": batch * args.steps / seconds})
    print(f"{'method':>10} {'B':>4} {'mission-steps/s':>16}")
    for row in rows:
        print(f"{row['method']:>10} {row['batch']:>4} {row['rate']:>16,.0f}")
    out = Path(__file__).parent / "results" / "baselines.json"
    out.parent.mkdir(exist_ok=True)
    record = {
        "revision": revision(),
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "steps": args.steps,
        "results": rows,
    }
    write_json(out, record)


if __name__ == "__main__":
    main()
