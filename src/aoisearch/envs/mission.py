"""``aoisearch/Mission-v1``: the whole search with its budget, one action per step."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from aoisearch.envs import kernels
from aoisearch.envs.config import MissionEnvConfig, StartConfig
from aoisearch.envs.fleet_start import build_starter, build_world, fleet_rows, update_fleet_view
from aoisearch.envs.observations import ego_space, observe_fresh, state_space, writes_fresh
from aoisearch.envs.rewards import mission_reward
from aoisearch.envs.single import (
    BatchStep,
    MissionStep,
    SingleStep,
    mission_step_applies,
    read_only,
)
from aoisearch.envs.task import (
    START_OPTIONS,
    MapsArg,
    as_config,
    check_options,
    metrics_info,
    resolve_maps,
    step_world,
)
from aoisearch.envs.task_env import TaskEnv, TaskVectorEnv
from aoisearch.sim import World
from aoisearch.types import BoolArray, Float64Array, IntArray

_NEW_MISSION = StartConfig(carry_knowledge=False)


def budget_left(world: World) -> np.ndarray:
    """(B,) float32 the fraction of each mission's budget left (the ``budget`` observation)."""
    return 1.0 - world.steps.astype(np.float32) / np.float32(world.config.budget_steps)


class MissionTask:
    """The batched mission task (see :class:`MissionEnv` for its definition).

    Args:
        config: the environment's configuration.
        maps: the maps (or a preset name / directory; None: ``config.maps``).
        num_missions: B.
        drones: K drones per mission over a :class:`~aoisearch.sim.fleet.FleetWorld` (the
            PettingZoo environments, :mod:`aoisearch.envs.parallel`): every per-mission array
            is then per drone row, and the global view's known and imaged channels are the
            mission's (every drone's footprint); None: a World of one drone a mission.
        share_cells: drones of a mission may stand on one cell (with ``drones`` only).
    """

    def __init__(
        self,
        config: MissionEnvConfig,
        maps: MapsArg,
        num_missions: int,
        *,
        drones: int | None = None,
        share_cells: bool = True,
    ) -> None:
        self.config = config
        w = self.world = build_world(
            resolve_maps(maps, config.maps),
            num_missions,
            config.resolved_world,
            drones,
            share_cells,
        )
        self.starter = build_starter(w, _NEW_MISSION)
        self._first = fleet_rows(w)  # (missions + 1,) first drone row of each; None: one drone
        B = w.num_missions  # rows: one per drone
        k = config.global_block
        self.inv_cells = kernels.block_inverse_cells(w.height, w.width, k)
        rows, cols = self.inv_cells.shape
        # (B, 3, rows, cols) known AoI mass, imaged and flown fractions per block
        self.view = np.zeros((B, kernels.NUM_VIEW_CHANNELS, rows, cols), np.float32)
        s = w.config.camera_half_size
        self._edges = np.zeros((B, 2 * s + 1), dtype=np.bool_)  # (B, 2s+1)
        self._aoi_total = np.zeros(B, dtype=np.float64)  # (B,) truth mass of the map
        self.fused_step = MissionStep(self) if mission_step_applies(self) else None
        self.observation_space = spaces.Dict(
            {
                "state": state_space(w, with_offset=False),
                "ego": ego_space(w),
                "global": spaces.Box(0.0, 1.0, self.view.shape[1:], dtype=np.float32),
                "budget": spaces.Box(0.0, 1.0, (1,), dtype=np.float32),
            }
        )

    def reset_missions(
        self,
        missions: IntArray,
        rngs: Sequence[np.random.Generator],
        seeded: BoolArray,
        options: Mapping[str, Any] | None,
    ) -> None:
        """Start a new mission for each listed one (map and start cell from its generator)."""
        opts = check_options(options, START_OPTIONS)
        self.starter.begin(missions, rngs, seeded, opts)
        w = self.world
        kernels.full_view(
            missions, self.config.global_block, w.seen, w.visits, w.known, self.inv_cells,
            self.view,
        )  # fmt: skip
        self._aoi_total[missions] = w.aoi_total[w.map_index[missions]]

    def step(
        self, actions: np.ndarray, hold: IntArray
    ) -> tuple[Float64Array, BoolArray, BoolArray]:
        """Step; the episode terminates when the budget is spent (it is in the observation), or
        when the drone lands home (``WorldConfig.return_home``)."""
        w = self.world
        s = w.config.camera_half_size
        pos_before = w.pos.copy()
        moves = np.asarray(actions)
        if moves.shape == (w.num_missions,) and moves.dtype.kind in "iuf":  # world.step validates
            # the move the world will fly (return-to-home may override the agent's)
            flown = w.resolve_actions(moves) if w.config.return_home else moves.astype(np.int64)
            kernels.snapshot_edges(s, pos_before, flown, w.seen, self._edges)
        info = step_world(w, actions, hold)
        if self._first is None:
            kernels.update_view(
                s, self.config.global_block, pos_before, w.pos, info.active, info.prev_visits,
                w.known, self._edges, self.inv_cells, self.view,
            )  # fmt: skip
        else:  # a cell one drone images is imaged for every drone of its mission
            update_fleet_view(
                self._first, s, self.config.global_block, pos_before, w.pos, info.active,
                info.prev_visits, w.known, self._edges, self.inv_cells, self.view,
            )  # fmt: skip
        reward = mission_reward(info, self._aoi_total, self.config.reward_scale)
        terminated = np.empty(w.num_missions, dtype=np.bool_)
        kernels.mission_ends(info.done, info.active, terminated)
        return reward, terminated, np.zeros(w.num_missions, dtype=np.bool_)

    def step_single(self, action: int) -> SingleStep | None:
        """:meth:`step`, :meth:`observe` and :meth:`info` of a world of one mission in one compiled
        call (:mod:`aoisearch.envs.single`): observation, reward, terminated, truncated and info
        of ``action`` (checked by the caller), one value per key; None where that path does not
        apply (return-to-home, an ablation, a fleet: call the batched methods)."""
        fused = self.fused_step
        if fused is None or not fused.ready():
            return None
        reward, terminated = fused.step(action)
        obs = {
            "state": fused.state[0].copy(),
            "ego": fused.ego[0].copy(),
            "global": self.view[0].copy(),
            "budget": budget_left(self.world),
        }
        return obs, reward, terminated, False, fused.metrics()

    def step_batch(self, actions: Any, hold: IntArray, copy: bool) -> BatchStep | None:
        """:meth:`step`, :meth:`observe` and :meth:`info` of every mission in one compiled call
        (:class:`aoisearch.envs.single.MissionStep`); None where that path does not apply or
        not yet: the batched methods (also where the world writes fresh
        observation arrays, :func:`writes_fresh`: cheaper than updating its buffers and copying
        them, so the compiled call would lose: B = 1,024 0.68 -> 0.63 of the raw world)."""
        fused = self.fused_step
        w = self.world
        if fused is None or writes_fresh(w, window_moves=True, copy=copy) or not fused.ready():
            return None
        reward, terminated = fused.step_batch(actions, hold)
        obs = self._observation(*fused.observation(copy), copy)
        truncated = np.zeros(w.num_missions, dtype=np.bool_)
        return obs, reward, terminated, truncated, fused.metrics_batch()

    def observe(self, copy: bool = True) -> dict[str, np.ndarray]:
        """state (B, F + 4), ego (B, E, E), global (B, 3, rows, cols), budget (B, 1): fresh
        float32 arrays (``copy=False``: state, ego and global are the world's and the task's own
        buffers, read-only, overwritten by the next step -- state and ego only where the world
        brings its own up to date, not in the large batches that :func:`observe_fresh` writes
        afresh)."""
        state, ego = observe_fresh(
            self.world, self.config.ablation, with_offset=False, show_target=False,
            window_moves=True, copy=copy,
        )  # fmt: skip
        return self._observation(state, ego, copy)

    def _observation(self, state: np.ndarray, ego: np.ndarray, copy: bool) -> dict[str, np.ndarray]:
        """The observation dict around the world's (state, ego): the global view (a copy, or
        with ``copy=False`` its read-only buffer) and the budget left."""
        return {
            "state": state,
            "ego": ego,
            "global": self.view.copy() if copy else read_only(self.view),
            "budget": budget_left(self.world)[:, None],
        }

    def info(self) -> dict[str, np.ndarray]:
        """The world's metrics and the mission step."""
        return metrics_info(self.world)


_DOC = """

    The environment any RL library can train an end-to-end agent on (and the one the curiosity
    baseline and the evaluation harness use): one episode is one mission over a map drawn from
    the seed, from the world's start cell until the budget (``config.world.budget_steps``,
    default 18,000) is spent.

    Observation:
        ``Dict`` of float32 boxes (s = 2, 180 x 180 maps, k = ``config.global_block`` = 10):

        - ``state`` ``(F + 4,)`` = (29,): o_t and V of the 4 neighbours;
        - ``ego`` ``(E, E)`` = (25, 25): m_t centred on the drone (see
          :mod:`aoisearch.envs.observations`; no T_L mark);
        - ``global`` ``(3, ceil(H/k), ceil(W/k))`` = (3, 18, 18): per block of k x k cells the
          known AoI mass (sum of M over imaged cells / block cells), the imaged fraction and the
          flown fraction, all in [0, 1];
        - ``budget`` ``(1,)``: the fraction of the budget left.

    Action:
        ``Discrete(5)``: :class:`aoisearch.sim.Action`.

    Reward:
        The AoI coverage gained this step (ground-truth mass newly imaged / the map's AoI mass,
        :func:`aoisearch.envs.rewards.mission_reward`) times ``config.reward_scale``; an episode's
        return is its final AoI coverage (times the scale) minus the start footprint's share.

    Termination:
        terminated when the budget is spent (the remaining budget is observed, so this is part
        of the task, not a time limit), or with ``WorldConfig.return_home`` when the world has
        flown the drone home and it landed (:mod:`aoisearch.sim.battery`); never truncated.

    Info:
        aoi_coverage, flown_coverage, imaged_area (float64), step (int64).

    Configuration:
        :class:`aoisearch.envs.MissionEnvConfig`. Reset options: map_index, start (row, col),
        new_mission.
"""


class MissionEnv(TaskEnv):
    __doc__ = "The whole search mission on a world of one mission." + _DOC

    def __init__(
        self,
        config: MissionEnvConfig | Mapping[str, Any] | None = None,
        *,
        maps: MapsArg = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(MissionTask(as_config(MissionEnvConfig, config), maps, 1), render_mode)


class MissionVectorEnv(TaskVectorEnv):
    __doc__ = "``num_envs`` missions stepped as one batched world (next-step autoreset)." + _DOC

    def __init__(
        self,
        num_envs: int = 1,
        config: MissionEnvConfig | Mapping[str, Any] | None = None,
        *,
        maps: MapsArg = None,
        copy: bool = True,
    ) -> None:
        super().__init__(
            MissionTask(as_config(MissionEnvConfig, config), maps, num_envs), copy=copy
        )
