"""Training presets: the algorithm's, the environment's and the run's configuration together.

Two presets per sub-policy, ``paper`` (the paper's hyper-parameters and the authors' reward
constants) and ``fast`` (tuned to train well on a CPU in minutes; the default). Each is also a
TOML file in ``configs/agents/`` (``navigate_fast.toml``, ...) with tables ``[ddqn]`` or
``[a2c]``, ``[env]`` and ``[run]``; ``--config FILE`` loads such a file instead.

What ``fast`` changes, and why (measured; see the agents' report):

- navigation: 64 missions at once, one update per vector step on 10-step windows (burn-in 2),
  5-step double-DQN targets, gamma 0.97, a linear epsilon schedule over 250k steps; the map input
  centred on the drone (``NetworkConfig.center_on_drone``); a reward per cell of progress towards
  T_L (:class:`aoisearch.envs.rewards.Shaping`) and random targets for half of the legs
  (:mod:`aoisearch.training.wrappers.random_targets`); R_n with a new AoI cell worth 60 p (not
  100 p) and the region 1000 (not 100). With the paper's setting the greedy policy hunted AoI and
  missed its region within kappa_1 in about 40 % of the legs, and it could not tell a T_L it had
  passed from the way to the region.
- exploitation: 16 missions, 8-step rollouts, GAE (gamma 0.95, lambda 0.9), normalised
  advantages, Adam 2.5e-4 on a shared trunk, the centred map; the first 400k steps imitate the
  edge-follower heuristic (:func:`aoisearch.training.references.edge_follower_actions`), then A2C;
  R_e with a new AoI cell flown over worth 50 p (not 400 p) plus 200 per unit of detector mass
  newly imaged and 10 per newly imaged cell of the region, because pi_r is judged by the AoI it
  images. From scratch, A2C stayed at the level of a random walk within the time budget.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aoisearch.agents.algorithms.a2c import A2C_PRESETS, A2CConfig
from aoisearch.agents.algorithms.ddqn import DDQN_PRESETS, DDQNConfig
from aoisearch.config import load_toml
from aoisearch.envs.config import ExploitEnvConfig, NavigateEnvConfig, StartConfig
from aoisearch.envs.rewards import ExploitRewardConfig, NavigateRewardConfig
from aoisearch.errors import ConfigError
from aoisearch.training.driver import RunConfig

PRESET_NAMES = ("fast", "paper")
TASKS = ("navigate", "exploit")
CONFIG_DIR = Path(__file__).resolve().parents[3] / "configs" / "agents"


@dataclass(frozen=True, kw_only=True)
class NavigatePreset:
    """Everything ``aoisearch train navigate`` needs."""

    ddqn: DDQNConfig = field(default_factory=DDQNConfig)
    """The recurrent double DQN."""
    env: NavigateEnvConfig = field(default_factory=NavigateEnvConfig)
    """Navigate-v0 (rewards, warm-up, kappa_1)."""
    run: RunConfig = field(default_factory=RunConfig)
    """Steps, maps, evaluation and checkpoint periods."""


@dataclass(frozen=True, kw_only=True)
class ExploitPreset:
    """Everything ``aoisearch train exploit`` needs."""

    a2c: A2CConfig = field(default_factory=A2CConfig)
    """The recurrent A2C."""
    env: ExploitEnvConfig = field(default_factory=ExploitEnvConfig)
    """Exploit-v0 (rewards, kappa_2, step limit)."""
    run: RunConfig = field(default_factory=RunConfig)
    """Steps, maps, evaluation and checkpoint periods."""


_NAV_START = StartConfig(carry_knowledge=True, warmup_max_steps=1000)

Preset = NavigatePreset | ExploitPreset
"""A training preset of either task."""

NAVIGATE_PRESETS: dict[str, NavigatePreset] = {
    "paper": NavigatePreset(
        ddqn=DDQN_PRESETS["paper"],
        env=NavigateEnvConfig(start=_NAV_START),
        run=RunConfig(steps=300_000, round_steps=50_000, eval_episodes=64),
    ),
    "fast": NavigatePreset(
        ddqn=DDQN_PRESETS["fast"],
        env=NavigateEnvConfig(
            start=_NAV_START,
            reward=NavigateRewardConfig(aoi_scale=60.0, region_bonus=1000.0),
        ),
        run=RunConfig(steps=400_000, round_steps=100_000, eval_episodes=64),
    ),
}

EXPLOIT_PRESETS: dict[str, ExploitPreset] = {
    "paper": ExploitPreset(
        a2c=A2C_PRESETS["paper"],
        env=ExploitEnvConfig(),
        run=RunConfig(steps=300_000, round_steps=50_000, eval_episodes=64),
    ),
    "fast": ExploitPreset(
        a2c=A2C_PRESETS["fast"],
        env=ExploitEnvConfig(reward=ExploitRewardConfig(aoi_scale=50.0)),
        run=RunConfig(steps=1_200_000, round_steps=200_000, eval_episodes=64),
    ),
}


def get_preset(task: str, name: str) -> NavigatePreset | ExploitPreset:
    """The built-in preset ``name`` of ``task`` ('navigate' or 'exploit')."""
    table: dict[str, Mapping[str, Preset]] = {
        "navigate": NAVIGATE_PRESETS,
        "exploit": EXPLOIT_PRESETS,
    }
    if task not in table:
        raise ConfigError(f"unknown task {task!r}; choose one of {', '.join(TASKS)}")
    if name not in table[task]:
        raise ConfigError(
            f"unknown preset {name!r} for {task}; choose one of {', '.join(PRESET_NAMES)} or "
            "pass a TOML file with --config"
        )
    return table[task][name]


def load_preset_file(task: str, path: str | Path) -> NavigatePreset | ExploitPreset:
    """A preset from a TOML file with the tables of a :class:`NavigatePreset` / ExploitPreset."""
    if task == "navigate":
        return load_toml(NavigatePreset, path)
    return load_toml(ExploitPreset, path)


def preset_to_toml(preset: NavigatePreset | ExploitPreset) -> str:
    """The TOML text of a preset (round-trips through :func:`load_preset_file`)."""
    return _emit(dataclasses.asdict(preset), [])


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise ConfigError(f"cannot write {v!r} to TOML")


def _emit(data: dict[str, Any], prefix: list[str]) -> str:
    scalars = [f"{k} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    parts = []
    if scalars:
        if prefix:
            parts.append(f"[{'.'.join(prefix)}]")
        parts.extend(scalars)
        parts.append("")
    for k, v in data.items():
        if isinstance(v, dict):
            parts.append(_emit(v, [*prefix, k]))
    return "\n".join(parts)
