"""Several drones per mission: K = 1 is the single-drone world bit for bit; K > 1 shares the map.

The shared knowledge, the overlap and each drone's new cells are checked against a brute-force
replay of the drones' paths (plain NumPy, one footprint at a time).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.errors import ConfigError
from aoisearch.policies import make_policy
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.fleet import FleetWorld
from aoisearch.testing import check_world_invariants, random_map

STATE = ("pos", "steps", "done", "seen", "visits", "known", "region_flown", "region_imaged",
         "region_aoi_seen", "aoi_mass", "imaged_count", "flown_count", "ego_center",
         "local_target", "target_region", "hist_aoi", "hist_flown", "hist_imaged")  # fmt: skip

SCRIPTED = ("sweep", "lawnmower", "random", "frontier", "frontier-nearest", "greedy", "oracle",
            "viewplan", "rde")  # fmt: skip


def _maps(n: int = 3, size: tuple[int, int] = (30, 34)) -> list:
    return [random_map(*size, seed=i) for i in range(n)]


def _fly(world: World, method: str, steps: int) -> list[np.ndarray]:
    world.reset(
        np.arange(world.num_missions if not isinstance(world, FleetWorld) else world.missions) + 3
    )
    policy = make_policy(method)
    policy.reset(world)
    path = [world.pos.copy()]
    for _ in range(steps):
        world.step(policy.act(world))
        path.append(world.pos.copy())
    return path


@pytest.mark.parametrize("method", SCRIPTED)
def test_one_drone_per_mission_is_the_single_drone_world_bit_for_bit(method: str) -> None:
    config = WorldConfig(budget_steps=120)
    single, fleet = World(_maps(), 4, config), FleetWorld(_maps(), 4, config, drones=1)
    path_single = _fly(single, method, 125)
    path_fleet = _fly(fleet, method, 125)
    np.testing.assert_array_equal(np.stack(path_single), np.stack(path_fleet))
    for name in STATE:
        np.testing.assert_array_equal(getattr(single, name), getattr(fleet, name), err_msg=name)
    np.testing.assert_array_equal(fleet.mission_coverage, single.aoi_coverage)
    assert fleet.overlap.tolist() == [0, 0, 0, 0]
    obs_single, obs_fleet = single.observe(), fleet.observe()
    np.testing.assert_array_equal(obs_single.state, obs_fleet.state)
    np.testing.assert_array_equal(obs_single.ego, obs_fleet.ego)


def _replay(world: FleetWorld, paths: np.ndarray) -> dict[str, np.ndarray]:
    """Brute force: union of the footprints of each mission's drones along ``paths`` (T, D, 2)."""
    s = world.config.camera_half_size
    M, K, H, W = world.missions, world.drones, world.height, world.width
    seen = np.zeros((M, H, W), bool)
    imagers = np.zeros((M, K, H, W), bool)
    new_cells = np.zeros((len(paths), M * K), np.int64)
    for t, pos in enumerate(paths):
        for d, (r, c) in enumerate(pos):
            i, j = divmod(d, K)
            window = (slice(r - s, r + s + 1), slice(c - s, c + s + 1))
            new_cells[t, d] = (~seen[i][window]).sum()
            seen[i][window] = True
            imagers[i, j][window] = True
    truth = world.truth[world.map_index[world.lead]]
    return {
        "seen": seen,
        "overlap": (imagers.sum(axis=1) > 1).sum(axis=(1, 2)),
        "aoi_mass": (truth * seen).sum(axis=(1, 2), dtype=np.float64),
        "new_cells": new_cells,
    }


@settings(max_examples=15, deadline=None)
@given(
    drones=st.integers(2, 5),
    share=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_drones_share_the_mission_map_as_a_brute_force_replay_says(
    drones: int, share: bool, seed: int
) -> None:
    world = FleetWorld(_maps(2, (24, 26)), 3, WorldConfig(budget_steps=40), drones=drones,
                       share_cells=share)  # fmt: skip
    world.reset(np.arange(3) + seed)
    rng = np.random.default_rng(seed)
    paths, new = [world.pos.copy()], [world.imaged_count.copy() * 0]
    for _ in range(45):
        info = world.step(rng.integers(0, 5, world.num_missions))
        paths.append(world.pos.copy())
        new.append(info.new_cells.copy())
        check_world_invariants(world)
    ref = _replay(world, np.stack(paths))
    K = drones
    for i in range(world.missions):
        rows = slice(i * K, (i + 1) * K)
        assert (world.seen[rows] == ref["seen"][i]).all()  # every drone row holds the mission's map
        assert np.allclose(world.aoi_mass[rows], ref["aoi_mass"][i])
        assert len({world.known[d].tobytes() for d in range(i * K, (i + 1) * K)}) == 1
    np.testing.assert_array_equal(world.overlap, ref["overlap"])
    np.testing.assert_array_equal(np.stack(new)[1:], ref["new_cells"][1:])
    assert (world.steps == 40).all() and world.mission_done.all()
    assert (world.drone_steps == 40 * K).all() and (world.mission_steps == 40).all()
    if not share:
        for pos in paths:
            cells = pos.reshape(world.missions, K, 2)
            assert all(len(np.unique(c, axis=0)) == K for c in cells), "two drones on one cell"


def test_start_cells_are_distinct_and_the_first_is_the_single_drone_start() -> None:
    config = WorldConfig(budget_steps=10)
    fleet = FleetWorld(_maps(), 5, config, drones=4)
    fleet.reset(np.arange(5))
    single = World(_maps(), 5, config)
    single.reset(np.arange(5))
    cells = fleet.pos.reshape(5, 4, 2)
    np.testing.assert_array_equal(cells[:, 0], single.pos)
    assert all(len(np.unique(c, axis=0)) == 4 for c in cells)
    r0, r1, c0, c1 = fleet.start_box
    assert ((cells[:, 1:, 0] >= r0) & (cells[:, 1:, 0] <= r1)).all()
    assert ((cells[:, 1:, 1] >= c0) & (cells[:, 1:, 1] <= c1)).all()


@pytest.mark.parametrize("drones", [0, -1, 1.5, True, 200])
def test_a_bad_number_of_drones_is_refused(drones: object) -> None:
    with pytest.raises(ConfigError, match="drones per mission must be an integer in"):
        FleetWorld(_maps(), 2, drones=drones)  # type: ignore[arg-type]


def test_more_drones_than_start_cells_is_refused() -> None:
    config = WorldConfig(start_low=5, start_high=6)  # a 2 x 2 start box
    world = FleetWorld(_maps(), 2, config, drones=5)
    with pytest.raises(ConfigError, match=r"5 drones need 5 distinct start cells.*only 4"):
        world.reset([0, 1])
    FleetWorld(_maps(), 2, config, drones=4).reset([0, 1])


def test_explicit_starts_are_checked() -> None:
    world = FleetWorld(_maps(), 2, drones=2, share_cells=False)
    with pytest.raises(ConfigError, match=r"shape \(2, 2, 2\)"):
        world.reset([0, 1], starts=[[5, 5], [6, 6]])
    with pytest.raises(ConfigError, match="may not share a cell"):
        world.reset([0, 1], starts=[[[5, 5], [5, 5]], [[5, 5], [6, 6]]])
    with pytest.raises(ConfigError, match="must be flyable"):
        world.reset([0, 1], starts=[[[0, 0], [5, 5]], [[5, 5], [6, 6]]])


def test_resetting_one_mission_leaves_the_others_alone() -> None:
    world = FleetWorld(_maps(), 3, WorldConfig(budget_steps=50), drones=2)
    world.reset(np.arange(3))
    rng = np.random.default_rng(0)
    for _ in range(20):
        world.step(rng.integers(0, 5, world.num_missions))
    before = world.seen.copy(), world.overlap.copy()
    world.reset([9], missions=[1])
    assert (world.seen[[0, 1, 4, 5]] == before[0][[0, 1, 4, 5]]).all()
    assert world.overlap[0] == before[1][0] and world.overlap[2] == before[1][2]
    assert (world.steps[2:4] == 0).all() and (world.steps[[0, 1, 4, 5]] == 20).all()
    assert (world.imaged_count[2:4] == world.seen[2].sum()).all()


def test_mission_curves_under_return_to_home_are_read_from_the_last_drone_down() -> None:
    """Drones land a step apart; the mission's curve is every step's mission value to the end."""
    config = WorldConfig(budget_steps=120, return_home=True, reserve_steps=5)
    world = FleetWorld(_maps(), 4, config, drones=3)
    world.reset(np.arange(4) + 11)
    policy = make_policy("random")
    policy.reset(world)
    recorded = [world.mission_coverage.copy()]
    while not world.done.all():
        world.step(policy.act(world))
        recorded.append(world.mission_coverage.copy())
    steps = world.steps.reshape(4, 3)
    assert world.landed.all()
    np.testing.assert_array_equal(world.steps[world.curve_rows], steps.max(axis=1))
    for i in range(4):
        curve = world.mission_history(i)["aoi_coverage"]
        assert curve.shape == (steps[i].max() + 1,)
        np.testing.assert_allclose(curve, [r[i] for r in recorded][: curve.size], rtol=1e-6)
        full = world.hist_aoi[world.curve_rows[i]]  # held at the landing value to the budget
        np.testing.assert_array_equal(full[curve.size :], full[curve.size - 1])
