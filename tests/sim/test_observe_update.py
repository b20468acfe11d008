"""The world's own observation buffers, brought up to date in place, equal observations written
from scratch and the plain reference (:func:`aoisearch.sim.reference.observation`) bit for bit,
whatever happens between two calls."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aoisearch.errors import ConfigError
from aoisearch.sim import Action, EgoMode, World, WorldConfig
from aoisearch.sim import world as world_module
from aoisearch.sim.fleet import FleetWorld
from aoisearch.sim.reference import observation
from aoisearch.sim.world import Observation
from aoisearch.testing import random_map


@dataclass(frozen=True)
class _Zoned:
    truth: np.ndarray
    detector: np.ndarray
    nofly: np.ndarray


def _maps(seed: int) -> list[object]:
    rng = np.random.default_rng(seed)
    base = random_map(26, 31, seed)
    nofly = rng.random((26, 31)) < 0.12
    nofly[13, 15] = False
    return [random_map(26, 31, seed + 1), _Zoned(base.truth, base.detector, nofly)]


def _config(mark_drone: bool, binary: bool, s: int = 2) -> WorldConfig:
    # s = 2: 25-cell windows, wider than the map is high (every window sticks out); s = 1: 9-cell
    # windows, mostly inside the map
    return WorldConfig(
        camera_half_size=s,
        budget_steps=50,
        region_rows=3,
        region_cols=3,
        mark_drone=mark_drone,
        visit_encoding="binary" if binary else "graded",
    )


def _world(batch: int, seed: int, mark_drone: bool, binary: bool, s: int = 2) -> World:
    return World(_maps(seed), batch, _config(mark_drone, binary, s))


def _assert_reference(world: World, obs: Observation, show_target: bool = True) -> None:
    for row in range(world.num_missions):
        state, ego = observation(world, row, show_target)
        np.testing.assert_array_equal(obs.state[row], state, err_msg=f"state of row {row}")
        np.testing.assert_array_equal(obs.ego[row], ego, err_msg=f"m_t of row {row}")


def _from_scratch(world: World, show_target: bool = True) -> Observation:
    c = world.config
    out = Observation(
        state=np.empty((world.num_missions, c.state_size), np.float32),
        ego=np.empty((world.num_missions, c.ego_side, c.ego_side), np.float32),
    )
    return world.observe(out=out, missions=np.arange(world.num_missions), show_target=show_target)


@pytest.mark.parametrize("parallel", [False, True])
@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    batch=st.integers(1, 6),
    seed=st.integers(0, 10_000),
    mark_drone=st.booleans(),
    binary=st.booleans(),
    s=st.sampled_from([1, 2]),
    # per step: 0 step + observe, 1 step twice then observe (a gap of two), 2 retarget some,
    # 3 reset some, 4 observe twice, 5 observe listed missions only (the own buffer untouched)
    events=st.lists(st.integers(0, 5), min_size=1, max_size=60),
    # per observation: T_L's mark shown or not (an exploiter's m_t has none), in any order
    marks=st.lists(st.booleans(), min_size=1, max_size=8),
)
def test_updated_observations_equal_observations_from_scratch(
    batch: int,
    seed: int,
    mark_drone: bool,
    binary: bool,
    s: int,
    parallel: bool,
    events: list[int],
    marks: list[bool],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    if parallel:
        monkeypatch.setattr(world_module, "PARALLEL_MIN_MISSIONS", 0)
    world = _world(batch, seed, mark_drone, binary, s)
    rng = np.random.default_rng(seed)
    world.reset(np.arange(batch) + seed)
    world.set_targets(rng.integers(0, 9, batch), rng.integers(0, 3, batch))
    # the drone mostly keeps going one way: windows in navigate mode jump, in follow mode shift
    heading = rng.integers(0, 5, batch)
    for k, event in enumerate(events):
        show = marks[k % len(marks)]
        if event in (0, 1):
            for _ in range(event + 1):
                turn = rng.random(batch) < 0.3
                heading = np.where(turn, rng.integers(0, 5, batch), heading)
                world.step(heading)
        elif event == 2:
            some = np.flatnonzero(rng.random(batch) < 0.5)
            world.set_targets(
                rng.integers(0, 9, some.size), rng.integers(0, 3, some.size), missions=some
            )
        elif event == 3:
            some = np.flatnonzero(rng.random(batch) < 0.5)
            world.reset(rng.integers(0, 1000, some.size), missions=some)
        elif event == 4:
            world.observe(show_target=not show)
        else:
            world.observe(missions=rng.integers(0, batch, 3))
        own = world.observe(show_target=show)
        fresh = _from_scratch(world, show)
        np.testing.assert_array_equal(own.state, fresh.state)
        np.testing.assert_array_equal(own.ego, fresh.ego)
        _assert_reference(world, own, show)


@pytest.mark.parametrize("parallel", [False, True])
@settings(max_examples=20, deadline=None)
@given(
    missions=st.integers(1, 5),
    drones=st.integers(1, 3),
    seed=st.integers(0, 10_000),
    s=st.sampled_from([1, 2]),
    # per step: which rows to bring up to date (a controller's sub-policies each read their own
    # missions' rows, T_L's mark shown or not), the others falling behind by one step or more
    picks=st.lists(st.tuples(st.integers(0, 2**6 - 1), st.booleans()), min_size=1, max_size=40),
)
def test_rows_brought_up_to_date_equal_observations_from_scratch(
    missions: int, drones: int, seed: int, s: int, picks: list, parallel: bool
) -> None:
    original = world_module.PARALLEL_MIN_MISSIONS
    world_module.PARALLEL_MIN_MISSIONS = 0 if parallel else original
    try:
        config = _config(True, False, s)
        if drones == 1:
            world: World = World(_maps(seed), missions, config)
        else:
            world = FleetWorld(_maps(seed), missions, config, drones=drones)
        B = world.num_missions
        world.reset(np.arange(missions) + seed)
        rng = np.random.default_rng(seed)
        world.set_targets(rng.integers(0, 9, B), rng.integers(0, 3, B))
        first = np.arange(missions + 1) * drones  # a mission's rows: all brought up to date
        for bits, show in picks:
            world.step(rng.integers(0, 5, B))
            rows = np.flatnonzero([(bits >> (r % 6)) & 1 for r in range(B)])
            own = world.observe(show_target=show, update_only=rows)
            fresh = _from_scratch(world, show)
            groups = np.unique(np.searchsorted(first, rows, side="right") - 1)
            up = np.concatenate([np.arange(first[q], first[q + 1]) for q in groups] + [rows])
            np.testing.assert_array_equal(own.state[up], fresh.state[up])
            np.testing.assert_array_equal(own.ego[up], fresh.ego[up])
        _assert_reference(world, world.observe())  # every row, however far behind
    finally:
        world_module.PARALLEL_MIN_MISSIONS = original


def test_update_only_refuses_rows_outside_the_batch() -> None:
    world = _world(2, 0, True, False)
    world.reset([0, 1])
    with pytest.raises(ConfigError, match="update_only"):
        world.observe(update_only=[2])


def test_own_buffers_are_read_only_and_out_must_be_writeable() -> None:
    world = _world(2, 0, True, False)
    world.reset([0, 1])
    own = world.observe()
    with pytest.raises(ValueError, match="read-only"):
        own.ego[0, 0, 0] = 1.0
    with pytest.raises(ConfigError, match="writeable"):
        world.observe(out=own)


def test_a_restarted_mission_is_observed_afresh() -> None:
    # episode 1 observes the drone on A after one hover; episode 2 starts one cell left of A and
    # steps onto A: same step count, same cell, same window as the buffer's row, other knowledge
    world = _world(1, 1, True, False)
    world.reset([0], map_indices=[0], starts=[[12, 15]])
    world.step(np.array([Action.HOVER]))
    world.observe()
    world.reset([0], map_indices=[0], starts=[[12, 14]])
    world.step(np.array([Action.RIGHT]))
    assert world.steps[0] == 1 and tuple(world.pos[0]) == (12, 15)
    own = world.observe()
    fresh = _from_scratch(world)
    np.testing.assert_array_equal(own.ego, fresh.ego)
    np.testing.assert_array_equal(own.state, fresh.state)


def test_a_pickled_world_keeps_updating_its_own_observations() -> None:
    import pickle

    world = _world(2, 3, True, False)
    world.reset([0, 1])
    world.set_targets([4, 5])
    world.observe()
    copy = pickle.loads(pickle.dumps(world))
    for w in (world, copy):
        w.step(np.array([Action.RIGHT, Action.LEFT]))
    np.testing.assert_array_equal(copy.observe().ego, world.observe().ego)
    np.testing.assert_array_equal(copy.observe().ego, _from_scratch(copy).ego)


@pytest.mark.parametrize("parallel", [False, True])
@settings(max_examples=15, deadline=None)
@given(
    missions=st.integers(1, 3),
    drones=st.integers(2, 3),
    seed=st.integers(0, 10_000),
    s=st.sampled_from([1, 2]),
    steps=st.integers(1, 40),
)
def test_fleet_observations_equal_the_reference(
    missions: int, drones: int, seed: int, s: int, steps: int, parallel: bool
) -> None:
    # each drone's row shows the mission's shared M (imaged by every drone) around its own window
    original = world_module.PARALLEL_MIN_MISSIONS
    world_module.PARALLEL_MIN_MISSIONS = 0 if parallel else original
    try:
        world = FleetWorld(_maps(seed), missions, _config(True, False, s), drones=drones)
        world.reset(np.arange(missions) + seed)
        rng = np.random.default_rng(seed)
        world.set_targets(rng.integers(0, 9, world.num_missions), EgoMode.FOLLOW)
        for _ in range(steps):
            world.step(rng.integers(0, 5, world.num_missions))
            _assert_reference(world, world.observe())
    finally:
        world_module.PARALLEL_MIN_MISSIONS = original


@pytest.mark.parametrize("parallel", [False, True])
@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    missions=st.integers(1, 3),
    drones=st.integers(1, 3),
    seed=st.integers(0, 10_000),
    s=st.sampled_from([1, 2]),
    share_cells=st.booleans(),
    # as above: 0 step + observe, 1 step twice then observe, 2 retarget some drones, 3 reset
    # some missions, 4 observe twice, 5 observe listed rows only
    events=st.lists(st.integers(0, 5), min_size=1, max_size=50),
    marks=st.lists(st.booleans(), min_size=1, max_size=8),
)
def test_fleet_rows_brought_up_to_date_equal_the_reference(
    missions: int,
    drones: int,
    seed: int,
    s: int,
    share_cells: bool,
    events: list[int],
    marks: list[bool],
    monkeypatch: pytest.MonkeyPatch,
    parallel: bool,
) -> None:
    # windows that stay put (navigate mode) are updated in place with the footprints of every
    # drone of the mission; a row whose mission took two steps since is written afresh
    if parallel:
        monkeypatch.setattr(world_module, "PARALLEL_MIN_MISSIONS", 0)
    world = FleetWorld(
        _maps(seed), missions, _config(True, False, s), drones=drones, share_cells=share_cells
    )
    rows = world.num_missions
    rng = np.random.default_rng(seed)
    world.reset(np.arange(missions) + seed)
    world.set_targets(rng.integers(0, 9, rows), rng.integers(0, 3, rows))
    for k, event in enumerate(events):
        show = marks[k % len(marks)]
        if event in (0, 1):
            for _ in range(event + 1):
                world.step(rng.integers(0, 5, rows))
        elif event == 2:
            some = np.flatnonzero(rng.random(rows) < 0.5)
            world.set_targets(
                rng.integers(0, 9, some.size), rng.integers(0, 3, some.size), missions=some
            )
        elif event == 3:
            some = np.flatnonzero(rng.random(missions) < 0.5)
            world.reset(rng.integers(0, 1000, some.size), missions=some)
        elif event == 4:
            world.observe(show_target=not show)
        else:
            world.observe(missions=rng.integers(0, rows, 3))
        own = world.observe(show_target=show)
        fresh = _from_scratch(world, show)
        np.testing.assert_array_equal(own.state, fresh.state)
        np.testing.assert_array_equal(own.ego, fresh.ego)
        _assert_reference(world, own, show)


def test_a_window_following_the_drone_along_the_edges_equals_the_reference() -> None:
    # m_t follows the drone one cell a step in each of the four directions, along the map's edges
    # (off-map rows and columns come in and go out) and into its middle, with no-fly cells
    world = World(_maps(5), 1, _config(True, False, 1))
    world.reset([0], map_indices=[1], starts=[np.argwhere(world.flyable[1])[0]])
    moves = [Action.RIGHT] * 6 + [Action.FORWARD] * 6 + [Action.LEFT] * 4 + [Action.BACK] * 5
    for action in moves + [Action.RIGHT, Action.FORWARD] * 8:
        world.step(np.array([action]))
        _assert_reference(world, world.observe())
