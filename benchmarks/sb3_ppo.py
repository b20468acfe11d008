"""PPO training steps/s through the native SB3 adapter against make_vec_env of single envs.

For each task (Navigate, Exploit, Mission), SB3's PPO learns for ``--steps`` environment steps
on ``--envs`` missions twice: through :class:`aoisearch.envs.sb3.Sb3VecEnv` over the native
vector environment (one batched world), and through ``make_vec_env`` of the registered single
environments (SB3's ``DummyVecEnv``: ``--envs`` worlds of one mission, stepped in a loop). It also
times the bare ``VecEnv.step`` of each with random actions (no learning), which is what the
adapter changes. A warm-up run first keeps Numba compilation (the one-call steps' too) out of
the timings; torch and Numba run on one thread. Prints one line per figure and writes
``benchmarks/results/sb3_ppo.json`` stamped with the git revision and the load average.

Run: ``.venv/bin/python benchmarks/sb3_ppo.py [--envs 16] [--steps 8192]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

import aoisearch  # noqa: F401  (registers the ids)
from _common import machine_stamp, write_json
from aoisearch.envs.config import ExploitEnvConfig, MissionEnvConfig, NavigateEnvConfig
from aoisearch.envs.exploit import ExploitVectorEnv
from aoisearch.envs.mission import MissionVectorEnv
from aoisearch.envs.navigate import NavigateVectorEnv
from aoisearch.envs.sb3 import Sb3VecEnv
from aoisearch.envs.single import FUSE_AFTER_STEPS
from aoisearch.scenario import load_maps
from aoisearch.sim import WorldConfig

WORLD = WorldConfig(budget_steps=1000, record_history=False)
TASKS = {
    "Navigate": ("aoisearch/Navigate-v0", NavigateVectorEnv, NavigateEnvConfig(world=WORLD)),
    "Exploit": ("aoisearch/Exploit-v0", ExploitVectorEnv, ExploitEnvConfig(world=WORLD)),
    "Mission": ("aoisearch/Mission-v0", MissionVectorEnv, MissionEnvConfig(world=WORLD)),
}


def build(kind: str, task: str, envs: int, maps: list) -> VecEnv:
    """The SB3 VecEnv of ``task``: 'native' (the adapter) or 'single' (make_vec_env)."""
    env_id, vector_cls, config = TASKS[task]
    if kind == "native":
        return Sb3VecEnv(vector_cls(envs, config, maps=maps), seed=0)
    return make_vec_env(env_id, n_envs=envs, seed=0, env_kwargs={"config": config, "maps": maps})


def step_rate(venv: VecEnv, steps: int) -> float:
    """Env-steps/s of ``venv.step`` with random actions."""
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 5, (max(1, steps // venv.num_envs), venv.num_envs))
    venv.reset()
    start = time.perf_counter()
    for row in actions:
        venv.step(row)
    return actions.size / (time.perf_counter() - start)


def ppo_rate(venv: VecEnv, steps: int) -> float:
    """Env-steps/s of ``PPO.learn`` (rollouts + updates)."""
    model = PPO(
        "MultiInputPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, seed=0, device="cpu"
    )
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return model.num_timesteps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=8192)
    args = parser.parse_args()
    torch.set_num_threads(1)
    numba.set_num_threads(1)
    maps = list(load_maps("paper", count=8))
    results: dict[str, dict[str, float]] = {}
    load_before = os.getloadavg()[0]
    for task in TASKS:
        for kind in ("native", "single"):
            # warm-up: Numba's compilation, and past the steps an env takes before its one-call
            # step (envs/single.py: FUSE_AFTER_STEPS env-steps, each single env its own)
            warm = args.envs * (FUSE_AFTER_STEPS + 4)
            step_rate(build(kind, task, args.envs, maps), warm)
            rates = {
                "vecenv_step": step_rate(build(kind, task, args.envs, maps), args.steps),
                "ppo_learn": ppo_rate(build(kind, task, args.envs, maps), args.steps),
            }
            results[f"{task}/{kind}"] = rates
            for what, rate in rates.items():
                print(f"{task} {kind:6s} {what:11s} B={args.envs}: {rate:,.0f} steps/s")
        native, single = results[f"{task}/native"], results[f"{task}/single"]
        step_ratio = native["vecenv_step"] / single["vecenv_step"]
        ppo_ratio = native["ppo_learn"] / single["ppo_learn"]
        print(f"{task} native / make_vec_env: step x{step_ratio:.1f}, PPO x{ppo_ratio:.2f}")
    record = {
        **machine_stamp(load_before),
        "envs": args.envs,
        "steps": args.steps,
        "results": results,
    }
    write_json(Path(__file__).parent / "results" / "sb3_ppo.json", record)


if __name__ == "__main__":
    main()
