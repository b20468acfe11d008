"""The observations the two sub-policies need, on hand-built maps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.envs.config import AblationConfig
from aoisearch.envs.observations import observe_fresh
from aoisearch.errors import ConfigError
from aoisearch.sim import Action, EgoMode, SelectorConfig, World, WorldConfig
from aoisearch.sim.constants import DRONE_VALUE, OFF_MAP_VALUE, TARGET_VALUE, UNSEEN_VALUE
from aoisearch.testing import grid_map, random_map


def test_observation_holds_o_t_neighbour_visits_and_target_offset() -> None:
    world = World([random_map(40, 40, 3)], 1, WorldConfig())
    world.reset([0], starts=[[20, 20]])
    world.step(np.array([Action.RIGHT]))  # (20, 21); (20, 20) is now the left neighbour, visited
    world.step(np.array([Action.RIGHT]))  # (20, 22)
    world.step(np.array([Action.LEFT]))  # (20, 21): left visited once, right once
    obs = world.observe()
    np.testing.assert_array_equal(obs.state[0, :25], world.detector[0, 18:23, 19:24].ravel())
    # V of left, right, top, bottom, graded n / (n + 1)
    np.testing.assert_allclose(obs.state[0, 25:29], [0.5, 0.5, 0.0, 0.0])
    r, c = world.pos[0]
    np.testing.assert_array_equal(obs.state[0, 29:31], world.local_target[0] - [r, c])


def test_binary_visits_and_blocked_neighbours() -> None:
    world = World([random_map(20, 20, 3)], 1, WorldConfig(visit_encoding="binary"))
    world.reset([0], starts=[[2, 2]])  # the corner of the allowed area: left and top blocked
    world.step(np.array([Action.RIGHT]))
    world.step(np.array([Action.RIGHT]))
    world.step(np.array([Action.LEFT]))
    world.step(np.array([Action.LEFT]))  # back at (2, 2); right visited twice -> binary 1
    obs = world.observe()
    np.testing.assert_allclose(obs.state[0, 25:29], [1.0, 1.0, 1.0, 0.0])


def test_egocentric_map_marks_target_drone_unseen_and_off_map() -> None:
    truth = np.zeros((60, 60), dtype=np.float32)
    world = World([grid_map(truth)], 1, WorldConfig(region_rows=2, region_cols=2))
    world.reset([0], starts=[[5, 5]])
    world.set_targets([3], EgoMode.NAVIGATE)  # bottom-right region, centroid (44.5, 44.5)
    obs = world.observe()
    ego = obs.ego[0]
    # window rows/cols 5-12 .. 5+12 = -7 .. 17: the first 7 rows and columns are off the map
    assert np.all(ego[:7, :] == OFF_MAP_VALUE) and np.all(ego[:, :7] == OFF_MAP_VALUE)
    assert ego[12, 12] == DRONE_VALUE
    # T_L: the window cell closest to the centroid, i.e. the window's far corner (17, 17)
    np.testing.assert_array_equal(world.local_target[0], [17, 17])
    assert ego[24, 24] == TARGET_VALUE
    assert ego[11, 11] == 0.0  # cell (4, 4), imaged at the start: its detector value
    assert ego[20, 20] == UNSEEN_VALUE


def test_navigate_mode_recentres_on_reaching_the_local_target() -> None:
    truth = np.zeros((80, 80), dtype=np.float32)
    world = World([grid_map(truth)], 1, WorldConfig(region_rows=1, region_cols=2))
    world.reset([0], starts=[[40, 10]])
    world.set_targets([1], EgoMode.NAVIGATE)  # right region, centroid (39.5, 59.5) -> (40, 60)
    assert tuple(world.local_target[0]) == (40, 22)
    for _ in range(9):  # (40, 19): T_L not yet inside the 5 x 5 footprint
        info = world.step(np.array([Action.RIGHT]))
        assert not info.reached_target[0]
    assert tuple(world.ego_center[0]) == (40, 10)
    info = world.step(np.array([Action.RIGHT]))  # (40, 20): T_L at distance 2, inside
    assert info.reached_target[0]
    assert tuple(world.ego_center[0]) == (40, 20)
    assert tuple(world.local_target[0]) == (40, 32)


def test_exploit_mode_recentres_on_leaving_the_window() -> None:
    truth = np.zeros((80, 80), dtype=np.float32)
    world = World([grid_map(truth)], 1, WorldConfig())
    world.reset([0], starts=[[30, 30]])
    world.set_targets([4], EgoMode.EXPLOIT)
    for _ in range(12):
        world.step(np.array([Action.FORWARD]))
    assert tuple(world.ego_center[0]) == (30, 30)  # 12 rows away: still inside the window
    world.step(np.array([Action.FORWARD]))
    assert tuple(world.ego_center[0]) == (43, 30)


def test_selector_picks_the_obvious_region() -> None:
    truth = np.zeros((90, 90), dtype=np.float32)
    world = World([grid_map(truth)], 1, WorldConfig())
    world.reset([0], starts=[[15, 15]])
    # nothing known: the nearest region other than the current one wins (distance is a cost)
    assert world.select_regions()[0] in (1, 3)
    # AoI seen in the far region makes it the best
    world.region_aoi_seen[0, 8] = 40
    world.region_flown[0, 8] = 10
    assert world.select_regions()[0] == 8
    # without the AoI weight the far region loses again
    assert world.select_regions(SelectorConfig(aoi_weight=0.0))[0] != 8


def test_region_features_are_fractions_and_distances() -> None:
    world = World([random_map(90, 90, 1)], 2, WorldConfig())
    world.reset([0, 1], starts=[[15, 15], [45, 45]])
    alpha, beta, zeta = world.region_features()
    assert alpha.shape == (2, 9)
    assert alpha[0, 0] == pytest.approx(1 / 900)
    assert zeta[1, 4] == pytest.approx(np.hypot(45 - 44.5, 45 - 44.5))
    assert np.all(beta >= 0)


def test_imaged_and_remaining_measures_turn_away_from_exhausted_regions() -> None:
    truth = np.zeros((90, 90), dtype=np.float32)
    world = World([grid_map(truth)], 1, WorldConfig())
    world.reset([0], starts=[[45, 45]])
    # region 0: fully imaged, lots of AoI seen, little flown (a footprint-spaced sweep of it)
    world.region_imaged[0, 0] = 900
    world.region_flown[0, 0] = 180
    world.region_aoi_seen[0, 0] = 300
    # region 8: a tenth imaged, AoI seen at the same density
    world.region_imaged[0, 8] = 90
    world.region_flown[0, 8] = 18
    world.region_aoi_seen[0, 8] = 30
    tuned = SelectorConfig(coverage_measure="imaged", aoi_measure="remaining")
    # the authors' beta counts AoI per flown cell: the exhausted region scores as high as ever
    alpha, beta, _ = world.region_features()
    assert beta[0, 0] == pytest.approx(beta[0, 8])
    # imaged alpha and remaining beta send the drone to the region with AoI left to find
    scores = world.selector_scores(tuned)[0]
    assert scores[8] > scores[0] and world.select_regions(tuned)[0] != 0
    from aoisearch.sim.regions import measured_features

    a, b = measured_features(
        tuned, alpha, beta, world.region_imaged, world.region_aoi_seen, world.segmentation.num_cells
    )
    assert a[0, 0] == pytest.approx(1.0) and b[0, 0] == pytest.approx(0.0)
    assert b[0, 8] == pytest.approx(30 / 90 * 0.9)


@dataclass(frozen=True)
class _Zoned:
    truth: np.ndarray
    detector: np.ndarray
    nofly: np.ndarray


def _mixed_world(batch: int, seed: int) -> World:
    """Missions over an open map and a map with random no-fly cells, flown a few random steps."""
    rng = np.random.default_rng(seed)
    base = random_map(34, 30, seed)
    nofly = rng.random((34, 30)) < 0.15
    nofly[17, 15] = False
    maps = [random_map(34, 30, seed + 1), _Zoned(base.truth, base.detector, nofly)]
    world = World(maps, batch, WorldConfig(budget_steps=40))
    world.reset(np.arange(batch) + seed)
    world.set_targets(rng.integers(0, 9, batch), rng.integers(0, 3, batch))
    for _ in range(int(rng.integers(0, 25))):
        world.step(rng.integers(0, 5, batch))
    return world


@settings(max_examples=25, deadline=None)
@given(
    batch=st.integers(1, 9),
    seed=st.integers(0, 1000),
    picks=st.lists(st.integers(0, 8), max_size=12),
)
def test_observing_listed_missions_gives_their_rows_of_the_full_observation(
    batch: int, seed: int, picks: list[int]
) -> None:
    world = _mixed_world(batch, seed)
    idx = np.array([p % batch for p in picks], dtype=np.int64)  # any order, repeats allowed
    full = world.observe()
    full_state, full_ego = full.state.copy(), full.ego.copy()
    rows = world.observe(missions=idx)
    np.testing.assert_array_equal(rows.state, full_state[idx])
    np.testing.assert_array_equal(rows.ego, full_ego[idx])
    np.testing.assert_array_equal(world.action_mask(missions=idx), world.action_mask()[idx])
    np.testing.assert_array_equal(
        world.action_mask(zoned_only=True, missions=idx), world.action_mask(zoned_only=True)[idx]
    )
    ablations = [{}, {"no_visits": True}, {"binary_visits": True}, {"no_ego_map": True}]
    for ablation in map(lambda kw: AblationConfig(**kw), ablations):
        for navigate in (False, True):
            kw = {"with_offset": navigate, "show_target": navigate}
            all_state, all_ego = observe_fresh(world, ablation, **kw)
            state, ego = observe_fresh(world, ablation, missions=idx, **kw)
            np.testing.assert_array_equal(state, all_state[idx])
            np.testing.assert_array_equal(ego, all_ego[idx])


def test_observe_refuses_bad_rows() -> None:
    world = _mixed_world(3, 0)
    with pytest.raises(ConfigError, match="mission indices"):
        world.observe(missions=[0, 3])
    with pytest.raises(ConfigError, match="one row per observed mission"):
        world.observe(out=world.observe(), missions=[0])
