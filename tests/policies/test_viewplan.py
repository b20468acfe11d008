"""The view planner: truth-blind, world rules, shortest paths = BFS, budget-aware, exact belief."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from aoisearch.agents.belief import BeliefNet, BeliefNetConfig
from aoisearch.errors import ConfigError
from aoisearch.policies import make_policy, viewplan_kernels
from aoisearch.policies.belief_cnn import CnnBelief
from aoisearch.policies.viewplan import ViewPlanConfig, ViewPlanPolicy
from aoisearch.scenario import AoiMap
from aoisearch.sim import World, WorldConfig, flight
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.testing import check_policy, grid_map, random_map


def _maps(n: int = 2, size: int = 40) -> list:
    return [random_map(size, size, seed=i) for i in range(n)]


def _cnn_policy(**options) -> ViewPlanPolicy:
    import torch

    torch.manual_seed(0)
    net = BeliefNet(BeliefNetConfig(widths=(4, 8)))
    return ViewPlanPolicy(ViewPlanConfig(belief="cnn", **options), model=CnnBelief(net))


@pytest.mark.parametrize("which", ["local", "cnn", "shipped"])
def test_viewplan_obeys_the_world_and_never_reads_the_truth(which) -> None:
    if which == "shipped":
        policy = make_policy("viewplan", belief_every=11)
    else:
        policy = make_policy("viewplan-local") if which == "local" else _cnn_policy(belief_every=7)
    check = check_policy(policy, _maps(), num_missions=4, steps=200, max_stall_steps=60)
    assert check.steps == 200 and (check.imaged_area > 0.3).all()


def _bfs(allowed: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    dist = np.full(allowed.shape, -1, dtype=np.int64)
    dist[start] = 0
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nr, nc = r + dr, c + dc
            inside = 0 <= nr < allowed.shape[0] and 0 <= nc < allowed.shape[1]
            if inside and allowed[nr, nc] and dist[nr, nc] < 0:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


@pytest.mark.parametrize("seed", range(6))
def test_plan_is_the_best_view_by_bfs_travel(seed) -> None:
    """The kernel's choice equals a brute-force argmax of gain / (BFS steps + 1) ** e, with the
    travel from the world's distance fields (no-fly blocks) or Manhattan (none)."""
    rng = np.random.default_rng(seed)
    H, W, s = 23, 29, 2
    belief = rng.random((1, H, W)).astype(np.float32) ** 3
    seen = rng.random((1, H, W)) < 0.5
    allowed = np.zeros((H, W), bool)
    allowed[s : H - s, s : W - s] = True
    pos = np.array([[rng.integers(s, H - s), rng.integers(s, W - s)]])
    remaining = np.array([int(rng.integers(3, 40))])
    exponent, bonus = float(rng.choice([1.0, 1.5])), 1e-3
    for zones in (False, True):
        flyable = allowed.copy()
        if zones:  # two walls with gaps, away from the drone
            flyable[8, 2:20] = False
            flyable[3:18, 15] = False
            flyable[tuple(pos[0])] = True
        dist = _bfs(flyable, (int(pos[0, 0]), int(pos[0, 1])))
        best, expected = 0.0, (int(pos[0, 0]), int(pos[0, 1]))
        value = np.where(seen[0], 0.0, belief[0].astype(np.float64) + bonus)
        for r in range(s, H - s):
            for c in range(s, W - s):
                window = (slice(r - s, r + s + 1), slice(c - s, c + s + 1))
                if dist[r, c] < 0 or seen[0][window].all() or dist[r, c] > remaining[0]:
                    continue
                score = value[window].sum() / (dist[r, c] + 1.0) ** exponent
                if score > best + 1e-12:
                    best, expected = score, (r, c)
        if zones:
            slot = np.array([0])
            fields = flight.distance_fields(flyable[None], np.array([0]), pos)
            assert np.array_equal(np.where(fields[0] == UNREACHABLE, -1, fields[0]), dist)
        else:
            slot, fields = np.array([-1]), np.zeros((0, H, W), np.int32)
        targets, gains = np.zeros((1, 2), np.int64), np.zeros(1)
        viewplan_kernels.plan_views(
            np.array([0]), pos, belief, seen, remaining, s, bonus, exponent, flyable[None],
            np.array([0]), slot, fields, targets, gains,
        )  # fmt: skip
        r, c = targets[0]
        assert 0 <= dist[r, c] <= remaining[0]
        window = (slice(r - s, r + s + 1), slice(c - s, c + s + 1))
        score = value[window].sum() / (dist[r, c] + 1.0) ** exponent
        assert score == pytest.approx(best, rel=1e-9), (tuple(targets[0]), expected)


def test_near_views_win_when_the_budget_is_short() -> None:
    truth = np.zeros((40, 40), np.float32)
    truth[30:36, 30:36] = 1.0  # a rich patch far away
    config = WorldConfig(budget_steps=10, region_rows=1, region_cols=1)
    world = World([grid_map(truth)], 1, config)
    world.reset([0], starts=[(5, 5)])
    policy = make_policy("viewplan-local", min_prior=0.05)
    policy.reset(world)
    for _ in range(10):
        target = policy.targets[0]
        assert abs(target - world.pos[0]).sum() <= config.budget_steps - world.steps[0]
        world.step(policy.act(world))


def test_incremental_belief_equals_a_full_recount() -> None:
    """observe_new (every step, around the drone) == refresh_local (whole map) at the same prior."""
    world = World(_maps(3), 3, WorldConfig(budget_steps=200))
    world.reset(np.arange(3))
    policy = make_policy("viewplan-local", belief_every=10_000, belief_new_cells=10_000)
    policy.reset(world)
    for _ in range(150):
        world.step(policy.act(world))
    policy.act(world)  # folds in the last step's cells
    c = policy.config
    fresh = np.zeros_like(policy.belief)
    shape = fresh.shape
    viewplan_kernels.refresh_local(
        np.arange(3), world.seen, world.known, c.smoothing_radius, c.prior_count, policy.prior,
        np.zeros(shape, np.float32), False, np.zeros(shape, bool), np.zeros(shape, np.float32),
        np.zeros(shape, np.float32), np.zeros(shape, np.float32), fresh,
    )  # fmt: skip
    np.testing.assert_allclose(policy.belief, fresh, atol=1e-5)


@pytest.mark.parametrize("which", ["local", "cnn"])
def test_incremental_view_values_equal_a_full_recount(which) -> None:
    """update_view_values (around the drone, every step) == view_values (every view) on the
    policy's current belief, bit for bit, and a plan on them equals plan_views from scratch."""
    world = World(_maps(3), 3, WorldConfig(budget_steps=300))
    world.reset(np.arange(3))
    options = {"belief_every": 10_000, "belief_new_cells": 10_000}
    local = which == "local"
    policy = make_policy("viewplan-local", **options) if local else _cnn_policy(**options)
    policy.reset(world)
    for _ in range(250):
        world.step(policy.act(world))
    policy._observe(world)
    values, row_max = np.zeros_like(policy.values), np.zeros_like(policy.row_max)
    s, bonus = world.config.camera_half_size, policy.config.unseen_bonus
    missions = np.arange(3)
    viewplan_kernels.view_values(
        missions, policy.belief, world.seen, s, bonus, world.flyable, world.map_index, values,
        row_max,
    )  # fmt: skip
    assert values.max() > 0 and (values == 0).any()
    np.testing.assert_array_equal(policy.values, values)
    np.testing.assert_array_equal(policy.row_max, row_max)
    remaining = world.config.budget_steps - world.steps
    slot, fields = world.travel_fields(missions)
    t1, g1 = np.zeros((3, 2), np.int64), np.zeros(3)
    t2, g2 = np.zeros((3, 2), np.int64), np.zeros(3)
    viewplan_kernels.plan_on_values(
        missions, world.pos, policy.values, policy.row_max, remaining, 1.0, slot, fields,
        np.zeros((3, 0, 4), np.int64), 0, t1, g1,
    )  # fmt: skip
    viewplan_kernels.plan_views(
        missions, world.pos, policy.belief, world.seen, remaining, s, bonus, 1.0, world.flyable,
        world.map_index, slot, fields, t2, g2,
    )  # fmt: skip
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(g1, g2)


def test_bad_options_are_refused() -> None:
    with pytest.raises(ConfigError, match="belief"):
        make_policy("viewplan-local", belief="oracle")
    with pytest.raises(ConfigError, match="belief_every"):
        make_policy("viewplan-local", belief_every=0)


@pytest.mark.parametrize("which", ["cnn", "shipped"])
def test_a_mission_flies_the_same_alone_or_in_a_batch(which) -> None:
    # a mission's refreshes and its belief's bits must not depend on the other missions of the
    # batch (they did: every mission refreshed half way whenever one was due, and a batched
    # convolution rounds with the batch's size), else results change with --batch / --workers
    maps = _maps(3, 48)

    def fly(missions: list[int]) -> np.ndarray:
        world = World(maps, len(missions), WorldConfig(budget_steps=400))
        world.reset(np.array(missions) + 5, np.array(missions))
        if which == "shipped":
            policy = make_policy("viewplan", belief_every=23, belief_new_cells=90)
        else:
            policy = _cnn_policy(belief_every=23, belief_new_cells=90)
        policy.reset(world)
        path = [world.pos.copy()]
        while not world.done.all():
            world.step(policy.act(world))
            path.append(world.pos.copy())
        return np.stack(path)

    together = fly([0, 1, 2])
    for b in range(3):
        np.testing.assert_array_equal(fly([b])[:, 0], together[:, b])


class _Counting:
    """A real belief network that counts the missions it was run on."""

    def __init__(self, inner: CnnBelief) -> None:
        self.inner = inner
        self.runs = 0

    def logits(self, world, missions, out) -> None:
        self.runs += int(missions.size)
        self.inner.logits(world, missions, out)


class _AlwaysRefresh(ViewPlanPolicy):
    def _refresh(self, world, missions, *, skip_unchanged=True) -> None:
        super()._refresh(world, missions, skip_unchanged=False)


def test_refreshes_of_unchanged_knowledge_are_skipped_and_change_nothing() -> None:
    # a 24 x 24 map is imaged whole long before 900 steps: from then on a refresh would give the
    # same belief bit for bit, so the network is not run, and the flights are the same
    import torch

    maps = _maps(2, 24)

    def fly(cls) -> tuple[np.ndarray, int]:
        torch.manual_seed(0)
        model = _Counting(CnnBelief(BeliefNet(BeliefNetConfig(widths=(4, 8)))))
        policy = cls(ViewPlanConfig(belief="cnn", belief_every=20, belief_new_cells=60), model)
        world = World(maps, 2, WorldConfig(budget_steps=900))
        world.reset(np.array([3, 4]), np.array([0, 1]))
        policy.reset(world)
        path = [world.pos.copy()]
        while not world.done.all():
            world.step(policy.act(world))
            path.append(world.pos.copy())
        assert world.seen.all()
        return np.stack(path), model.runs

    path, runs = fly(ViewPlanPolicy)
    path_all, runs_all = fly(_AlwaysRefresh)
    np.testing.assert_array_equal(path, path_all)
    assert runs < runs_all / 2


def test_knowledge_changed_sees_a_new_cell_and_a_changed_value() -> None:
    known = np.zeros((3, 4, 4), dtype=np.float32)
    then = known.copy()
    imaged, imaged_then = np.array([5, 5, 6]), np.array([5, 5, 5])
    known[1, 2, 2] = 0.5  # M changed on a cell already imaged (a field detector)
    changed = viewplan_kernels.knowledge_changed(np.arange(3), known, then, imaged, imaged_then)
    np.testing.assert_array_equal(changed, [False, True, True])
    sub = viewplan_kernels.knowledge_changed(np.array([0]), known, then, imaged, imaged_then)
    np.testing.assert_array_equal(sub, [False])


def test_edge_offsets_move_the_logits_by_band_of_distance_to_the_edge() -> None:
    from aoisearch.policies.viewplan import EDGE_OFFSETS, EdgeCalibrated

    world = World(_maps(2, 30), 2, WorldConfig(budget_steps=50))
    world.reset(np.array([0, 1]))
    inner = _cnn_policy().model
    assert inner is not None
    bands = ((0, 2, -1.0), (2, 5, 0.5))
    calibrated = EdgeCalibrated(inner, bands)
    plain, moved = np.zeros((2, 30, 30), np.float32), np.zeros((2, 30, 30), np.float32)
    inner.logits(world, np.array([0, 1]), plain)
    calibrated.logits(world, np.array([1]), moved)
    np.testing.assert_array_equal(moved[0], 0.0)  # a mission not listed is left alone
    for r in range(30):
        for c in range(30):
            d = min(r, c, 29 - r, 29 - c)
            offset = -1.0 if d < 2 else 0.5 if d < 5 else 0.0
            assert moved[1, r, c] == np.float32(plain[1, r, c] + np.float32(offset)), (r, c)
    # an option: the shipped viewplan flies none, the tried bands on request
    assert make_policy("viewplan").config.edge_offsets == ()
    assert isinstance(make_policy("viewplan", edge_offsets=EDGE_OFFSETS).model, EdgeCalibrated)
    for bad in ([[0, 0, 1.0]], [[0, 2]], [[0, 2, 99.0]], [[-1, 2, 0.5]]):
        with pytest.raises(ConfigError, match="edge_offsets"):
            make_policy("viewplan", edge_offsets=bad)


def _new_cells(world: World, b: int, action: int) -> np.ndarray:
    """(H, W) the cells drone b's footprint covers after ``action`` and not before."""
    from aoisearch.sim.constants import ACTION_DELTAS

    s = world.config.camera_half_size
    before = np.zeros((world.height, world.width), dtype=bool)
    r, c = world.pos[b]
    before[r - s : r + s + 1, c - s : c + s + 1] = True
    after = np.zeros_like(before)
    r, c = world.pos[b] + ACTION_DELTAS[action]
    after[r - s : r + s + 1, c - s : c + s + 1] = True
    return after & ~before


def _view_values(world: World, belief: np.ndarray, bonus: float) -> np.ndarray:
    """The planner's view values G of every mission (what gainful_steps reads)."""
    B = world.num_missions
    values = np.zeros((B, world.height, world.width))
    viewplan_kernels.view_values(
        np.arange(B), belief, world.seen, world.config.camera_half_size, bonus, world.flyable,
        world.map_index, values, np.zeros((B, world.height)),
    )  # fmt: skip
    return values


@pytest.mark.parametrize("seed", range(4))
def test_gainful_steps_take_the_shortest_step_over_more_unimaged_belief(seed) -> None:
    """Against a brute force: the step kept is one of the world's two shortest steps, and the
    one whose newly covered cells hold more unimaged belief (+ bonus each; ties: rows first)."""
    rng = np.random.default_rng(seed)
    nofly = np.zeros((30, 30), dtype=bool)
    if seed % 2:  # a block the drones fly around (their shortest steps from distance fields)
        nofly[12:17, 12:17] = True
    base = random_map(30, 30, seed=seed)
    maps = [AoiMap(base.truth, base.detector, nofly=nofly if seed % 2 else None)] * 2
    world = World(maps, 6, WorldConfig(budget_steps=60))
    world.reset(np.arange(6))
    for row in rng.integers(0, 4, size=(25, 6)):  # image some ground at random
        world.step(row)
    allowed = np.flatnonzero(world.flyable[0].ravel())
    targets = np.stack(np.unravel_index(rng.choice(allowed, 6), (30, 30)), axis=1)
    belief = rng.random((6, 30, 30)).astype(np.float32)
    first = world.step_towards(targets)
    other = world.step_towards(targets, rows_first=False)
    chosen = first.copy()
    bonus = 0.01
    viewplan_kernels.gainful_steps(
        np.arange(6), world.pos, chosen, other, _view_values(world, belief, bonus)
    )
    for b in range(6):
        assert chosen[b] in (first[b], other[b])
        gains = {
            a: float(((belief[b] + bonus) * (_new_cells(world, b, a) & ~world.seen[b])).sum())
            for a in {int(first[b]), int(other[b])}
        }
        expect = other[b] if gains[int(other[b])] > gains[int(first[b])] + 1e-6 else first[b]
        assert chosen[b] == expect


def test_gainful_paths_reach_the_view_as_soon_and_obey_the_world() -> None:
    policy = make_policy("viewplan-local", gainful_paths=True)
    check = check_policy(policy, _maps(), num_missions=4, steps=200, max_stall_steps=60)
    assert check.steps == 200 and (check.imaged_area > 0.3).all()
    # the same views are reached in as many steps: only the order of the moves changes
    world = World(_maps(1, 40), 1, WorldConfig(budget_steps=100))
    world.reset(np.array([3]))
    target = np.array([[30, 30]])
    steps = 0
    belief = np.random.default_rng(0).random((1, 40, 40)).astype(np.float32)
    start = np.abs(target - world.pos).sum()
    while (world.pos != target).any():
        first = world.step_towards(target)
        other = world.step_towards(target, rows_first=False)
        viewplan_kernels.gainful_steps(
            np.array([0]), world.pos, first, other, _view_values(world, belief, 1e-3)
        )
        world.step(first)
        steps += 1
    assert steps == start
