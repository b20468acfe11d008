"""Reusable checkers, so users can test their own maps and policies the way we test ours.

Example:
    >>> from aoisearch.testing import check_policy
    >>> report = check_policy(my_policy, maps, steps=500)   # raises AssertionError on a violation
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from aoisearch.sim import NUM_ACTIONS, World, WorldConfig


class _Policy(Protocol):
    name: str
    uses_ground_truth: bool

    def reset(self, world: World) -> None: ...

    def act(self, world: World) -> np.ndarray: ...


@dataclass(frozen=True)
class PolicyCheck:
    """What :func:`check_policy` measured."""

    steps: int
    aoi_coverage: np.ndarray  # (B,) at the end
    imaged_area: np.ndarray  # (B,) at the end
    longest_stall: int  # most consecutive steps without a newly imaged cell (while any remained)


def check_world_invariants(world: World) -> None:
    """Assert the invariants every world state must satisfy (positions, coverage, counters)."""
    assert np.all(world.is_flyable(world.pos)), f"a drone stands off the flyable cells: {world.pos}"
    for name in ("aoi_coverage", "flown_coverage", "imaged_area"):
        value = getattr(world, name)
        assert np.all((value >= 0) & (value <= 1 + 1e-9)), f"{name} outside [0, 1]: {value}"
    assert np.all(world.imaged_count == world.seen.reshape(world.num_missions, -1).sum(1))
    flown = (world.visits.reshape(world.num_missions, -1) > 0).sum(1)
    assert np.all(world.flown_count == flown), "flown count disagrees with the visit counts"
    assert np.all(world.steps <= world.config.budget_steps), "a mission overran its budget"


def _run(policy: _Policy, world: World, seeds: np.ndarray, steps: int) -> tuple[list, int]:
    world.reset(seeds)
    policy.reset(world)
    actions_log = []
    stall = longest = 0
    total_cells = world.height * world.width
    for _ in range(steps):
        actions = np.asarray(policy.act(world))
        assert actions.shape == (world.num_missions,), (
            f"{policy.name}: act() returned shape {actions.shape}, expected ({world.num_missions},)"
        )
        assert actions.dtype.kind in "iu", f"{policy.name}: actions of dtype {actions.dtype}"
        assert np.all((actions >= 0) & (actions < NUM_ACTIONS)), f"{policy.name}: bad action"
        before = world.imaged_count.copy()
        world.step(actions)
        check_world_invariants(world)
        actions_log.append(actions.copy())
        remaining = world.imaged_count < total_cells
        if np.any(remaining & (world.imaged_count == before)):
            stall += 1
            longest = max(longest, stall)
        else:
            stall = 0
        if world.done.all():
            break
    return actions_log, longest


def check_policy(
    policy: _Policy,
    maps: Sequence[Any],
    *,
    num_missions: int = 4,
    steps: int = 300,
    seed: int = 0,
    config: WorldConfig | None = None,
    max_stall_steps: int | None = None,
) -> PolicyCheck:
    """Fly ``policy`` and assert it obeys the protocol and the world's rules.

    Checks: actions have shape (B,) and valid values; the world's invariants hold after every
    step; a policy not declared an oracle acts identically when the ground truth is scrambled
    (so it cannot be reading it); optionally, it never goes ``max_stall_steps`` steps without
    imaging a new cell while unimaged cells remain.
    """
    config = config if config is not None else WorldConfig(budget_steps=steps)
    seeds = np.arange(seed, seed + num_missions)
    world = World(maps, num_missions, config)
    log, longest = _run(policy, world, seeds, steps)
    if not policy.uses_ground_truth:
        rng = np.random.default_rng(seed)
        scrambled = [replace_truth(m, rng.permutation(np.asarray(m.truth).ravel())) for m in maps]
        other = World(scrambled, num_missions, config)
        other_log, _ = _run(policy, other, seeds, steps)
        assert len(log) == len(other_log) and all(
            np.array_equal(a, b) for a, b in zip(log, other_log, strict=True)
        ), f"{policy.name} acts differently when only the ground truth changes: it reads truth"
    if max_stall_steps is not None:
        assert longest <= max_stall_steps, (
            f"{policy.name} went {longest} steps without imaging a new cell "
            f"(allowed {max_stall_steps})"
        )
    return PolicyCheck(len(log), world.aoi_coverage.copy(), world.imaged_area.copy(), longest)


@dataclass(frozen=True)
class _Grid:
    truth: np.ndarray
    detector: np.ndarray


def replace_truth(aoi_map: Any, flat_truth: np.ndarray) -> Any:
    """A copy of a map with another ground truth (same shape) and the same detector grid."""
    truth = np.asarray(flat_truth, dtype=np.float32).reshape(np.shape(aoi_map.truth))
    try:
        return replace(aoi_map, truth=truth)
    except TypeError:  # not a dataclass: a plain grid pair does
        return _Grid(truth, np.asarray(aoi_map.detector, dtype=np.float32))


def random_map(height: int, width: int, seed: int) -> _Grid:
    """A small random map for tests: graded truth on ~30 % of cells and a noisy detector."""
    rng = np.random.default_rng(seed)
    mask = rng.random((height, width)) > 0.7
    truth = (rng.random((height, width)) * mask).astype(np.float32)
    noise = 0.1 * rng.standard_normal(truth.shape)
    detector = np.clip(truth + noise, 0.0, 1.0).astype(np.float32)
    return _Grid(truth, detector)


def grid_map(truth: np.ndarray, detector: np.ndarray | None = None) -> _Grid:
    """A map from hand-built arrays (the detector defaults to the truth)."""
    truth = np.asarray(truth, dtype=np.float32)
    det = truth.copy() if detector is None else np.asarray(detector, dtype=np.float32)
    return _Grid(truth, det)
