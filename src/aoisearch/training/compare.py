"""Held-out measurement of the trained sub-policies against their scripted references.

``python -m aoisearch.training.compare [--weights DIR] [--maps paper] [--count 20] [--seed 0]``
(the 20 ``paper`` test maps by default, never used for training) prints and writes JSON of:

- **pi_n** against the straight line to the target region: success (the region reached within
  kappa_1), steps, and the ground-truth AoI mass imaged during the leg. Every episode is a new
  mission flown first by a persistent random walk (so the drone starts anywhere, over a partly
  explored map) and then given its target by the selector; both methods face the very same
  episodes (paired, same seeds).
- **pi_r** against ``random`` and a footprint-spaced sweep of the same region: the ground-truth AoI
  mass imaged within the step limit (500 steps, the kappa_2 rule off so that every method flies
  the full limit), from the same AoI start cells.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from aoisearch.envs.config import ExploitEnvConfig, NavigateEnvConfig, StartConfig
from aoisearch.envs.exploit import ExploitVectorEnv
from aoisearch.envs.navigate import NavigateVectorEnv
from aoisearch.policies.learned import LearnedSubPolicy, weights_dir
from aoisearch.sim import HandoverConfig
from aoisearch.sim.world import MapLike
from aoisearch.training.evaluate import run_episodes
from aoisearch.training.references import (
    random_actions,
    straight_line_actions,
    sweep_act_fn,
    world_act_fn,
)


def policy_act_fn(policy: LearnedSubPolicy, world: Any) -> Any:
    """A :class:`LearnedSubPolicy` as an act function of ``run_episodes`` (resets on starts)."""
    everyone = np.ones(world.num_missions, dtype=np.bool_)

    def act(state: Any, ego: Any, first: Any, carried: Any) -> tuple[np.ndarray, Any]:
        del state, ego
        starts = np.flatnonzero(first.numpy())
        if starts.size:
            policy.reset(starts)
        return policy(world, everyone), carried

    return act


def _summary(result: dict[str, Any]) -> dict[str, float]:
    pe = result["per_episode"]
    n = len(pe["aoi_mass"])
    return {
        "episodes": float(n),
        "success_rate": float(np.mean(pe["terminated"])),
        "steps_mean": float(np.mean(pe["length"])),
        "aoi_mass_mean": float(np.mean(pe["aoi_mass"])),
        "aoi_mass_std": float(np.std(pe["aoi_mass"])),
    }


def compare_navigation(
    navigator: LearnedSubPolicy,
    maps: Sequence[MapLike],
    *,
    episodes: int = 400,
    num_envs: int = 50,
    seed: int = 0,
    warmup_max_steps: int = 1000,
) -> dict[str, Any]:
    """pi_n vs the straight line on the same navigation legs (see the module docstring)."""
    config = NavigateEnvConfig(
        start=StartConfig(carry_knowledge=False, warmup_max_steps=warmup_max_steps)
    )
    out: dict[str, Any] = {}
    per: dict[str, Any] = {}
    for name in ("learned", "straight_line"):
        env = NavigateVectorEnv(num_envs, config, maps=maps)
        world = env.world
        act = (
            policy_act_fn(navigator, world)
            if name == "learned"
            else world_act_fn(world, straight_line_actions)
        )
        result = run_episodes(env, act, episodes, seed=seed, per_episode=True)
        out[name] = _summary(result)
        per[name] = result["per_episode"]
    gain = per["learned"]["aoi_mass"] - per["straight_line"]["aoi_mass"]
    out["paired_vs_straight_line"] = {
        "mean_difference": float(np.mean(gain)),
        "standard_error": float(gain.std(ddof=1) / np.sqrt(gain.size)),
        "learned_more_fraction": float(np.mean(gain > 0)),
        "learned_less_fraction": float(np.mean(gain < 0)),
    }
    out["kappa_1"] = config.handover.navigate_max_steps
    return out


def compare_exploitation(
    exploiter: LearnedSubPolicy,
    maps: Sequence[MapLike],
    *,
    episodes: int = 400,
    num_envs: int = 50,
    seed: int = 0,
) -> dict[str, Any]:
    """pi_r vs random vs the region sweep over the full step limit (see the module docstring)."""
    config = ExploitEnvConfig(handover=HandoverConfig(check_every=10**9))
    out: dict[str, Any] = {"step_limit": config.handover.exploit_max_steps}
    masses: dict[str, np.ndarray] = {}
    for name in ("learned", "random", "sweep"):
        env = ExploitVectorEnv(num_envs, config, maps=maps)
        world = env.world
        if name == "learned":
            act = policy_act_fn(exploiter, world)
        elif name == "random":
            act = world_act_fn(world, random_actions)
        else:
            act = sweep_act_fn(world)
        result = run_episodes(env, act, episodes, seed=seed, per_episode=True)
        out[name] = _summary(result)
        masses[name] = result["per_episode"]["aoi_mass"]
    for name in ("random", "sweep"):
        diff = masses["learned"] - masses[name]
        out[f"paired_vs_{name}"] = {
            "mean_difference": float(diff.mean()),
            "standard_error": float(diff.std(ddof=1) / np.sqrt(diff.size)),
            "learned_more_fraction": float(np.mean(diff > 0)),
        }
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Command line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--weights", default=str(weights_dir()), help="folder with the weights")
    parser.add_argument("--maps", default="paper", help="preset or folder (held-out maps)")
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="seed of the generated maps")
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--out", default=None, help="JSON file to write")
    args = parser.parse_args(argv)
    import numba

    torch.set_num_threads(1)
    numba.set_num_threads(1)
    from aoisearch.scenario import load_maps

    maps = list(load_maps(args.maps, count=args.count, seed=args.seed))
    weights = Path(args.weights)
    t0 = time.perf_counter()
    report: dict[str, Any] = {
        "maps": {"source": args.maps, "count": len(maps), "seed": args.seed},
        "navigate": compare_navigation(
            LearnedSubPolicy.load(weights / "navigate", task="navigate"), maps,
            episodes=args.episodes,
        ),
        "exploit": compare_exploitation(
            LearnedSubPolicy.load(weights / "exploit", task="exploit"), maps,
            episodes=args.episodes,
        ),
    }  # fmt: skip
    report["seconds"] = time.perf_counter() - t0
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    return report


if __name__ == "__main__":
    main()
