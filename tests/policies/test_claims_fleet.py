"""The K-drone forms of frontier, rde, oracle, the region selector and viewplan per mission.

Each keeps the drones of a mission off each other's work (claimed views, held clusters and
regions); with one drone per mission each plans as it always did (bit for bit: the last test here
for the adaptive controller, tests/sim/test_fleet.py for the scripted planners).
"""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.policies import kernels, make_policy, policy_names, viewplan_kernels
from aoisearch.policies.claims import (
    claim_reach,
    claimed_cells,
    claims_of,
    held_regions,
    is_claimed,
)
from aoisearch.policies.framework import RegionController
from aoisearch.sim import Action, SelectorConfig, World, WorldConfig
from aoisearch.sim.fleet import FleetWorld
from aoisearch.sim.selector import best_regions
from aoisearch.testing import random_map


def _world(drones: int, budget: int = 400, size: tuple[int, int] = (40, 44)) -> FleetWorld:
    maps = [random_map(*size, seed=i) for i in range(2)]
    world = FleetWorld(maps, 2, WorldConfig(budget_steps=budget), drones=drones)
    world.reset([5, 6])
    return world


def _gap(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.abs(a - b).max())


# ---------------------------------------------------------------- frontier: the claimed BFS
def _bfs(claims: np.ndarray, share: bool, seen: np.ndarray | None = None) -> np.ndarray:
    seen = np.zeros((1, 20, 20), np.bool_) if seen is None else seen
    flyable = np.ones((1, 20, 20), np.bool_)
    pos, targets = np.array([[8, 8]]), np.zeros((1, 2), np.int64)
    kernels.claimed_frontier_targets(
        np.array([0]), pos, seen, 2, flyable, np.zeros(1, np.int64), targets, 25, claims, 4, share
    )
    return targets[0]


def test_the_bfs_without_claims_takes_the_nearest_frontier_view() -> None:
    np.testing.assert_array_equal(_bfs(np.zeros((1, 0, 4), np.int64), False), [8, 8])


def test_the_bfs_skips_views_within_reach_of_a_claim() -> None:
    claims = np.array([[[8, 8, 0, 0]]])  # another drone flies to the drone's own cell
    target = _bfs(claims, False)
    assert _gap(target, np.array([8, 8])) == 5  # the nearest view beyond reach 4 (Chebyshev)
    assert np.abs(target - [8, 8]).sum() == 5  # and the nearest such by flight (BFS)


def test_with_share_a_view_nearer_to_another_drone_is_taken_last() -> None:
    # another drone stands below at (14, 8), its claim far off: the unimaged ground below is
    # nearer to it, a strip on the right is the drone's own share (the Voronoi split)
    seen = np.ones((1, 20, 20), np.bool_)
    seen[0, 10:] = False
    seen[0, :, 14:] = False
    claims = np.array([[[0, 0, 14, 8]]])
    np.testing.assert_array_equal(_bfs(claims, True, seen), [8, 16])
    np.testing.assert_array_equal(_bfs(claims, False, seen), [12, 8])  # nearest: below
    seen[0, :, 14:] = True  # the share is empty: the nearest view outside it
    np.testing.assert_array_equal(_bfs(claims, True, seen), [12, 8])


def test_claimed_cells_is_is_claimed_for_many_cells() -> None:
    rng = np.random.default_rng(0)
    claims = rng.integers(0, 30, (3, 2, 4))
    cells = rng.integers(0, 30, (3, 7, 5, 2))
    got = claimed_cells(claims, cells, 4)
    for i in range(3):
        for j in range(7):
            for k in range(5):
                assert got[i, j, k] == is_claimed(
                    claims, i, cells[i, j, k, 0], cells[i, j, k, 1], 4
                )


@pytest.mark.parametrize("method", ["frontier", "rde"])
def test_a_drone_that_plans_skips_the_views_of_the_drones_before_it(method: str) -> None:
    K = 3
    world = _world(K, budget=300)
    policy = make_policy(method)
    policy.reset(world)
    reach = 2 * world.config.camera_half_size
    checked = 0
    for _ in range(300):
        before = policy.targets.copy()
        fallbacks = getattr(policy, "num_fallbacks", np.zeros(world.num_missions)).copy()
        world.step(policy.act(world))
        if world.imaged_area.min() >= 0.9:  # near the end drones may help on claimed views
            break
        planned = np.any(policy.targets != before, axis=1)
        if method == "rde":
            planned &= policy.num_fallbacks == fallbacks  # type: ignore[attr-defined]
        for b in np.flatnonzero(planned):
            first = b - b % K
            for o in range(first, first + K):
                if o == b or (o > b and planned[o]):  # a later drone plans after this one
                    continue
                assert _gap(policy.targets[b], policy.targets[o]) > reach, (b, o)
                checked += 1
    assert checked > 20


# ---------------------------------------------------------------- oracle: clusters split
def test_oracle_drones_never_queue_the_same_pass() -> None:
    K = 3
    world = _world(K, budget=600)
    policy = make_policy("oracle")
    policy.reset(world)
    queued = 0
    for _ in range(600):
        world.step(policy.act(world))
        for i in range(world.missions):
            passes = [p for b in range(i * K, i * K + K) for p in policy._passes[b]]  # type: ignore[attr-defined]
            queued += len(passes)
            assert len(passes) == len(set(passes))
            tours = [
                policy._tour[b][0]  # type: ignore[attr-defined]
                for b in range(i * K, i * K + K)
                if policy._passes[b] and policy._tour[b] is not None  # type: ignore[attr-defined]
            ]
            # two drones over one cluster only when one handed the other half its passes
            assert len(tours) - len(set(tours)) <= len(tours) // 2
    assert queued > 50


def test_oracle_with_three_drones_images_the_aoi_sooner() -> None:
    steps = []
    for K in (1, 3):
        world = _world(K, budget=3000)
        policy = make_policy("oracle")
        policy.reset(world)
        while world.mission_coverage.min() < 0.9:
            world.step(policy.act(world))
        steps.append(int(world.mission_steps.max()))
    assert steps[1] < 0.6 * steps[0], steps


def test_oracle_tail_drones_fly_to_views_that_do_not_overlap() -> None:
    K = 3
    world = _world(K, budget=400)
    policy = make_policy("oracle", aoi_min=0.99)  # hardly any cluster: the greedy tail flies
    policy.reset(world)
    reach = claim_reach(world)
    pairs = overlapping = 0
    for _ in range(150):  # early, while views nobody claims still hold unimaged AoI
        world.step(policy.act(world))
        for i in range(world.missions):
            tail = [
                b
                for b in range(i * K, i * K + K)
                if not policy._passes[b] and not world.done[b]  # type: ignore[attr-defined]
            ]
            for x, b in enumerate(tail):
                for o in tail[x + 1 :]:
                    pairs += 1
                    overlapping += _gap(policy.targets[b], policy.targets[o]) <= reach
    assert pairs > 300
    assert overlapping == 0, (overlapping, pairs)


# ---------------------------------------------------------------- the region selector
@pytest.mark.parametrize("measure", ["flown", "imaged"])  # the compiled and the NumPy pass
def test_the_selector_skips_held_regions(measure: str) -> None:
    world = World([random_map(40, 40, seed=1)], 3)
    world.reset([1, 2, 3])
    config = SelectorConfig(coverage_measure=measure)
    rows = np.arange(3)
    free = best_regions(world, rows, config, exclude_current=False)
    held = np.zeros((3, world.segmentation.num_regions), np.bool_)
    held[rows, free] = True
    other = best_regions(world, rows, config, exclude_current=False, held=held)
    assert np.all(other != free)
    scores = world.selector_scores(config)
    scores[held] = -np.inf
    np.testing.assert_array_equal(other, np.argmax(scores, axis=1))
    everything = np.ones_like(held)  # all held: choose among all
    np.testing.assert_array_equal(
        best_regions(world, rows, config, exclude_current=False, held=everything), free
    )


def test_drones_of_a_mission_hold_distinct_regions() -> None:
    world = _world(4, budget=400)

    def hover(w: World, mask: np.ndarray) -> np.ndarray:
        return np.full(w.num_missions, int(Action.HOVER))

    controller = RegionController(hover, hover, regions=(4, 4))
    controller.reset(world)
    for i in range(world.missions):
        regions = world.target_region[i * 4 : i * 4 + 4]
        assert len(set(regions.tolist())) == 4, regions
    held = held_regions(world, np.array([0]), np.ones(world.num_missions, np.bool_))
    assert held is not None
    assert set(np.flatnonzero(held[0])) == set(world.target_region[1:4].tolist())
    assert held_regions(World([random_map(20, 20, seed=0)], 1), np.array([0]), held[0]) is None


# ---------------------------------------------------------------- viewplan per mission
def test_viewplan_keeps_one_belief_per_mission_equal_to_a_recount() -> None:
    K = 3
    world = _world(K, budget=200)
    policy = make_policy("viewplan-local")
    policy.reset(world)
    fleet = policy.fleet  # type: ignore[attr-defined]
    assert fleet is not None and fleet.values.shape[0] == world.missions
    reach = 2 * world.config.camera_half_size
    checked = 0
    for _ in range(150):
        world.step(policy.act(world))
        for i in range(world.missions):
            rows = np.arange(i * K, (i + 1) * K)
            live = rows[fleet.gains[rows] > 0]
            for a in live:
                for b in live[live > a]:
                    assert _gap(fleet.targets[a], fleet.targets[b]) > reach
                    checked += 1
    assert checked > 100
    fleet._observe(world)  # fold in the last step's cells, as the next act would
    values = np.zeros_like(fleet.values)
    row_max = np.zeros_like(fleet.row_max)
    viewplan_kernels.view_values(
        np.arange(world.missions), fleet.belief, world.seen[::K], world.config.camera_half_size,
        policy.config.unseen_bonus, world.flyable, world.map_index[::K], values, row_max,
    )  # fmt: skip
    np.testing.assert_allclose(fleet.values, values, rtol=0, atol=1e-9)
    single = World([random_map(30, 30, seed=0)], 2)
    single.reset([1, 2])
    policy.reset(single)
    assert policy.fleet is None  # type: ignore[attr-defined]
    claims = claims_of(world, np.array([0]), fleet.targets)
    assert claims.shape == (1, K - 1, 4)


# ---------------------------------------------------------------- K = 1: the same bits
SCRIPTED = ("sweep", "lawnmower", "random", "frontier", "frontier-nearest", "greedy", "oracle",
            "viewplan", "rde")  # fmt: skip  # tests/sim/test_fleet.py compares these
LEARNED = tuple(name for name in policy_names() if name not in SCRIPTED)


@pytest.fixture
def one_torch_thread():
    """Learned methods on one torch thread, as the evaluation runs them (small batches)."""
    torch = pytest.importorskip("torch")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.mark.parametrize("method", LEARNED)
def test_every_other_method_with_one_drone_per_mission_flies_as_the_single_drone_world(
    method: str, one_torch_thread: None
) -> None:
    side = 180 if method == "curiosity" else 48  # curiosity's networks are for 180 x 180 maps
    maps = [random_map(side, side, seed=i) for i in range(2)]
    config = WorldConfig(budget_steps=80)
    flown = []
    for world in (World(maps, 2, config), FleetWorld(maps, 2, config, drones=1)):
        world.reset([3, 4])
        policy = make_policy(method)
        policy.reset(world)
        path = []
        while not world.done.all():
            world.step(policy.act(world))
            path.append(world.pos.copy())
        flown.append((np.stack(path), world.target_region.copy(), world.seen.copy()))
    for a, b in zip(*flown, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("drones", [2, 4])
def test_no_two_drones_of_a_mission_exploit_one_region(drones: int) -> None:
    """After a kappa_1 timeout a drone exploits where it stands only if no other drone of its
    mission holds that region (else it navigates anew): hovering drones all time out where they
    started, mostly in one region."""
    from aoisearch.sim import HandoverConfig
    from aoisearch.sim.handover import Phase

    world = _world(drones, budget=200)

    def hover(w: World, mask: np.ndarray) -> np.ndarray:
        return np.full(w.num_missions, int(Action.HOVER))

    controller = RegionController(
        hover, hover, regions=(3, 3), handover=HandoverConfig(navigate_max_steps=4)
    )
    controller.reset(world)
    exploiting_legs = 0
    while not world.done.all():
        world.step(controller.act(world))
        for m in range(world.missions):
            rows = np.arange(m * drones, (m + 1) * drones)
            ex = rows[controller.phase[rows] == int(Phase.EXPLOIT)]
            exploiting_legs += ex.size
            regions = world.target_region[ex].tolist()
            assert len(set(regions)) == len(regions), (m, regions)
    assert exploiting_legs > 0
