"""Rewards of the three tasks as pure, vectorised functions of a world step (BRIEF §3).

:class:`LegReward` is the reward of one leg task's world step as configured terms: R_n or R_e
with its constants, the training-only :class:`Shaping` terms, and R_e's end-of-leg bonus. The
Navigate-v1 / Exploit-v1 environments and the fine-tuner all score a step through it, so a new
term is a field of a config here (and, for a shaping term, its weight in the algorithm's config)
and one line of :meth:`LegReward.after`.

Every function takes the batched world's :class:`~aoisearch.sim.StepInfo` (and the per-mission
cell values the reward is computed from) and returns a ``(B,)`` float64 array, so the Gymnasium
environments, the adaptive controller and the training code can all score a batched
:class:`~aoisearch.sim.World` the same way. Missions that did not act this step score 0. The
per-step terms run in one compiled pass over the batch (a dozen NumPy temporaries per step were
a measurable share of a B = 1024 step).

The revisit penalty is ``-revisit_penalty * V(x)`` as the paper writes it (``revisit_scaling =
'visits'``, the default), with ``V`` of the revisited cell *before* the step: ``n / (n + 1)``, or 1
under binary visit counts; ``'flat'`` applies the full penalty on every revisit, as the authors'
code does. A hover or a blocked move pays the hover penalty instead (never both).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from aoisearch.config import check_choice, check_range
from aoisearch.sim import StepInfo, World
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.types import BoolArray, Float64Array, FloatArray, IntArray

REVISIT_SCALINGS = ("visits", "flat")
REWARD_SOURCES = ("detector", "truth")


@dataclass(frozen=True, kw_only=True)
class NavigateRewardConfig:
    """R_n of target-directed navigation; defaults from the authors' code (BRIEF §3)."""

    aoi_scale: float = 100.0
    """A new cell holding AoI (p > aoi_threshold) earns ``aoi_scale * p``."""
    revisit_penalty: float = 25.0
    """Paid (times V(x) under 'visits') when the drone moves onto a cell it has stood on."""
    revisit_scaling: str = "visits"
    """'visits': the penalty is scaled by V(x) of the revisited cell (the paper); 'flat': not."""
    hover_penalty: float = 25.0
    """Paid for a hover or a move blocked by the map's edge."""
    local_target_bonus: float = 700.0
    """Earned when the local target T_L comes inside the camera footprint."""
    region_bonus: float = 100.0
    """Earned when the drone reaches its target region (ends the episode)."""

    def __post_init__(self) -> None:
        owner = "NavigateRewardConfig"
        for name in ("aoi_scale", "revisit_penalty", "hover_penalty"):
            check_range(owner, name, getattr(self, name), 0.0)
        check_range(owner, "local_target_bonus", self.local_target_bonus)
        check_range(owner, "region_bonus", self.region_bonus)
        check_choice(owner, "revisit_scaling", self.revisit_scaling, REVISIT_SCALINGS)


@dataclass(frozen=True, kw_only=True)
class ExploitRewardConfig:
    """R_e of AoI exploitation; defaults from the authors' code (BRIEF §3)."""

    aoi_scale: float = 400.0
    """A new cell holding AoI (p > aoi_threshold) earns ``aoi_scale * p`` (the code's 200 * 2p)."""
    revisit_penalty: float = 10.0
    """Paid (times V(x) under 'visits') when the drone moves onto a cell it has stood on."""
    revisit_scaling: str = "visits"
    """'visits': the penalty is scaled by V(x) of the revisited cell (the paper); 'flat': not."""
    hover_penalty: float = 10.0
    """Paid for a hover or a move blocked by the map's edge."""
    coverage_bonus: float = 200.0
    """At the episode's end: ``coverage_bonus * (fraction of the region's cells imaged)``."""

    def __post_init__(self) -> None:
        owner = "ExploitRewardConfig"
        for name in ("aoi_scale", "revisit_penalty", "hover_penalty", "coverage_bonus"):
            check_range(owner, name, getattr(self, name), 0.0)
        check_choice(owner, "revisit_scaling", self.revisit_scaling, REVISIT_SCALINGS)


def cell_values(world: World, info: StepInfo, source: str) -> FloatArray:
    """(B,) value p of each drone's cell after the step, seen by the detector or in the truth."""
    if source == "detector":
        return info.cell_value
    return world.truth[world.map_index, world.pos[:, 0], world.pos[:, 1]]


@nb.njit(cache=True, nogil=True)
def leg_reward_kernel(
    active, moved, prev_visits, p, reached, in_region, aoi_scale, revisit_penalty,
    flat_revisits, hover_penalty, target_bonus, region_bonus, aoi_threshold, out,
):  # fmt: skip  # pragma: no cover - jitted
    """R_n (or R_e with zero bonuses) of every mission, one pass (no temporaries)."""
    for b in range(active.shape[0]):
        if not active[b]:
            out[b] = 0.0
            continue
        prev = prev_visits[b]
        r = 0.0
        if prev == 0 and p[b] > aoi_threshold:
            r += aoi_scale * np.float64(p[b])
        if not moved[b]:
            r -= hover_penalty
        elif prev > 0:
            r -= revisit_penalty * (1.0 if flat_revisits else prev / (prev + 1.0))
        if reached[b]:
            r += target_bonus
        if in_region[b]:
            r += region_bonus
        out[b] = r


def _constants(
    config: NavigateRewardConfig | ExploitRewardConfig, aoi_threshold: float, binary_visits: bool
) -> tuple[Any, ...]:
    """R_n's constants of :func:`leg_reward_kernel`, or R_e's (no target or region bonus), in
    its argument order."""
    navigate = isinstance(config, NavigateRewardConfig)
    return (
        float(config.aoi_scale),
        float(config.revisit_penalty),
        config.revisit_scaling == "flat" or bool(binary_visits),
        float(config.hover_penalty),
        float(config.local_target_bonus) if navigate else 0.0,  # type: ignore[union-attr]
        float(config.region_bonus) if navigate else 0.0,  # type: ignore[union-attr]
        float(aoi_threshold),
    )


def _kernel_arguments(
    info: StepInfo, p: FloatArray, constants: tuple[Any, ...], out: Float64Array
) -> tuple[Any, ...]:
    """The arguments of :func:`leg_reward_kernel` for one step of ``info`` scored with ``p``."""
    return (
        info.active, info.moved, info.prev_visits, np.asarray(p, dtype=np.float32),
        info.reached_target, info.in_target_region, *constants, out,
    )  # fmt: skip


def _leg_reward(info: StepInfo, p: FloatArray, constants: tuple[Any, ...]) -> Float64Array:
    out = np.empty(info.active.shape[0], dtype=np.float64)
    leg_reward_kernel(*_kernel_arguments(info, p, constants, out))
    return out


def navigate_reward(
    info: StepInfo,
    p: FloatArray,
    config: NavigateRewardConfig,
    *,
    aoi_threshold: float,
    binary_visits: bool = False,
) -> Float64Array:
    """(B,) R_n of one step.

    Args:
        info: the world's step outputs.
        p: (B,) value of each drone's new cell (see :func:`cell_values`).
        config: the reward constants.
        aoi_threshold: epsilon, a cell holds AoI when p exceeds it (``WorldConfig.aoi_threshold``).
        binary_visits: V is binary (1 on any revisit) rather than graded.
    """
    return _leg_reward(info, p, _constants(config, aoi_threshold, binary_visits))


def exploit_reward(
    info: StepInfo,
    p: FloatArray,
    config: ExploitRewardConfig,
    *,
    aoi_threshold: float,
    binary_visits: bool = False,
) -> Float64Array:
    """(B,) R_e of one step, without the end-of-episode bonus (:func:`exploit_end_bonus`)."""
    return _leg_reward(info, p, _constants(config, aoi_threshold, binary_visits))


def region_imaged_fraction(world: World, missions: IntArray, regions: IntArray) -> Float64Array:
    """(len(missions),) fraction of each listed mission's region that has been imaged."""
    cells = world.segmentation.num_cells[regions]
    return world.region_imaged[missions, regions] / cells.astype(np.float64)


def exploit_end_bonus(fraction: Float64Array, config: ExploitRewardConfig) -> Float64Array:
    """The bonus of the missions whose episode ends: ``coverage_bonus * fraction``.

    Args:
        fraction: (M,) fraction of the exploited region imaged, for the M ending missions
            (:func:`region_imaged_fraction`).
        config: the reward constants.
    """
    return config.coverage_bonus * fraction


def mission_reward(info: StepInfo, aoi_total: Float64Array, scale: float = 1.0) -> Float64Array:
    """(B,) AoI coverage gained this step (truth mass newly imaged / the map's truth mass).

    Args:
        info: the world's step outputs.
        aoi_total: (B,) truth mass of each mission's map (``world.aoi_total[world.map_index]``).
        scale: multiplies the reward (coverage gains are small numbers).
    """
    out = np.empty(aoi_total.shape[0], dtype=np.float64)
    mission_reward_kernel(info.new_truth, aoi_total, float(scale), out)
    return out


@nb.njit(cache=True, nogil=True)
def mission_reward_kernel(new_truth, aoi_total, scale, out):  # pragma: no cover - jitted
    """out[b]: :func:`mission_reward` of mission b (0 gained on a map without AoI)."""
    for b in range(out.shape[0]):
        gain = new_truth[b] / aoi_total[b] if aoi_total[b] > 0 else 0.0
        out[b] = scale * gain


@dataclass(frozen=True, kw_only=True)
class Shaping:
    """Training-only terms added to R_n / R_e (the tuned presets); 0 switches a term off.

    Computed from what the drone knows (its position, T_L, ``world.seen`` before the step and
    ``world.known`` after it), never from the ground truth.
    """

    progress: float = 0.0
    """pi_n: reward per cell of progress towards the local target T_L: the decrease of the
    flyable travel distance (:meth:`World.travel`) to the cells from which T_L is inside the
    footprint, against the T_L of before the step. T_L is what the policy observes and following
    it always leads to the region; going away and back nets zero."""
    imaged: float = 0.0
    """pi_r: reward per unit of detector mass (sum of detector values) of the cells a step
    images for the first time (pi_r is judged by the AoI it images, not the cells it flies)."""
    imaged_cell: float = 0.0
    """pi_r: reward per newly imaged cell of the exploited region (so that it covers its region
    rather than flying straight out of it)."""

    def __post_init__(self) -> None:
        for name in ("progress", "imaged", "imaged_cell"):
            check_range("Shaping", name, getattr(self, name), 0.0)


class NewlyImaged:
    """The cells one step images for the first time, around every drone.

    Call :meth:`before` just before stepping the world and :meth:`after` just after.
    """

    def before(self, world: World) -> None:
        """Record the seen flags around every drone (a step moves at most one cell)."""
        s = world.config.camera_half_size
        k = s + 1
        offs = np.arange(-k, k + 1)
        rows = world.pos[:, 0, None] + offs[None, :]  # (B, 2k+1)
        cols = world.pos[:, 1, None] + offs[None, :]
        rr = np.clip(rows, 0, world.height - 1)[:, :, None]
        cc = np.clip(cols, 0, world.width - 1)[:, None, :]
        b = np.arange(world.num_missions)[:, None, None]
        inside = ((rows >= 0) & (rows < world.height))[:, :, None] & (
            (cols >= 0) & (cols < world.width)
        )[:, None, :]
        self._seen = world.seen[b, rr, cc] | ~inside  # (B, 2k+1, 2k+1)
        self._pos = world.pos.copy()
        self._k = k

    def after(
        self, world: World, valid: BoolArray
    ) -> tuple[Float64Array, Float64Array, Float64Array]:
        """(B,) detector mass and number of the cells the step imaged for the first time, and
        how many of those lie in the mission's target region; 0 where ``valid`` is False."""
        s, k = world.config.camera_half_size, self._k
        delta = np.clip(world.pos - self._pos, -1, 1)  # (B, 2); held/reset lanes are masked
        offs = np.arange(-s, s + 1)
        wi = (delta[:, 0, None] + offs[None, :] + k)[:, :, None]  # (B, 2s+1, 1)
        wj = (delta[:, 1, None] + offs[None, :] + k)[:, None, :]
        b = np.arange(world.num_missions)[:, None, None]
        new = ~self._seen[b, wi, wj]
        rr = np.clip(world.pos[:, 0, None] + offs[None, :], 0, world.height - 1)[:, :, None]
        cc = np.clip(world.pos[:, 1, None] + offs[None, :], 0, world.width - 1)[:, None, :]
        values = world.known[b, rr, cc].astype(np.float64)
        mass = (values * new).sum(axis=(1, 2))
        count = new.sum(axis=(1, 2)).astype(np.float64)
        region = world.segmentation.region_id[rr, cc] == world.target_region[:, None, None]
        inside = (new & region).sum(axis=(1, 2)).astype(np.float64)
        return np.where(valid, mass, 0.0), np.where(valid, count, 0.0), np.where(valid, inside, 0)


def footprint_travel(world: World, targets: IntArray) -> IntArray:
    """(B,) flyable steps from every drone to the nearest cell whose footprint holds its target.

    The travel distance is the world's (:meth:`World.travel`: breadth-first over the flyable
    cells, the Manhattan distance where a map has no zones);
    :data:`~aoisearch.sim.paths.UNREACHABLE` where no such cell can be reached.
    """
    s = world.config.camera_half_size
    offs = np.arange(-s, s + 1)
    box = np.stack(np.meshgrid(offs, offs, indexing="ij"), axis=-1).reshape(1, -1, 2)
    return world.travel(targets[:, None, :] + box).min(axis=1)  # type: ignore[no-any-return]


class LegReward:
    """The reward of one world step of a leg task: R_n or R_e, its shaping, R_e's end bonus.

    Call :meth:`before` just before stepping the world (it snapshots what the shaping terms
    compare against) and :meth:`after` with the step's outputs.

    Args:
        reward: R_n's or R_e's constants (navigation or exploitation).
        source: where p is read ('detector' or 'truth', :func:`cell_values`).
        binary_visits: V is binary (the "binary V" ablation) even if the world counts visits;
            a world with ``visit_encoding='binary'`` is binary anyway.
        shaping: the training-only terms (all off by default).
    """

    def __init__(
        self,
        reward: NavigateRewardConfig | ExploitRewardConfig,
        source: str,
        *,
        binary_visits: bool = False,
        shaping: Shaping | None = None,
    ) -> None:
        check_choice("LegReward", "source", source, REWARD_SOURCES)
        self.reward, self.source, self.binary_visits = reward, source, binary_visits
        self.shaping = shaping if shaping is not None else Shaping()
        sh = self.shaping
        self._progress, self._imaged = sh.progress > 0, sh.imaged > 0 or sh.imaged_cell > 0
        self._new = NewlyImaged()
        self._config: object = None  # the world config the constants were made for
        self._constants: tuple[Any, ...] = ()

    def before(self, world: World) -> None:
        """Snapshot T_L and its distance, and the seen cells, for the shaping terms."""
        if self._progress:
            self._target = world.local_target.copy()
            self._distance = footprint_travel(world, self._target)
        if self._imaged:
            self._new.before(world)

    def after(self, world: World, info: StepInfo, ended: IntArray | None = None) -> Float64Array:
        """(B,) reward of the step (0 for the missions that did not act).

        Args:
            world: the world just stepped.
            info: the step's outputs.
            ended: missions whose exploitation leg ends on this step: they get the end bonus
                (:meth:`end_bonus`); None: no leg ends (or the caller pays it later).
        """
        r = np.empty(info.active.shape[0], dtype=np.float64)
        leg_reward_kernel(*self.kernel_arguments(world, info, r))
        if ended is not None and ended.size:
            r[ended] += self.end_bonus(world, ended, world.target_region[ended])
        sh = self.shaping
        if self._progress:
            before, after = self._distance, footprint_travel(world, self._target)
            known = info.active & (before != UNREACHABLE) & (after != UNREACHABLE)
            r += sh.progress * np.where(known, before - after, 0).astype(np.float64)
        if self._imaged:
            mass, _, inside = self._new.after(world, info.active)
            r += sh.imaged * mass + sh.imaged_cell * inside
        return r

    @property
    def per_step_only(self) -> bool:
        """No shaping term is on: :meth:`after` is R_n / R_e of the step (and R_e's end bonus),
        all in :func:`leg_reward_kernel` but the bonus, and :meth:`before` does nothing."""
        return not (self._progress or self._imaged)

    def kernel_arguments(self, world: World, info: StepInfo, out: Float64Array) -> tuple[Any, ...]:
        """The arguments of :func:`leg_reward_kernel` that :meth:`after` scores a step with,
        writing into ``out`` (B,). With the detector as the source they are the world's step
        buffers themselves, so a caller that runs the kernel in its own compiled call (the single
        environment) may keep them for as long as the world keeps its buffers."""
        if world.config is not self._config:  # the reward's constants under this world's config
            c, wc = self.reward, world.config
            binary = wc.visit_encoding == "binary" or self.binary_visits
            self._constants = _constants(c, wc.aoi_threshold, binary)
            self._config = wc
        return _kernel_arguments(info, cell_values(world, info, self.source), self._constants, out)

    def end_bonus(self, world: World, missions: IntArray, regions: IntArray) -> Float64Array:
        """(M,) R_e's bonus of the listed missions whose exploitation of ``regions`` ends."""
        if not isinstance(self.reward, ExploitRewardConfig):
            return np.zeros(missions.size)
        return exploit_end_bonus(region_imaged_fraction(world, missions, regions), self.reward)
