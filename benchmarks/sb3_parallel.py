"""Parameter-shared PPO steps/s through the PettingZoo adapter (``Sb3ParallelVecEnv``), K = 2 and 4.

For K drones per mission, ``--slots`` / K parallel Navigate missions (paper maps) make one SB3
VecEnv of ``--slots`` slots (:mod:`aoisearch.envs.sb3_parallel`); sb3-contrib's MaskablePPO and
SB3's PPO learn for ``--steps`` slot-steps each. It also times the bare ``VecEnv.step`` with random
allowed actions (no learning) against the bare parallel envs under the same policy (the adapter's
own cost), and counts the placeholder share (slot-steps of drones already done while their mission
goes on). Rates are per slot-step (one drone's step, a placeholder included) in CPU seconds of this
process (the machine is shared; wall time is printed beside); a warm-up keeps Numba compilation
out; torch and Numba run on one thread. Writes ``benchmarks/results/sb3_parallel.json`` stamped
with the git revision and the load.

Run: ``.venv/bin/python benchmarks/sb3_parallel.py [--slots 16] [--steps 8192]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO

from _common import machine_stamp, write_json
from aoisearch.envs.config import NavigateEnvConfig
from aoisearch.envs.sb3_parallel import PLACEHOLDER_INFO, Sb3ParallelVecEnv, parallel_vec_env
from aoisearch.scenario import load_maps
from aoisearch.sim import WorldConfig

CONFIG = NavigateEnvConfig(world=WorldConfig(budget_steps=1000, record_history=False))
ALGOS = {"MaskablePPO": MaskablePPO, "PPO": PPO}


def build(drones: int, slots: int, maps: list) -> Sb3ParallelVecEnv:
    """slots / K Navigate missions of K drones as one VecEnv."""
    if slots % drones:
        raise SystemExit(f"--slots must be a multiple of K = {drones}; got {slots}")
    return parallel_vec_env(
        "navigate", num_envs=slots // drones, seed=0, config=CONFIG, maps=maps, drones=drones
    )


def step_rate(venv: Sb3ParallelVecEnv, steps: int) -> dict[str, float]:
    """Slot-steps per CPU second and per wall second of ``venv.step``, random allowed actions."""
    rng = np.random.default_rng(0)
    venv.reset()
    rounds, placeholders = max(1, steps // venv.num_envs), 0
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(rounds):
        masks = venv.action_masks()
        actions = np.argmax(rng.random(masks.shape) * masks, axis=1)  # a random allowed move
        _, _, _, infos = venv.step(actions)
        placeholders += sum(PLACEHOLDER_INFO in info for info in infos)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    n = rounds * venv.num_envs
    return {"cpu": n / cpu, "wall": n / wall, "placeholder_share": placeholders / n}


def parallel_rate(venv: Sb3ParallelVecEnv, steps: int) -> dict[str, float]:
    """Drone-steps per CPU / wall second of the bare parallel envs under the same policy (the
    reference for the adapter's own cost)."""
    rng = np.random.default_rng(0)
    envs = venv.envs
    infos = [env.reset(seed=m)[1] for m, env in enumerate(envs)]
    rounds, n = max(1, steps // venv.num_envs), 0
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(rounds):
        for m, env in enumerate(envs):
            if not env.agents:
                infos[m] = env.reset()[1]
            masks = np.stack([infos[m][a]["action_mask"] for a in env.agents])
            moves = np.argmax(rng.random(masks.shape) * masks, axis=1)
            n += len(env.agents)
            infos[m] = env.step(dict(zip(env.agents, moves.tolist(), strict=True)))[4]
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    return {"cpu": n / cpu, "wall": n / wall}


def learn_rate(algo: str, venv: Sb3ParallelVecEnv, steps: int) -> dict[str, float]:
    """Slot-steps per CPU second and per wall second of ``learn`` (rollouts + updates)."""
    model = ALGOS[algo](
        "MultiInputPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, seed=0, device="cpu"
    )
    cpu, wall = time.process_time(), time.perf_counter()
    model.learn(total_timesteps=steps)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    return {"cpu": model.num_timesteps / cpu, "wall": model.num_timesteps / wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slots", type=int, default=16)
    parser.add_argument("--steps", type=int, default=8192)
    parser.add_argument("--drones", type=int, nargs="+", default=[2, 4])
    args = parser.parse_args()
    torch.set_num_threads(1)
    numba.set_num_threads(1)
    maps = list(load_maps("paper", count=8))
    load_before = os.getloadavg()[0]
    step_rate(build(2, 2, maps), 64)  # warm-up (compile)
    results: dict[str, dict[str, float]] = {}
    for K in args.drones:
        rates = {
            "parallel_step": parallel_rate(build(K, args.slots, maps), args.steps),
            "vecenv_step": step_rate(build(K, args.slots, maps), args.steps),
        }
        for algo in ALGOS:
            rates[algo] = learn_rate(algo, build(K, args.slots, maps), args.steps)
        results[f"K={K}"] = rates
        for what, rate in rates.items():
            extra = rate.get("placeholder_share")
            tail = "" if extra is None else f", placeholders {extra:.1%}"
            print(
                f"K={K} slots={args.slots} {what:12s}: {rate['cpu']:,.0f} slot-steps/CPU s "
                f"({rate['wall']:,.0f}/wall s){tail}"
            )
    record = {
        **machine_stamp(load_before),
        "task": "navigate",
        "slots": args.slots,
        "steps": args.steps,
        "results": results,
    }
    write_json(Path(__file__).parent / "results" / "sb3_parallel.json", record)


if __name__ == "__main__":
    main()
