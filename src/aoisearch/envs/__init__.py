"""Gymnasium environments over the batched world: navigation, exploitation, the whole mission.

- ``aoisearch/Navigate-v1``: :class:`NavigateEnv`, :class:`NavigateVectorEnv`,
  :class:`NavigateEnvConfig` (target-directed navigation, pi_n's task);
- ``aoisearch/Exploit-v1``: :class:`ExploitEnv`, :class:`ExploitVectorEnv`,
  :class:`ExploitEnvConfig` (AoI exploitation, pi_r's task);
- ``aoisearch/Mission-v1``: :class:`MissionEnv`, :class:`MissionVectorEnv`,
  :class:`MissionEnvConfig` (the whole search; reward = AoI coverage gained).

PettingZoo parallel environments of the same tasks with K drones sharing one mission
(:mod:`aoisearch.envs.parallel`): :class:`NavigateParallelEnv`, :class:`ExploitParallelEnv`,
:class:`MissionParallelEnv`, or ``parallel_env("mission", drones=K)``.

:class:`HistoryStack` / :class:`HistoryStackVector` stack the last 5 observations (the paper's
[5, 31] and [5, 625] inputs).

Names are imported lazily so that ``import aoisearch`` (which registers the ids) stays light.
"""

from __future__ import annotations

from aoisearch.lazy import lazy_exports

_EXPORTS = {
    "AblationConfig": "aoisearch.envs.config",
    "ExploitEnvConfig": "aoisearch.envs.config",
    "MapSourceConfig": "aoisearch.envs.config",
    "MissionEnvConfig": "aoisearch.envs.config",
    "NavigateEnvConfig": "aoisearch.envs.config",
    "StartConfig": "aoisearch.envs.config",
    "ExploitRewardConfig": "aoisearch.envs.rewards",
    "NavigateRewardConfig": "aoisearch.envs.rewards",
    "LegReward": "aoisearch.envs.rewards",
    "Shaping": "aoisearch.envs.rewards",
    "NavigateEnv": "aoisearch.envs.navigate",
    "NavigateVectorEnv": "aoisearch.envs.navigate",
    "NavigateTask": "aoisearch.envs.navigate",
    "ExploitEnv": "aoisearch.envs.exploit",
    "ExploitVectorEnv": "aoisearch.envs.exploit",
    "ExploitTask": "aoisearch.envs.exploit",
    "MissionEnv": "aoisearch.envs.mission",
    "MissionVectorEnv": "aoisearch.envs.mission",
    "MissionTask": "aoisearch.envs.mission",
    "HistoryStack": "aoisearch.envs.history",
    "HistoryStackVector": "aoisearch.envs.history",
    "ENV_IDS": "aoisearch.envs.registration",
    "NavigateParallelEnv": "aoisearch.envs.parallel",
    "ExploitParallelEnv": "aoisearch.envs.parallel",
    "MissionParallelEnv": "aoisearch.envs.parallel",
    "parallel_env": "aoisearch.envs.parallel",
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
