"""The tasks over K drones (envs/fleet_start.py): the fleet's global view and its starts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.envs import kernels
from aoisearch.envs.config import MissionEnvConfig, NavigateEnvConfig, StartConfig
from aoisearch.envs.fleet_start import FleetStarter
from aoisearch.envs.mission import MissionTask
from aoisearch.envs.navigate import NavigateTask
from aoisearch.errors import ConfigError
from aoisearch.sim import WorldConfig
from aoisearch.sim.selector import best_regions

from .conftest import blob_maps

_MAPS = blob_maps(2, size=24, seed=3)


@settings(max_examples=25, deadline=None)
@given(
    drones=st.integers(1, 4),
    missions=st.integers(1, 2),
    share_cells=st.booleans(),
    return_home=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_the_fleet_global_view_equals_a_full_recount(
    drones: int, missions: int, share_cells: bool, return_home: bool, seed: int
) -> None:
    """Every drone row's view == full_view of the shared knowledge, with drones held at random."""
    world = WorldConfig(budget_steps=60, start_low=2, start_high=9, return_home=return_home)
    config = MissionEnvConfig(world=world, global_block=5)
    task = MissionTask(config, _MAPS, missions, drones=drones, share_cells=share_cells)
    w = task.world
    rows = np.arange(w.num_missions)
    rng = np.random.default_rng(seed)
    gens = [np.random.default_rng(seed + i) for i in rows]
    task.reset_missions(rows, gens, np.ones(rows.size, dtype=np.bool_), None)
    for _ in range(70):
        hold = np.flatnonzero(rng.random(rows.size) < 0.3)
        task.step(rng.integers(0, 5, size=rows.size), hold)
        again = np.zeros_like(task.view)
        kernels.full_view(rows, 5, w.seen, w.visits, w.known, task.inv_cells, again)
        np.testing.assert_allclose(task.view, again, atol=1e-5)


def test_a_fleet_mission_restarts_when_any_drone_has_spent_its_budget() -> None:
    world = WorldConfig(budget_steps=30, start_low=2, start_high=12)
    task = NavigateTask(NavigateEnvConfig(world=world), _MAPS, 1, drones=2)
    rows, gens = np.arange(2), [np.random.default_rng(0)] * 2
    task.reset_missions(rows, gens, np.ones(2, dtype=np.bool_), None)
    seed = int(task.world.seeds[0])
    for _ in range(30):  # drone 1 is held: only drone 0 spends its budget
        task.step(np.zeros(2, dtype=np.int64), np.array([1]))
    assert task.world.done.tolist() == [True, False]
    task.reset_missions(rows, gens, np.zeros(2, dtype=np.bool_), None)
    assert task.world.steps.max() == 0 and int(task.world.seeds[0]) != seed


def test_the_starter_takes_whole_missions_only() -> None:
    task = NavigateTask(NavigateEnvConfig(world=WorldConfig()), _MAPS, 2, drones=3)
    assert isinstance(task.starter, FleetStarter)
    gens = [np.random.default_rng(0)] * 2
    with pytest.raises(ConfigError, match="starts with all its 3 drones"):
        task.reset_missions(np.array([0, 1]), gens, np.ones(2, dtype=np.bool_), None)


def test_a_warm_up_flies_every_drone_its_own_walk() -> None:
    start = StartConfig(warmup_max_steps=40, carry_knowledge=False)
    world = WorldConfig(budget_steps=200, start_low=2, start_high=12)
    task = NavigateTask(NavigateEnvConfig(world=world, start=start), _MAPS, 1, drones=4)
    rows = np.arange(4)
    walked = []
    for s in range(5):
        task.reset_missions(rows, [np.random.default_rng(s)] * 4, np.ones(4, np.bool_), None)
        walked.append(task.world.steps.copy())
    walked = np.array(walked)
    assert walked.max() > 0 and walked.max() <= 40
    assert len({tuple(w) for w in walked}) > 1  # lengths differ by drone and by seed
    assert (walked.std(axis=1) > 0).any()


def test_drones_starting_legs_together_choose_distinct_regions_in_drone_order() -> None:
    world = WorldConfig(start_low=2, start_high=12, region_rows=2, region_cols=2)
    task = NavigateTask(NavigateEnvConfig(world=world), _MAPS, 2, drones=3)
    rows = np.arange(6)
    task.reset_missions(rows, [np.random.default_rng(4)] * 6, np.ones(6, np.bool_), None)
    w = task.world
    targets = w.target_region.reshape(2, 3)
    assert all(len(set(t)) == 3 for t in targets)
    assert (targets != w.current_region.reshape(2, 3)).all()  # exclude_current_region holds
    alone = best_regions(w, w.lead, NavigateEnvConfig().selector, True)
    np.testing.assert_array_equal(targets[:, 0], alone)  # drone 0 chooses as a lone drone
    task = NavigateTask(NavigateEnvConfig(world=world), _MAPS, 1, drones=5)  # 5 drones, 4 regions
    task.reset_missions(np.arange(5), [np.random.default_rng(0)] * 5, np.ones(5, np.bool_), None)
    assert len(set(task.world.target_region[:3])) == 3
