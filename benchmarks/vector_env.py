"""Env-steps per second of the native vector environments against the raw batched world.

The raw world does ``World.step`` + ``World.observe`` (its observations stay in its buffers); a
vector environment also computes rewards, ends, autoresets and infos, and hands out fresh
observation arrays (or, with ``copy=False`` -- Gymnasium's ``SyncVectorEnv`` convention -- its
own read-only buffers where nothing changes them). All run the same random actions on the same
180 x 180 maps, for B = 1, 64, 1024, after a warm-up so Numba compilation is not counted; the
measurements are interleaved in short chunks and the median chunk rate of each is kept (the
machine may be shared: the load average is recorded). ``--batched`` times every env a second
time through its task's batched methods, the one compiled call of a step
(:mod:`aoisearch.envs.single`) off, in the same interleaving: what that call buys.
Prints a table and writes ``benchmarks/results/vector_env.json`` stamped with the git revision.

Run: ``.venv/bin/python benchmarks/vector_env.py [--seconds S] [--threads N] [--batched]``
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np

from _common import revision, write_json
from aoisearch.envs.config import ExploitEnvConfig, MissionEnvConfig, NavigateEnvConfig
from aoisearch.envs.exploit import ExploitVectorEnv
from aoisearch.envs.mission import MissionVectorEnv
from aoisearch.envs.navigate import NavigateVectorEnv
from aoisearch.envs.single import FUSE_AFTER_STEPS
from aoisearch.scenario import load_maps
from aoisearch.sim import World, WorldConfig

BATCHES = (1, 64, 1024)
TARGET = 0.9  # the vector env should keep at least 90 % of the raw world's rate at B = 1024


def _chunk_rate(step: Callable[[np.ndarray], object], actions: np.ndarray) -> float:
    """Env-steps/s of one pass over ``actions``."""
    start = time.perf_counter()
    for row in actions:
        step(row)
    return actions.size / (time.perf_counter() - start)


def _rates(
    steppers: dict[str, Callable], actions: np.ndarray, seconds: float
) -> dict[str, list[float]]:
    """Chunk rates of every stepper, interleaved chunk by chunk for ``seconds`` in all.

    Interleaving short chunks exposes every stepper to the same load on a shared machine; the
    median chunk rate is then robust to bursts of other work.
    """
    rates: dict[str, list[float]] = {name: [] for name in steppers}
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or not all(rates.values()):
        for name, step in steppers.items():
            rates[name].append(_chunk_rate(step, actions))
    return rates


def _steppers(maps: list, batch: int, world: WorldConfig, batched: bool) -> dict[str, Callable]:
    raw = World(maps, batch, world)
    raw.reset(np.arange(batch))

    def raw_step(actions: np.ndarray) -> None:
        raw.step(actions)
        raw.observe()

    envs = {}
    for copy in (True, False):
        tag = "" if copy else " copy=False"
        envs.update(
            {
                f"Navigate-v1{tag}": NavigateVectorEnv(
                    batch, NavigateEnvConfig(world=world), maps=maps, copy=copy
                ),
                f"Exploit-v1{tag}": ExploitVectorEnv(
                    batch, ExploitEnvConfig(world=world), maps=maps, copy=copy
                ),
                f"Mission-v1{tag}": MissionVectorEnv(
                    batch, MissionEnvConfig(world=world), maps=maps, copy=copy
                ),
            }
        )
    if batched:  # each env again through its task's batched methods (the one-call step off)
        for name in list(envs):
            env = envs[f"{name} batched"] = type(envs[name])(
                batch, envs[name].task.config, maps=maps, copy=envs[name].copy
            )
            env._batch = None
    steppers: dict[str, Callable] = {"raw world": raw_step}
    for name, env in envs.items():
        env.reset(seed=0)
        steppers[name] = env.step
    return steppers


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per stepper and B")
    parser.add_argument("--threads", type=int, default=0, help="Numba threads (0: default)")
    parser.add_argument(
        "--batched",
        action="store_true",
        help="also time each env through its task's batched methods (the one-call step off)",
    )
    args = parser.parse_args()
    if args.threads > 0:
        numba.set_num_threads(args.threads)
    maps = load_maps("paper", count=8, seed=0)
    world = WorldConfig()  # the paper's defaults: 18,000-step budget, history recorded
    rng = np.random.default_rng(0)
    rows = []
    for batch in BATCHES:
        steppers = _steppers(maps, batch, world, args.batched)
        actions = rng.integers(0, 5, size=(max(10, 2_000 // batch), batch))
        # warm-up: compile or load the cached kernels, and past the env-steps an env takes
        # before its one-call step (envs/single.py)
        warm = rng.integers(0, 5, size=(FUSE_AFTER_STEPS // batch + 5, batch))
        for step in steppers.values():
            for row in warm:
                step(row)
        rates = _rates(steppers, actions, args.seconds * len(steppers))
        median = {name: float(np.median(r)) for name, r in rates.items()}
        for name, rate in median.items():
            rows.append(
                {
                    "batch": batch,
                    "stepper": name,
                    "rate": rate,
                    "vs_raw": rate / median["raw world"],
                    "chunks": len(rates[name]),
                }
            )
        del steppers
    print(f"{'B':>6} {'stepper':>30} {'env-steps/s':>14} {'vs raw':>8}")
    for row in rows:
        print(f"{row['batch']:>6} {row['stepper']:>30} {row['rate']:>14,.0f} {row['vs_raw']:>8.2f}")
    out = Path(__file__).parent / "results" / "vector_env.json"
    out.parent.mkdir(exist_ok=True)
    record = {
        "revision": revision(),
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "seconds": args.seconds,
        "numba_threads": numba.get_num_threads(),
        "load_average": os.getloadavg(),
        "batched": args.batched,
        "target_vs_raw_at_1024": TARGET,
        "results": rows,
    }
    write_json(out, record)
    for row in rows:
        if row["batch"] == 1024 and row["stepper"] != "raw world":
            verdict = "meets" if row["vs_raw"] >= TARGET else "misses"
            print(
                f"B=1024 {row['stepper']}: {row['vs_raw']:.0%} of the raw world "
                f"({verdict} the {TARGET:.0%} target)"
            )


if __name__ == "__main__":
    main()
