"""The step of an environment -- single (B = 1) or native vector (any B) -- as one compiled call.

A Gymnasium env stepped one action at a time pays for every Python call, every NumPy temporary
and every argument Numba unboxes (80 ns each); at B = 1 those cost several times the work, and a
vector env pays them once per batch step (about 0.4 ms of a B = 1,024 step, 60 us of a B = 64
one). :class:`LegStep` runs the kernels the batched leg tasks run -- the world's step
(:func:`~aoisearch.sim.kernels.step_kernel`, its serial twin below
:data:`~aoisearch.sim.world.PARALLEL_MIN_MISSIONS` missions, as the world picks), the leg rules
(:func:`~aoisearch.sim.handover.leg_rules`), R_n / R_e
(:func:`~aoisearch.envs.rewards.leg_reward_kernel`), the AoI coverage, the action mask and the
update of the world's own observation buffers
(:func:`~aoisearch.sim.observe_kernels.observe_update_kernel`) -- in one compiled call whose
arguments come from their owners (:meth:`World.step_arguments`,
:meth:`LegTracker.rule_arguments`, :meth:`LegReward.kernel_arguments`,
:meth:`World.observe_update_arguments`) and travel as one struct holding the arrays
themselves, kept between steps. What stays in Python is rare: the kappa_2 checks
(:meth:`LegTracker.run_checks`) and R_e's end bonus (and, in a vector env, the autoreset of the
missions that ended). ``tests/envs/test_single.py`` checks the single env, and
``tests/envs/test_vector_fused.py`` the vector envs, equal the batched task's methods bit for bit
on random rollouts.

The fused function is compiled once per process and kernel set (5-7 s of CPU; no disk cache:
Numba's would not see a change of the kernels it calls, which live in other files), so an env
takes its first :data:`FUSE_AFTER_STEPS` env-steps through the batched task -- the same results --
and a script that steps an env a few times (a checker, a test) never compiles it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numba as nb
import numpy as np
from numba.core import types
from numba.experimental import structref

from aoisearch.envs import kernels as env_kernels
from aoisearch.envs.config import AblationConfig
from aoisearch.envs.rewards import leg_reward_kernel, mission_reward_kernel
from aoisearch.envs.task import held, leg_info, metrics_info
from aoisearch.sim import kernels as sim_kernels
from aoisearch.sim import observe_kernels
from aoisearch.sim.constants import NUM_ACTIONS
from aoisearch.sim.fleet import FleetWorld
from aoisearch.sim.handover import leg_rules
from aoisearch.sim.paths import action_masks
from aoisearch.sim.world import PARALLEL_MIN_MISSIONS
from aoisearch.types import BoolArray, Float64Array, IntArray

if TYPE_CHECKING:
    from aoisearch.envs.mission import MissionTask
    from aoisearch.envs.rewards import LegReward
    from aoisearch.sim import World
    from aoisearch.sim.handover import LegTracker

FUSE_AFTER_STEPS = 2_000
"""Env-steps an env takes through the batched task before it compiles (or reuses) the fused
call: 2,000 steps of a single env, 2 of a vector env of 1,024."""

_ONE = np.zeros(1, dtype=np.int64)


def _world_kernels(world: World) -> tuple[Any, Any]:
    """The world's step and observation kernels for its batch size (serial twins for small
    batches, as :meth:`World._run` picks)."""
    step, observe = sim_kernels.step_kernel, observe_kernels.observe_update_kernel
    if world.num_missions < PARALLEL_MIN_MISSIONS:
        return sim_kernels.SERIAL[step], sim_kernels.SERIAL[observe]
    return step, observe


def read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array`` (what an env hands out of its own buffers)."""
    view = array.view()
    view.flags.writeable = False
    return view


@nb.njit(cache=True, nogil=True)
def _clear(terminated, truncated):  # pragma: no cover - jitted
    terminated[:] = False
    truncated[:] = False


def _unliteral_fields(self: Any, fields: Any) -> tuple[tuple[str, Any], ...]:
    return tuple((name, types.unliteral(kind)) for name, kind in fields)  # type: ignore[attr-defined]


_PROXIES: dict[int, type] = {}


def _proxy(count: int) -> type:
    """A struct of ``count`` fields ``a0 ..``, passed to compiled code as one argument."""
    proxy = _PROXIES.get(count)
    if proxy is None:
        name = f"FusedArgs{count}"
        body = {"preprocess_fields": _unliteral_fields}
        kind = structref.register(type(f"{name}Type", (types.StructRef,), body))  # type: ignore[attr-defined]
        proxy = _PROXIES[count] = type(name, (structref.StructRefProxy,), {})
        structref.define_proxy(proxy, kind, [f"a{j}" for j in range(count)])
    return proxy


def fuse(kernels: Sequence[Any], counts: Sequence[int], result: int) -> tuple[type, Any]:
    """One compiled function that calls ``kernels`` in order, kernel i with the next
    ``counts[i]`` arguments, and returns what kernel ``result`` returns; and the struct type
    that carries the arguments to it (build it with the arguments, in order).

    Numba unboxes every argument of a call (6 us for the leg step's 90); the struct is one
    argument (a structref holds the arrays themselves, so the kernels write into them). The
    source is generated from the counts, so it follows the kernels' own argument lists,
    whatever they become.
    """
    names = [f"f{i}" for i in range(len(kernels))]
    lines, start = [], 0
    for i, count in enumerate(counts):
        call = f"{names[i]}({', '.join(f'args.a{j}' for j in range(start, start + count))})"
        lines.append(f"    {'out = ' if i == result else ''}{call}")
        start += count
    source = "def fused(args):\n" + "\n".join(lines) + "\n    return out\n"
    namespace: dict[str, Any] = dict(zip(names, kernels, strict=True))
    exec(compile(source, "<aoisearch.envs.single.fuse>", "exec"), namespace)
    return _proxy(start), nb.njit(nogil=True)(namespace["fused"])


SingleStep = tuple[dict[str, Any], float, bool, bool, dict[str, Any]]
"""What a single env's step returns: observation, reward, terminated, truncated, info."""

BatchStep = tuple[dict[str, np.ndarray], Float64Array, BoolArray, BoolArray, dict[str, np.ndarray]]
"""What a vector env's step returns: observation, reward, terminated, truncated and info, (B,)
or (B, ...) arrays, all fresh but the observation's with ``copy=False``."""

_FUSED: dict[tuple[Any, ...], tuple[type, Any]] = {}


def _fused(kernels: tuple[Any, ...], counts: tuple[int, ...], result: int) -> tuple[type, Any]:
    key = (kernels, counts, result)
    if key not in _FUSED:
        _FUSED[key] = fuse(kernels, counts, result)
    return _FUSED[key]


def ablation_off(ablation: AblationConfig, world: World) -> bool:
    """The ablation changes no observation of this world."""
    binary = ablation.binary_visits and world.config.visit_encoding != "binary"
    return not (ablation.no_visits or ablation.no_ego_map or binary)


def leg_step_applies(world: World, reward: LegReward, ablation: AblationConfig) -> bool:
    """Whether :class:`LegStep` steps and observes this task exactly as the batched task: one
    drone a mission, no return-to-home (its landing is a kernel more), no shaping terms, the
    detector's p (the truth's is a gather per step), no ablation."""
    return (
        not isinstance(world, FleetWorld)
        and not world.config.return_home
        and reward.per_step_only
        and reward.source == "detector"
        and ablation_off(ablation, world)
    )


class _FusedStep:
    """What the fused steps share: the world's step, the AoI coverage, the action mask and the
    update of the world's own observation buffers (T_L marked or not), over every mission of
    the world; the first :attr:`steps_left` env-steps left to the batched task.

    Attributes:
        steps_left: env-steps the task takes through its batched methods before the fused
            call is used (:meth:`ready` counts them down; 0: from now on).

    Attributes (the last step's, overwritten by the next: copy to keep):
        terminated, truncated: (B,) bool the episodes' ends.
        rewards: (B,) float64 the step's rewards.
        coverage: (B,) float64 ``world.aoi_coverage``.
        mask: (B, 5) bool ``world.action_mask()``.
        state, ego: (B, F + 6 or F + 4), (B, E, E) float32 read-only views of the world's own
            observation buffers (the state cut to the task's layout).
    """

    def __init__(self, world: World, *, with_offset: bool, show_target: bool) -> None:
        self.world, self.show_target = world, show_target
        B = world.num_missions
        self.actions = np.zeros(B, dtype=np.int64)
        self.terminated = np.zeros(B, dtype=np.bool_)
        self.truncated = np.zeros(B, dtype=np.bool_)
        self.rewards = np.zeros(B, dtype=np.float64)
        self.coverage = np.zeros(B, dtype=np.float64)
        self.mask = np.zeros((B, NUM_ACTIONS), dtype=np.bool_)
        self.size = world.config.state_layout(with_offset=with_offset).size
        self.steps_left = FUSE_AFTER_STEPS
        self._world_args: tuple[Any, ...] | None = None
        self._args: Any = None
        self._fused: Any = None

    def __getstate__(self) -> dict[str, Any]:
        # the struct and the compiled function do not pickle: the copy gathers its own
        state = self.__dict__.copy()
        state.update(_world_args=None, _args=None, _fused=None)
        for key in ("state", "ego"):
            state.pop(key, None)  # views of the world's buffers: made again with the struct
        return state

    def ready(self) -> bool:
        """Whether this step goes through the fused call (False until :attr:`steps_left`
        env-steps went through the task's batched methods: B a call)."""
        if self.steps_left > 0:
            self.steps_left = max(0, self.steps_left - self.world.num_missions)
            return False
        return True

    def _task_calls(self) -> tuple[list[Any], list[tuple[Any, ...]], list[Any], list[Any]]:
        """The task's kernels and their arguments: before the world's step, after it (the
        first kernel after it gives the fused call's result)."""
        raise NotImplementedError

    def _arguments(self) -> Any:
        """The fused call's arguments, gathered again whenever the world's are (a world
        attribute bound anew)."""
        w = self.world
        world_args = w.step_arguments()
        if world_args is not self._world_args:
            before, before_args, after, after_args = self._task_calls()
            observe = w.observe_update_arguments(self.show_target)  # T_L marked or not
            step, observe_kernel = _world_kernels(w)
            kernels = (
                *before, step, *after, sim_kernels.aoi_coverage, action_masks, observe_kernel,
            )  # fmt: skip
            parts = [
                *before_args,
                (self.actions, *world_args),
                *after_args,
                (w.aoi_mass, w.aoi_total, w.map_index, self.coverage),
                (w.flyable, w.map_index, w.pos, self.mask),
                observe,
            ]
            counts = tuple(len(p) for p in parts)
            proxy, self._fused = _fused(kernels, counts, result=len(before) + 1)
            self._args = proxy(*(arg for part in parts for arg in part))
            self._world_args = world_args
            state, ego = observe[-2:]  # the world's own state and ego buffers
            self.state, self.ego = read_only(state[:, : self.size]), read_only(ego)
        return self._args

    def _run(self, actions: int | IntArray) -> Any:
        """Fly ``actions`` (an int in [0, 5) for every mission, or one per mission, checked by
        the caller) and observe in one call."""
        self.actions[:] = actions
        args = self._arguments()  # first: it may make the fused function
        return self._fused(args)

    def _run_held(self, actions: Any, hold: IntArray) -> Any:
        """:meth:`_run` of one action per mission (checked here: :meth:`World.check_actions`)
        while the missions ``hold`` stay exactly as they are (:func:`~aoisearch.envs.task.held`)."""
        actions = self.world.check_actions(actions)
        with held(self.world, hold):
            return self._run(actions)

    def metrics(self) -> dict[str, Any]:
        """:func:`~aoisearch.envs.task.metrics_info` of the mission after the step, one value
        per key (the single env's info)."""
        w = self.world
        return {
            "aoi_coverage": self.coverage[0],
            "flown_coverage": w.flown_coverage[0],
            "imaged_area": w.imaged_area[0],
            "step": w.steps[0],
            "action_mask": self.mask[0].copy(),
        }

    def metrics_batch(self) -> dict[str, np.ndarray]:
        """:func:`~aoisearch.envs.task.metrics_info` after the step, fresh (B,) arrays (the
        coverage and the mask the fused call computed)."""
        return metrics_info(self.world, coverage=self.coverage, action_mask=self.mask)

    def observation(self, copy: bool) -> tuple[np.ndarray, np.ndarray]:
        """(state, ego) after the step: fresh arrays, or (``copy=False``) read-only views of
        the world's own buffers, overwritten by the next step."""
        if copy:
            return self.state.copy(), self.ego.copy()  # C order: contiguous, writeable
        return self.state, self.ego


def leg_step(
    world: World, legs: LegTracker, reward: LegReward, ablation: AblationConfig, *, exploit: bool
) -> LegStep | None:
    """The fused step of a leg task, or None where it does not apply
    (:func:`leg_step_applies`: the task then steps through its batched methods)."""
    if not leg_step_applies(world, reward, ablation):
        return None
    return LegStep(world, legs, reward, exploit=exploit)


class LegStep(_FusedStep):
    """One step of a leg task (Navigate-v1, Exploit-v1) over every mission of its world.

    Args:
        world: the task's world (see :func:`leg_step_applies`).
        legs: the task's leg tracker.
        reward: the task's reward.
        exploit: Exploit-v1 (no offset to T_L in the state, no T_L mark in m_t, R_e's end
            bonus, the kappa_2 gain in the info); else Navigate-v1.
    """

    def __init__(self, world: World, legs: LegTracker, reward: LegReward, *, exploit: bool) -> None:
        super().__init__(world, with_offset=not exploit, show_target=not exploit)
        self.legs, self.reward, self.exploit = legs, reward, exploit
        self.check = np.zeros(world.num_missions, dtype=np.bool_)

    def _task_calls(self) -> tuple[list[Any], list[tuple[Any, ...]], list[Any], list[Any]]:
        w = self.world
        info = w.last_step
        rules = self.legs.rule_arguments(
            w, info.active, True, info.done, self.terminated, self.truncated, self.check
        )
        return (
            [_clear],
            [(self.terminated, self.truncated)],
            [leg_rules, leg_reward_kernel],
            [rules, self.reward.kernel_arguments(w, info, self.rewards)],
        )

    def _after_run(self, due: int) -> None:
        if due:  # kappa_2 checks are due
            self.legs.run_checks(self.world, self.check, self.terminated, self.truncated)

    def step_single(self, action: int) -> SingleStep | None:
        """The single env's step of ``action`` (checked by the caller): observation, reward,
        terminated, truncated and info (the task's ``info`` keys, one value each); None while the
        task's first steps still go through its batched methods (:meth:`ready`)."""
        if not self.ready():
            return None
        self._after_run(self._run(action))
        w, legs = self.world, self.legs
        terminated, truncated = bool(self.terminated[0]), bool(self.truncated[0])
        reward = self.rewards[0]
        if self.exploit and (terminated or truncated):
            reward += self.reward.end_bonus(w, _ONE, w.target_region[_ONE])[0]
        info = self.metrics()
        info["episode_step"] = legs.steps[0]
        info["target_region"] = w.target_region[0]
        if self.exploit:
            info["gain"] = legs.gain[0]
        obs = {"state": self.state[0].copy(), "ego": self.ego[0].copy()}
        return obs, float(reward), terminated, truncated, info

    def step_batch(self, actions: Any, hold: IntArray, copy: bool) -> BatchStep | None:
        """A vector env's step of ``actions`` (one per mission) with the missions ``hold`` held
        (they were just reset): what the task's ``step``, ``observe`` and ``info`` give; None
        while the first steps still go through them (:meth:`ready`)."""
        if not self.ready():
            return None
        self._after_run(self._run_held(actions, hold))
        w = self.world
        terminated, truncated = self.terminated.copy(), self.truncated.copy()
        rewards = self.rewards.copy()
        if self.exploit:  # R_e's end bonus on the leg's last step, as LegReward.after
            ended = np.flatnonzero(terminated | truncated)
            if ended.size:
                rewards[ended] += self.reward.end_bonus(w, ended, w.target_region[ended])
        state, ego = self.observation(copy)
        info = leg_info(
            w, self.legs, exploit=self.exploit, coverage=self.coverage, action_mask=self.mask
        )
        return {"state": state, "ego": ego}, rewards, terminated, truncated, info


class FusedLegTask:
    """The fused-step methods a leg task (Navigate-v1, Exploit-v1) hands its envs: they go
    through its :class:`LegStep` where it has one (:func:`leg_step`), else return None (the
    task's batched methods then step)."""

    fused_step: LegStep | None

    def step_single(self, action: int) -> SingleStep | None:
        """:meth:`step`, :meth:`observe` and :meth:`info` of a world of one mission in one
        compiled call (:meth:`LegStep.step_single`); None where that path does not apply
        (shaping, return-to-home, an ablation, a fleet) or not yet (the first steps)."""
        return None if self.fused_step is None else self.fused_step.step_single(action)

    def step_batch(self, actions: Any, hold: IntArray, copy: bool) -> BatchStep | None:
        """:meth:`step`, :meth:`observe` and :meth:`info` of every mission in one compiled call
        (:meth:`LegStep.step_batch`); None where that path does not apply or not yet."""
        return None if self.fused_step is None else self.fused_step.step_batch(actions, hold, copy)


class MissionStep(_FusedStep):
    """One step of Mission-v1 over every mission of its world: the global view's edge snapshot
    before the world's step, its update, the reward and the end after it.

    Args:
        task: the mission task (see :func:`mission_step_applies`).
    """

    def __init__(self, task: MissionTask) -> None:
        super().__init__(task.world, with_offset=False, show_target=False)
        self.task = task
        self.pos_before = np.zeros((task.world.num_missions, 2), dtype=np.int64)

    def _task_calls(self) -> tuple[list[Any], list[tuple[Any, ...]], list[Any], list[Any]]:
        t, w = self.task, self.world
        info, s, block = w.last_step, w.config.camera_half_size, t.config.global_block
        edges = (s, self.pos_before, self.actions, w.seen, t._edges)
        view = (
            s, block, self.pos_before, w.pos, info.active, info.prev_visits, w.known, t._edges,
            t.inv_cells, t.view,
        )  # fmt: skip
        reward = (info.new_truth, t._aoi_total, float(t.config.reward_scale), self.rewards)
        return (
            [env_kernels.copy_rows, env_kernels.snapshot_edges],
            [(w.pos, self.pos_before), edges],
            [env_kernels.mission_ends, env_kernels.update_view, mission_reward_kernel],
            [(info.done, info.active, self.terminated), view, reward],
        )

    def step(self, action: int) -> tuple[float, bool]:
        """Fly ``action`` (an int in [0, 5), checked by the caller) and observe; return
        (reward, terminated)."""
        self._run(action)
        return float(self.rewards[0]), bool(self.terminated[0])

    def step_batch(self, actions: Any, hold: IntArray) -> tuple[Float64Array, BoolArray]:
        """Fly ``actions`` (one per mission) with the missions ``hold`` held and observe; return
        fresh (B,) rewards and terminated."""
        self._run_held(actions, hold)
        return self.rewards.copy(), self.terminated.copy()


def mission_step_applies(task: MissionTask) -> bool:
    """Whether :class:`MissionStep` steps and observes the mission task exactly as its batched
    step: one drone a mission, no return-to-home (it may fly another move than the agent's,
    and lands in a kernel more), no ablation."""
    w = task.world
    return (
        not isinstance(w, FleetWorld)
        and not w.config.return_home
        and ablation_off(task.config.ablation, w)
    )
