"""The selector / navigate / exploit controller and the random baseline built on it."""

from __future__ import annotations

import numpy as np

from aoisearch.policies import Phase, RegionController, make_policy
from aoisearch.sim import Action, EgoMode, HandoverConfig, World, WorldConfig
from aoisearch.testing import check_policy, random_map


def _world(num_missions: int = 1, budget: int = 200) -> World:
    config = WorldConfig(
        budget_steps=budget, region_rows=3, region_cols=3, start_low=2, start_high=8
    )
    return World([random_map(30, 30, 5)], num_missions, config)


def _to_centroid(world: World, missions: np.ndarray) -> np.ndarray:
    centre = np.rint(world.segmentation.centroids[world.target_region]).astype(np.int64)
    return world.step_towards(centre)


def _hover(world: World, missions: np.ndarray) -> np.ndarray:
    return np.full(world.num_missions, int(Action.HOVER), dtype=np.int64)


def _fly(controller: RegionController, world: World, steps: int) -> list[tuple[int, int, int]]:
    """(phase, target region, ego mode) after each act()."""
    world.reset(np.arange(world.num_missions))
    controller.reset(world)
    log = []
    for _ in range(steps):
        actions = controller.act(world)
        log.append((int(controller.phase[0]), int(world.target_region[0]), int(world.ego_mode[0])))
        world.step(actions)
    return log


def test_navigation_hands_over_to_exploitation_on_arrival() -> None:
    world = _world()
    handover = HandoverConfig(navigate_max_steps=100, check_every=5, exploit_max_steps=12)
    controller = RegionController(_to_centroid, _hover, handover=handover)
    log = _fly(controller, world, 120)
    first = log[0]
    assert first[0] == Phase.NAVIGATE and first[2] == EgoMode.NAVIGATE
    switch = next(i for i, entry in enumerate(log) if entry[0] == Phase.EXPLOIT)
    assert log[switch][1] == first[1]  # it exploits the region it flew to
    assert log[switch][2] == EgoMode.EXPLOIT
    # hovering gains nothing: the kappa_2 check after 5 steps ends it (the selector moved on)
    back = next(i for i in range(switch, len(log)) if log[i][0] == Phase.NAVIGATE)
    assert back - switch == handover.check_every
    assert log[back][1] != log[switch][1]


def test_navigation_times_out_after_kappa_1_and_exploits_where_it_is() -> None:
    world = _world()
    handover = HandoverConfig(navigate_max_steps=7, check_every=50, exploit_max_steps=60)
    controller = RegionController(_hover, _hover, handover=handover)
    world.reset([0])
    controller.reset(world)
    start_region = int(world.current_region[0])
    assert int(world.target_region[0]) != start_region  # the selector sends it elsewhere
    phases = []
    for _ in range(10):
        world.step(controller.act(world))
        phases.append(int(controller.phase[0]))
    assert phases[:7] == [Phase.NAVIGATE] * 7
    assert phases[7] == Phase.EXPLOIT
    assert int(world.target_region[0]) == start_region


def test_exploitation_ends_at_exploit_max_steps() -> None:
    world = _world()
    # min_gain 0: the kappa_2 rule never fires, only the step limit ends exploitation
    handover = HandoverConfig(navigate_max_steps=3, check_every=4, exploit_max_steps=9, min_gain=0)
    controller = RegionController(_hover, _hover, handover=handover)
    log = _fly(controller, world, 40)
    phases = [entry[0] for entry in log]
    assert phases[:3] == [Phase.NAVIGATE] * 3
    assert phases[3:12] == [Phase.EXPLOIT] * 9
    assert phases[12] == Phase.NAVIGATE


def test_random_obeys_the_rules_and_never_reads_the_truth() -> None:
    maps = [random_map(30, 30, 6), random_map(30, 30, 7)]
    config = WorldConfig(budget_steps=500, start_low=2, start_high=27)
    report = check_policy(make_policy("random"), maps, num_missions=4, steps=500, config=config)
    assert np.all(report.imaged_area > 0.05)


def test_random_missions_act_the_same_alone_and_in_a_batch() -> None:
    def actions(world: World, seeds: list[int], steps: int) -> np.ndarray:
        world.reset(seeds)
        policy = make_policy("random")
        policy.reset(world)
        out = []
        for _ in range(steps):
            a = policy.act(world)
            out.append(a.copy())
            world.step(a)
        return np.stack(out, axis=1)

    together = actions(_world(3, 300), [11, 12, 13], 300)
    alone = actions(_world(1, 300), [12], 300)
    np.testing.assert_array_equal(together[1], alone[0])
    assert not np.array_equal(together[0], together[1])  # different seeds, different actions


def test_random_uses_every_action_about_equally() -> None:
    world = _world(8, 2000)
    world.reset(np.arange(8))
    policy = make_policy("random")
    policy.reset(world)
    counts = np.zeros(5)
    for _ in range(500):
        a = policy.act(world)
        counts += np.bincount(a, minlength=5)
        world.step(a)
    assert np.all(np.abs(counts / counts.sum() - 0.2) < 0.03)


def _random_walk(seed: int):
    rng = np.random.default_rng(seed)

    def act(world: World, missions: np.ndarray) -> np.ndarray:
        return rng.integers(0, 4, size=world.num_missions)  # moves only

    return act


def test_the_stall_rule_stops_exactly_when_detections_stall() -> None:
    maps = [random_map(40, 40, k) for k in range(3)]
    world = World(maps, 3, WorldConfig(budget_steps=3000, start_low=2, start_high=8))
    window, gain = 300, 0.05
    controller = RegionController(
        _random_walk(1), _random_walk(2), stop_window=window, stop_min_gain=gain
    )
    world.reset(np.arange(3), [0, 1, 2])
    controller.reset(world)
    detected, stopped, positions = [], [], []
    for _ in range(3000):
        detected.append(world.region_aoi_seen.sum(axis=1).copy())
        actions = controller.act(world)
        stopped.append(controller.stopped.copy())
        positions.append(world.pos.copy())
        world.step(actions)
    detected, stopped = np.array(detected), np.array(stopped)
    assert stopped[-1].any(), "a random walk over a small map stalls within 3000 steps"
    for b in range(3):
        expected = next(
            (
                t
                for t in range(window, 3000, 100)
                if detected[t, b] - detected[t - window, b] < gain * detected[t, b]
            ),
            None,
        )
        first = int(np.argmax(stopped[:, b])) if stopped[:, b].any() else None
        assert first == expected, f"mission {b}"
        if first is not None:  # a stopped mission hovers to the end of its budget
            assert np.all(stopped[first:, b])
            assert all(np.array_equal(p[b], positions[first][b]) for p in positions[first:])


def test_the_stall_rule_refuses_a_window_that_is_not_a_multiple_of_its_check() -> None:
    import pytest

    from aoisearch.errors import ConfigError

    with pytest.raises(ConfigError, match="multiple of 100"):
        RegionController(_hover, _hover, stop_window=150)
