"""``aoisearch/Navigate-v1``: target-directed navigation, the task of pi_n (BRIEF §3)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from aoisearch.envs.config import NavigateEnvConfig
from aoisearch.envs.fleet_start import build_leg_task, select_regions
from aoisearch.envs.observations import ego_space, observe_fresh, state_space
from aoisearch.envs.rewards import Shaping
from aoisearch.envs.single import FusedLegTask, leg_step
from aoisearch.envs.task import (
    START_OPTIONS,
    MapsArg,
    as_config,
    check_options,
    leg_info,
    step_world,
)
from aoisearch.envs.task_env import TaskEnv, TaskVectorEnv
from aoisearch.errors import ConfigError
from aoisearch.sim.handover import Phase
from aoisearch.types import BoolArray, Float64Array, IntArray

OPTIONS = (*START_OPTIONS, "target_region")


class NavigateTask(FusedLegTask):
    """The batched navigation task (see :class:`NavigateEnv` for its definition).

    Args:
        config: the environment's configuration.
        maps: the maps (or a preset name / directory; None: ``config.maps``).
        num_missions: B.
        shaping: training-only reward terms added to the task's reward (none by default).
        drones: K drones per mission over a :class:`~aoisearch.sim.fleet.FleetWorld` (the
            PettingZoo environments, :mod:`aoisearch.envs.parallel`): every per-mission array
            is then per drone row; None: a :class:`~aoisearch.sim.World` of one drone a mission.
        share_cells: drones of a mission may stand on one cell (with ``drones`` only).
    """

    def __init__(
        self,
        config: NavigateEnvConfig,
        maps: MapsArg,
        num_missions: int,
        shaping: Shaping | None = None,
        *,
        drones: int | None = None,
        share_cells: bool = True,
    ) -> None:
        self.config = config
        self.reward, self.world, self.starter, self.legs = build_leg_task(
            config, maps, num_missions, shaping, drones, share_cells
        )
        self.fused_step = leg_step(
            self.world, self.legs, self.reward, config.ablation, exploit=False
        )
        self.observation_space = spaces.Dict(
            {"state": state_space(self.world, with_offset=True), "ego": ego_space(self.world)}
        )

    def reset_missions(
        self,
        missions: IntArray,
        rngs: Sequence[np.random.Generator],
        seeded: BoolArray,
        options: Mapping[str, Any] | None,
    ) -> None:
        """Start or continue each listed mission, then give it a new target region."""
        opts = check_options(options, OPTIONS)
        self.starter.begin(missions, rngs, seeded, opts)
        if "target_region" in opts:
            given = np.asarray(opts["target_region"])
            if not np.issubdtype(given.dtype, np.integer) or given.size not in (1, missions.size):
                raise ConfigError(
                    f"target_region must be an int (or one per listed drone, {missions.size}); "
                    f"got {opts['target_region']!r}"
                )
            regions = np.full(missions.size, given.reshape(-1))
        else:
            c = self.config
            regions = select_regions(self.world, missions, c.selector, c.exclude_current_region)
        self.legs.begin(self.world, missions, regions, Phase.NAVIGATE)

    def step(
        self, actions: np.ndarray, hold: IntArray
    ) -> tuple[Float64Array, BoolArray, BoolArray]:
        """Step; an episode ends in the target region (terminated), or after kappa_1 steps or
        when the mission's budget is spent (truncated)."""
        w = self.world
        self.reward.before(w)
        info = step_world(w, actions, hold)
        reward = self.reward.after(w, info)
        terminated, truncated = self.legs.update(w, info.active, advance=True, spent=info.done)
        return reward, terminated, truncated

    def observe(self, copy: bool = True) -> dict[str, np.ndarray]:
        """state (B, F + 6) and ego (B, E, E), fresh float32 arrays (``copy=False``: both are the
        world's own buffers, read-only, overwritten by the next step; :func:`observe_fresh`)."""
        state, ego = observe_fresh(
            self.world, self.config.ablation, with_offset=True, show_target=True, copy=copy
        )
        return {"state": state, "ego": ego}

    def info(self) -> dict[str, np.ndarray]:
        """Metrics, the mission step, the episode step and the target region."""
        return leg_info(self.world, self.legs, exploit=False)


_DOC = """

    Each episode is one leg of a mission: at reset the region selector (paper Eq. 5, weights
    ``config.selector``) picks the target region from what the drone knows (never the region it
    is in unless ``exclude_current_region`` is off) and the drone must fly there. With
    ``config.start.carry_knowledge`` (the default) the next episode goes on from where the last
    one ended, over the same partially explored map, until the mission's budget is spent; a
    seeded reset always starts a new mission (map and start cell drawn from the seed).

    Observation:
        ``Dict(state=Box((F + 6,), float32), ego=Box((E, E), float32))`` with F = (2s+1)^2 and
        E = (2s+1)^2 (31 and 25 x 25 for s = 2): o_t, V of the 4 neighbours, the offset to T_L;
        m_t with T_L marked, re-centred on the drone whenever T_L comes inside the footprint.
        See :mod:`aoisearch.envs.observations` for the encoding.

    Action:
        ``Discrete(5)``: :class:`aoisearch.sim.Action` (forward +row, right +col, back -row,
        left -col, hover).

    Reward:
        R_n (:func:`aoisearch.envs.rewards.navigate_reward`, constants ``config.reward``):
        +100 p on a new cell holding AoI (p > epsilon), -25 V(x) on a revisit, -25 on a hover or
        blocked move, +700 when T_L comes inside the footprint, +100 on reaching the region.

    Termination:
        terminated when the drone stands in the target region; truncated after kappa_1
        (``config.handover.navigate_max_steps``) steps or when the mission's budget is spent.

    Info:
        aoi_coverage, flown_coverage, imaged_area (float64), step (mission step),
        episode_step, target_region (int64).

    Configuration:
        :class:`aoisearch.envs.NavigateEnvConfig`. Reset options: map_index, start (row, col),
        new_mission, target_region. ``shaping``
        (:class:`aoisearch.envs.rewards.Shaping`, training only) adds the progress term to R_n.
"""


class NavigateEnv(TaskEnv):
    __doc__ = "Target-directed navigation (pi_n's task) on a world of one mission." + _DOC

    def __init__(
        self,
        config: NavigateEnvConfig | Mapping[str, Any] | None = None,
        *,
        maps: MapsArg = None,
        render_mode: str | None = None,
        shaping: Shaping | None = None,
    ) -> None:
        task = NavigateTask(as_config(NavigateEnvConfig, config), maps, 1, shaping)
        super().__init__(task, render_mode)


class NavigateVectorEnv(TaskVectorEnv):
    __doc__ = (
        "``num_envs`` navigation missions stepped as one batched world (next-step autoreset)."
        + _DOC
    )

    def __init__(
        self,
        num_envs: int = 1,
        config: NavigateEnvConfig | Mapping[str, Any] | None = None,
        *,
        maps: MapsArg = None,
        shaping: Shaping | None = None,
        copy: bool = True,
    ) -> None:
        super().__init__(
            NavigateTask(as_config(NavigateEnvConfig, config), maps, num_envs, shaping), copy=copy
        )
