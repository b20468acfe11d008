"""PettingZoo ``ParallelEnv`` s of the three tasks: K drones searching one mission together.

Each environment is the task (:mod:`aoisearch.envs.navigate`, :mod:`~aoisearch.envs.exploit`,
:mod:`~aoisearch.envs.mission`) built over a :class:`~aoisearch.sim.fleet.FleetWorld` of one
mission of K drones (``drones=K``): the drones share the mission's map knowledge (the imaged
area, the allocentric map M, the per-region counts), each has its own cell, budget, visit counts,
leg and egocentric window. So an agent's observation and action spaces, its reward terms and its
leg rules are exactly the single-agent environment's, computed by the same code on the drone's
row; with K = 1 an agent sees the Gymnasium environment's observations, rewards and infos bit for
bit under the same seed.

Agents are ``drone_0`` .. ``drone_{K-1}``. All live drones act at once, one action each per
step; an agent whose episode ends (terminated or truncated by its task's rules) is removed from
:attr:`~TaskParallelEnv.agents` and its drone holds still (it spends no budget; the others fly
on and may still image around it). The episode ends when no agent is left. ``infos[agent]``
holds the single environment's info, ``action_mask`` included; :meth:`TaskParallelEnv.state`
is a global state for a centralised critic (the mission's coarse view and every drone).

What K drones change, task by task:

- Navigate: at reset every drone gets its own target region from the selector (paper Eq. 5) as
  it stands, in drone order, skipping the regions the drones before it chose (distinct regions
  while there are enough); a drone that reaches its region (or runs out of kappa_1 steps) is
  done while the others fly on. With carried knowledge the next reset gives every drone its
  next leg over the same mission. R_n's new-cell and revisit terms read the drone's own visit
  counts (its V, as observed).
- Exploit: every drone exploits the region it starts in (a distinct AoI cell each); R_e as
  R_n reads the drone's own visits, its end bonus the mission's imaged share of the region.
- Mission: a drone's reward is the AoI coverage it imaged first (a cell two drones image in one
  step counts for the lower-numbered one), so the drones' rewards sum to the mission's gain; the
  global view's known and imaged channels are the mission's, its flown channel the drone's.

A new mission starts all drones at once (:class:`~aoisearch.envs.fleet_start.FleetStarter`).
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from aoisearch.config import check_choice
from aoisearch.envs import kernels
from aoisearch.envs.config import ExploitEnvConfig, MissionEnvConfig, NavigateEnvConfig
from aoisearch.envs.exploit import ExploitTask
from aoisearch.envs.mission import MissionTask
from aoisearch.envs.navigate import OPTIONS as NAVIGATE_OPTIONS
from aoisearch.envs.navigate import NavigateTask
from aoisearch.envs.render import render_frame
from aoisearch.envs.task import START_OPTIONS, MapsArg, Task, as_config
from aoisearch.envs.task_env import RENDER_MODES
from aoisearch.errors import ConfigError
from aoisearch.sim import NUM_ACTIONS, Action
from aoisearch.sim.fleet import FleetWorld, check_drones

AgentObs = dict[str, np.ndarray]

STATE_BLOCK = 10
"""Side, in cells, of the blocks of :meth:`TaskParallelEnv.state` for Navigate and Exploit
(Mission's is its ``global_block``, whose default this is)."""


def agent_names(drones: int) -> list[str]:
    """``drone_0`` .. ``drone_{K-1}``."""
    return [f"drone_{k}" for k in range(drones)]


class TaskParallelEnv(ParallelEnv[str, AgentObs, int]):
    """A PettingZoo parallel environment that is a task over one mission of K drones.

    Args:
        task: the task, built over a FleetWorld of one mission (``num_missions=1``,
            ``drones=K``).
        options: the reset options the task accepts.
        render_mode: None or 'rgb_array' (the map, the imaged area, every drone's flown
            cells, target region, T_L and footprint).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 (PettingZoo declares it an attribute)
        "render_modes": list(RENDER_MODES),
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        task: Task,
        options: tuple[str, ...],
        render_mode: str | None = None,
        state_block: int = STATE_BLOCK,
    ) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        world = task.world
        if not isinstance(world, FleetWorld) or world.missions != 1:
            raise ConfigError("a parallel environment needs a task over one fleet mission")
        self.task, self.render_mode, self._options = task, render_mode, options
        K = world.drones
        self.possible_agents: list[str] = agent_names(K)
        self.agents: list[str] = []
        self._row = {agent: k for k, agent in enumerate(self.possible_agents)}
        # one space object per agent (PettingZoo seeds each agent's space on its own)
        self._observation_spaces = {
            a: copy.deepcopy(task.observation_space) for a in self.possible_agents
        }
        self._action_spaces = {a: spaces.Discrete(NUM_ACTIONS) for a in self.possible_agents}
        self._rows = np.arange(K, dtype=np.int64)
        self._alive = np.zeros(K, dtype=np.bool_)  # (K,) the drone's agent is in self.agents
        self._actions = np.full(K, int(Action.HOVER), dtype=np.int64)
        self._rng: np.random.Generator | None = None
        self._block = state_block
        self._inv_cells = kernels.block_inverse_cells(world.height, world.width, state_block)
        rows, cols = self._inv_cells.shape
        self._view = np.zeros((K, kernels.NUM_VIEW_CHANNELS, rows, cols), dtype=np.float32)
        self.state_space = spaces.Box(0.0, 1.0, (2 + 2 * K, rows, cols), dtype=np.float32)
        """Box of :meth:`state`."""

    @property
    def world(self) -> FleetWorld:
        """The world of one mission of K drones (row k is ``drone_k``)."""
        return self.task.world  # type: ignore[return-value]

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The single environment's observation space (one object per agent)."""
        return self._observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """``Discrete(5)``: :class:`aoisearch.sim.Action` (one object per agent)."""
        return self._action_spaces[self._check_agent(agent)]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, AgentObs], dict[str, dict[str, Any]]]:
        """Begin an episode with every drone; a seeded reset always starts a new mission.

        Unknown option keys are ignored with a warning (PettingZoo's API test passes one);
        the known ones are checked as the single environment checks them.
        """
        if seed is not None:
            self._rng = seeding.np_random(seed)[0]
        elif self._rng is None:
            self._rng = seeding.np_random()[0]
        K = self._rows.size
        seeded = np.full(K, seed is not None)
        self.task.reset_missions(self._rows, [self._rng] * K, seeded, self._known(options))
        self._alive[:] = True
        self.agents = list(self.possible_agents)
        return self._per_agent(self.task.observe()), self._per_agent(self._info())

    def step(self, actions: Mapping[str, Any]) -> tuple[
        dict[str, AgentObs],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:  # fmt: skip
        """One action per live agent (an int in [0, 5), :class:`aoisearch.sim.Action`).

        Actions of agents already done are ignored; the returned dicts hold the agents that
        were live before the step.
        """
        if not self.agents:
            raise ConfigError("the episode is over (no agent is left): call reset() first")
        if not isinstance(actions, Mapping):
            raise ConfigError(f"actions must be a dict agent -> action; got {type(actions)}")
        unknown = sorted(set(actions) - set(self.possible_agents))
        missing = [a for a in self.agents if a not in actions]
        if unknown or missing:
            raise ConfigError(
                f"actions must name every live agent ({', '.join(self.agents)}) and no other; "
                f"missing {missing}, unknown {unknown}"
            )
        acts = self._actions
        for agent in self.agents:
            action = actions[agent]
            fast = type(action) is int and 0 <= action < NUM_ACTIONS
            if not fast and not self._action_spaces[agent].contains(action):
                raise ConfigError(
                    f"the action of {agent} must be an int in [0, {NUM_ACTIONS}); got {action!r}"
                )
            acts[self._row[agent]] = int(action)
        live = self.agents
        reward, terminated, truncated = self.task.step(acts, np.flatnonzero(~self._alive))
        acts[:] = int(Action.HOVER)
        obs, info = self._per_agent(self.task.observe()), self._per_agent(self._info())
        rows = [self._row[a] for a in live]
        rewards = {a: float(reward[k]) for a, k in zip(live, rows, strict=True)}
        terms = {a: bool(terminated[k]) for a, k in zip(live, rows, strict=True)}
        truncs = {a: bool(truncated[k]) for a, k in zip(live, rows, strict=True)}
        self._alive[rows] = ~(terminated[rows] | truncated[rows])
        self.agents = [a for a in live if self._alive[self._row[a]]]
        return obs, rewards, terms, truncs, info

    def state(self) -> np.ndarray:
        """The mission's global state for a centralised critic: float32 (2 + 2K, rows, cols).

        Per block of ``k x k`` cells (``k`` = Mission-v1's ``global_block``, else
        :data:`STATE_BLOCK`): the known AoI mass and the imaged fraction of the mission (the
        channels of Mission-v1's global view), then each drone's flown fraction, then a one-hot
        of the block each drone stands in (drone order).
        """
        w, K = self.world, self._rows.size
        kernels.full_view(
            self._rows, self._block, w.seen, w.visits, w.known, self._inv_cells, self._view
        )
        out = np.zeros(self.state_space.shape, dtype=np.float32)
        out[0] = self._view[0, kernels.KNOWN]
        out[1] = self._view[0, kernels.IMAGED]
        out[2 : 2 + K] = self._view[:, kernels.FLOWN]
        out[2 + K + self._rows, w.pos[:, 0] // self._block, w.pos[:, 1] // self._block] = 1.0
        return np.clip(out, 0.0, 1.0, out=out)  # float32 sums of 1/cells may pass 1 by an ulp

    def action_masks(self) -> dict[str, np.ndarray]:
        """(5,) int8 per live agent: 1 for the moves onto a flyable cell (hover always); also
        in ``infos[agent]["action_mask"]`` (int8, as PettingZoo's tools sample with it)."""
        mask = self.world.action_mask().astype(np.int8)
        return {a: mask[self._row[a]] for a in self.agents}

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An (H*k, W*k, 3) uint8 image of the mission with every drone, or None."""
        if self.render_mode is None:
            return None
        return render_frame(self.world, 0, rows=self._rows)

    def close(self) -> None:
        """Nothing to release."""

    def _check_agent(self, agent: str) -> str:
        if agent not in self._row:
            raise ConfigError(f"unknown agent {agent!r}; agents: {', '.join(self.possible_agents)}")
        return agent

    def _known(self, options: Mapping[str, Any] | None) -> dict[str, Any] | None:
        if options is None or not isinstance(options, Mapping):
            return options  # type: ignore[return-value]  # the task refuses a non-mapping
        unknown = sorted(set(options) - set(self._options))
        if unknown:
            warnings.warn(
                f"reset ignores unknown option(s) {', '.join(unknown)}; known: "
                f"{', '.join(self._options)}",
                UserWarning,
                stacklevel=3,
            )
        return {key: value for key, value in options.items() if key in self._options}

    def _info(self) -> dict[str, np.ndarray]:
        info = self.task.info()
        # PettingZoo's tools sample with Discrete.sample(mask=...), which takes int8 masks
        info["action_mask"] = info["action_mask"].astype(np.int8)
        return info

    def _per_agent(self, batch: dict[str, np.ndarray]) -> dict[str, dict[str, Any]]:
        """{agent: {key: row of the agent}} for the live agents."""
        return {a: {key: value[self._row[a]] for key, value in batch.items()} for a in self.agents}


_ARGS = """
    Args:
        config: the single environment's configuration (or a dict of its fields).
        drones: K, the drones (agents) of the mission, in [1, 127].
        maps: the maps (or a preset name / directory; None: ``config.maps``).
        share_cells: drones may stand on one cell; False: a move onto another drone's cell is a
            hover (:class:`~aoisearch.sim.fleet.FleetWorld`).
        render_mode: None or 'rgb_array'.

    Raises:
        ConfigError: K outside [1, 127], or a map whose start box holds fewer flyable cells than
            drones.
"""

_NAVIGATE_DOC = """

    One Navigate-v1 leg per drone: the selector gives each drone its target region at reset (in
    drone order, a region no earlier drone chose); a drone is terminated in its region,
    truncated after kappa_1 steps or when its budget is spent. Observation, action, reward,
    info and configuration: :class:`aoisearch.envs.NavigateEnv` (per agent). Reset options:
    map_index, start ((K, 2) cells), new_mission, target_region (one, or one per drone).
"""


class NavigateParallelEnv(TaskParallelEnv):
    __doc__ = (
        "Target-directed navigation with K drones sharing one mission." + _NAVIGATE_DOC + _ARGS
    )

    metadata: dict[str, Any] = {**TaskParallelEnv.metadata, "name": "aoisearch_navigate_v1"}  # noqa: RUF012

    def __init__(
        self,
        config: NavigateEnvConfig | Mapping[str, Any] | None = None,
        *,
        drones: int = 2,
        maps: MapsArg = None,
        share_cells: bool = True,
        render_mode: str | None = None,
    ) -> None:
        config = as_config(NavigateEnvConfig, config)
        K = check_drones(drones)
        task = NavigateTask(config, maps, 1, drones=K, share_cells=share_cells)
        super().__init__(task, NAVIGATE_OPTIONS, render_mode)


_EXPLOIT_DOC = """

    One Exploit-v1 episode per drone: each exploits the region it starts in (by default a new
    mission on distinct AoI cells); the kappa_2 rule terminates, the step limit or the budget
    truncates a drone's episode. Observation, action, reward, info and configuration:
    :class:`aoisearch.envs.ExploitEnv` (per agent). Reset options: map_index, start ((K, 2)),
    new_mission.
"""


class ExploitParallelEnv(TaskParallelEnv):
    __doc__ = "AoI exploitation with K drones sharing one mission." + _EXPLOIT_DOC + _ARGS

    metadata: dict[str, Any] = {**TaskParallelEnv.metadata, "name": "aoisearch_exploit_v1"}  # noqa: RUF012

    def __init__(
        self,
        config: ExploitEnvConfig | Mapping[str, Any] | None = None,
        *,
        drones: int = 2,
        maps: MapsArg = None,
        share_cells: bool = True,
        render_mode: str | None = None,
    ) -> None:
        config = as_config(ExploitEnvConfig, config)
        K = check_drones(drones)
        task = ExploitTask(config, maps, 1, drones=K, share_cells=share_cells)
        super().__init__(task, START_OPTIONS, render_mode)


_MISSION_DOC = """

    The whole search: every drone flies until its budget is spent (terminated), or lands home
    with ``WorldConfig.return_home``. A drone's reward is the AoI coverage it imaged first, so
    the agents' rewards sum to the mission's coverage gain. Observation, action, info and
    configuration: :class:`aoisearch.envs.MissionEnv` (per agent; ``global`` holds the mission's
    known AoI and imaged fractions and the drone's own flown fraction). Reset options:
    map_index, start ((K, 2)), new_mission.
"""


class MissionParallelEnv(TaskParallelEnv):
    __doc__ = "The whole search mission with K drones." + _MISSION_DOC + _ARGS

    metadata: dict[str, Any] = {**TaskParallelEnv.metadata, "name": "aoisearch_mission_v1"}  # noqa: RUF012

    def __init__(
        self,
        config: MissionEnvConfig | Mapping[str, Any] | None = None,
        *,
        drones: int = 2,
        maps: MapsArg = None,
        share_cells: bool = True,
        render_mode: str | None = None,
    ) -> None:
        config = as_config(MissionEnvConfig, config)
        K = check_drones(drones)
        task = MissionTask(config, maps, 1, drones=K, share_cells=share_cells)
        super().__init__(task, START_OPTIONS, render_mode, config.global_block)


PARALLEL_ENVS: dict[str, type[TaskParallelEnv]] = {
    "navigate": NavigateParallelEnv,
    "exploit": ExploitParallelEnv,
    "mission": MissionParallelEnv,
}
"""Task name -> its parallel environment class (the tasks of ``aoisearch/*-v1``)."""


def parallel_env(task: str, **kwargs: Any) -> TaskParallelEnv:
    """The PettingZoo parallel environment of a task: ``parallel_env("mission", drones=4)``.

    Args:
        task: 'navigate', 'exploit' or 'mission'.
        **kwargs: the class's arguments (config, drones, maps, share_cells, render_mode).
    """
    check_choice("parallel_env", "task", task, tuple(PARALLEL_ENVS))
    return PARALLEL_ENVS[task](**kwargs)
