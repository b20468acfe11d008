"""The step of a single environment (B = 1) as one compiled call.

A Gymnasium env stepped one action at a time pays for every Python call, every NumPy temporary
and every argument Numba unboxes (80 ns each); at B = 1 those cost several times the work.
:class:`LegStep` runs the kernels the batched leg tasks run -- the world's step
(:func:`~aoisearch.sim.kernels.step_kernel`, serial), the leg rules
(:func:`~aoisearch.sim.handover.leg_rules`), R_n / R_e
(:func:`~aoisearch.envs.rewards.leg_reward_kernel`), the AoI coverage, the action mask and the
update of the world's own observation buffers
(:func:`~aoisearch.sim.observe_kernels.observe_update_kernel`) -- in one compiled call whose
arguments come from their owners (:meth:`World.step_arguments`,
:meth:`LegTracker.rule_arguments`, :meth:`LegReward.kernel_arguments`,
:meth:`World.observe_update_arguments`) and travel as one struct holding the arrays
themselves, kept between steps. What stays in Python is rare: the kappa_2 checks
(:meth:`LegTracker.run_checks`) and R_e's end bonus. ``tests/envs/test_single.py`` checks the
single env equals the batched task bit for bit on random rollouts.

The fused function is compiled once per process (5-7 s of CPU; no disk cache: Numba's would not
see a change of the kernels it calls, which live in other files), so an env takes its first
:data:`FUSE_AFTER_STEPS` steps through the batched task -- the same results -- and a script that
steps an env a few times (a checker, a test) never compiles it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numba as nb
import numpy as np
from numba.core import types
from numba.experimental import structref

from aoisearch.envs.config import AblationConfig
from aoisearch.envs.kernels import unmark_target
from aoisearch.envs.rewards import leg_reward_kernel
from aoisearch.sim import kernels as sim_kernels
from aoisearch.sim import observe_kernels
from aoisearch.sim.constants import NUM_ACTIONS
from aoisearch.sim.fleet import FleetWorld
from aoisearch.sim.handover import leg_rules
from aoisearch.sim.paths import action_masks

if TYPE_CHECKING:
    from aoisearch.envs.rewards import LegReward
    from aoisearch.sim import World
    from aoisearch.sim.handover import LegTracker

FUSE_AFTER_STEPS = 2_000
"""Steps an env takes through the batched task before it compiles (or reuses) the fused call."""

_STEP = sim_kernels.SERIAL[sim_kernels.step_kernel]
_OBSERVE = sim_kernels.SERIAL[observe_kernels.observe_update_kernel]
_ONE = np.zeros(1, dtype=np.int64)


@nb.njit(cache=True, nogil=True)
def _clear(terminated, truncated):  # pragma: no cover - jitted
    terminated[:] = False
    truncated[:] = False


@nb.njit(cache=True, nogil=True)
def _copy_observation(state, ego, state_out, ego_out):  # pragma: no cover - jitted
    """The world's own observation buffers (state cut to the task's layout) into the step's."""
    state_out[:, :] = state[:, : state_out.shape[1]]
    ego_out[:, :, :] = ego


@nb.njit(cache=True, nogil=True)
def _nothing():  # pragma: no cover - jitted
    pass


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
    mission of one drone, no return-to-home (its landing is a kernel more), no shaping terms,
    the detector's p (the truth's is a gather per step), no ablation."""
    return (
        world.num_missions == 1
        and not isinstance(world, FleetWorld)
        and not world.config.return_home
        and reward.per_step_only
        and reward.source == "detector"
        and ablation_off(ablation, world)
    )


class LegStep:
    """One step of a leg task (Navigate-v1, Exploit-v1) over a world of one mission.

    Args:
        world: the task's world (see :func:`leg_step_applies`).
        legs: the task's leg tracker.
        reward: the task's reward.
        with_offset: the state keeps the offset to T_L (navigation).
        show_target: m_t keeps the T_L mark (navigation).

    Attributes:
        steps_left: steps the task takes through its batched methods before this call is
            used (:meth:`ready` counts them down; 0: from now on).

    Attributes (the last step's, overwritten by the next: copy to keep):
        coverage: (1,) float64 ``world.aoi_coverage``.
        mask: (1, 5) bool ``world.action_mask()``.
        state, ego: (1, F + 6 or F + 4), (1, E, E) float32, the task's observation.
    """

    def __init__(
        self,
        world: World,
        legs: LegTracker,
        reward: LegReward,
        *,
        with_offset: bool,
        show_target: bool,
    ) -> None:
        self.world, self.legs, self.reward = world, legs, reward
        self.show_target = show_target
        c = world.config
        self.actions = np.zeros(1, dtype=np.int64)
        self.terminated = np.zeros(1, dtype=np.bool_)
        self.truncated = np.zeros(1, dtype=np.bool_)
        self.check = np.zeros(1, dtype=np.bool_)
        self.rewards = np.zeros(1, dtype=np.float64)
        self.coverage = np.zeros(1, dtype=np.float64)
        self.mask = np.zeros((1, NUM_ACTIONS), dtype=np.bool_)
        size = c.state_layout(with_offset=with_offset).size
        self.state = np.zeros((1, size), dtype=np.float32)
        self.ego = np.zeros((1, c.ego_side, c.ego_side), dtype=np.float32)
        self.steps_left = FUSE_AFTER_STEPS
        self._world_args: tuple[Any, ...] | None = None
        self._args: Any = None
        self._fused: Any = None

    def ready(self) -> bool:
        """Whether this step goes through the fused call (False for the first
        :attr:`steps_left` calls: the task's batched methods take those)."""
        if self.steps_left > 0:
            self.steps_left -= 1
            return False
        return True

    def __getstate__(self) -> dict[str, Any]:
        # the struct and the compiled function do not pickle: the copy gathers its own
        state = self.__dict__.copy()
        state.update(_world_args=None, _args=None, _fused=None)
        return state

    def _arguments(self) -> Any:
        """The fused call's arguments, gathered again whenever the world's are (a world
        attribute bound anew)."""
        w = self.world
        world_args = w.step_arguments()
        if world_args is not self._world_args:
            info, c = w.last_step, w.config
            observe = w.observe_update_arguments()
            own_state, own_ego = observe[-2:]
            parts: list[tuple[Any, ...]] = [
                (self.terminated, self.truncated),
                (self.actions, *world_args),
                self.legs.rule_arguments(
                    w, info.active, True, info.done, self.terminated, self.truncated, self.check
                ),
                self.reward.kernel_arguments(w, info, self.rewards),
                (w.aoi_mass, w.aoi_total, w.map_index, self.coverage),
                (w.flyable, w.map_index, w.pos, self.mask),
                observe,
                (own_state, own_ego, self.state, self.ego),
            ]
            unmark = (
                _ONE, c.ego_half_size, c.mark_drone, w.pos, w.ego_center, w.local_target,
                w.known, self.ego,
            )  # fmt: skip
            parts.append(() if self.show_target else unmark)
            kernels = (
                _clear, _STEP, leg_rules, leg_reward_kernel, sim_kernels.aoi_coverage,
                action_masks, _OBSERVE, _copy_observation,
                _nothing if self.show_target else unmark_target,
            )  # fmt: skip
            proxy, self._fused = _fused(kernels, tuple(len(p) for p in parts), result=2)
            self._args = proxy(*(arg for part in parts for arg in part))
            self._world_args = world_args
        return self._args

    def step(self, action: int, *, end_bonus: bool) -> tuple[float, bool, bool]:
        """Fly ``action`` (an int in [0, 5), checked by the caller) and observe; return
        (reward, terminated, truncated). ``end_bonus``: R_e's bonus on the leg's last step."""
        self.actions[0] = action
        args = self._arguments()  # first: it may make the fused function
        if self._fused(args):
            self.legs.run_checks(self.world, self.check, self.terminated, self.truncated)
        terminated, truncated = bool(self.terminated[0]), bool(self.truncated[0])
        reward = self.rewards[0]
        if end_bonus and (terminated or truncated):
            w = self.world
            reward += self.reward.end_bonus(w, _ONE, w.target_region[_ONE])[0]
        return float(reward), terminated, truncated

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
