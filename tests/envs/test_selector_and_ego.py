"""The selector on maps where the right region is obvious, and the re-centring of m_t."""

from __future__ import annotations

import numpy as np

from aoisearch.envs.config import ExploitEnvConfig, NavigateEnvConfig
from aoisearch.envs.exploit import ExploitEnv
from aoisearch.envs.navigate import NavigateEnv
from aoisearch.sim import Action, WorldConfig
from aoisearch.sim.constants import DRONE_VALUE, TARGET_VALUE

from .conftest import grid

R, D, U, L, H = Action.RIGHT, Action.FORWARD, Action.BACK, Action.LEFT, Action.HOVER
WORLD = WorldConfig(budget_steps=2000)
# 40 x 40, 3 x 3 regions of rows/cols 0-13, 14-26, 27-39; region k = 3 * row + col


def next_target(cells: dict, start: tuple[int, int], path: list[int]) -> int:
    """Fly ``path`` from ``start``, then let the next (carried) episode pick its target."""
    env = NavigateEnv(NavigateEnvConfig(world=WORLD), maps=[grid(40, cells)])
    env.reset(seed=0, options={"start": start, "target_region": 8})
    for a in path:
        env.step(int(a))
    _, info = env.reset()  # same mission, knowledge carried over
    assert info["step"] == len(path)
    return int(info["target_region"])


def test_selector_goes_where_aoi_was_seen() -> None:
    right = {(r, c): 1.0 for r in range(8, 13) for c in (14, 15)}  # region 1, by the border
    below = {(r, c): 1.0 for r in (14, 15) for c in range(8, 13)}  # region 3
    assert next_target(right, (10, 11), [R]) == 1  # (10, 12) images column 14
    assert next_target(below, (11, 10), [D]) == 3  # (12, 10) images row 14


def test_selector_avoids_covered_regions_and_prefers_near_ones() -> None:
    # From (7, 7) regions 1 and 3 are equally far; fly through region 1 and come back.
    path = [R] * 14 + [L] * 14
    assert next_target({}, (7, 7), path) == 3
    assert next_target({}, (7, 7), [D] * 14 + [U] * 14) == 1
    assert next_target({}, (3, 11), []) == 1  # nearest centroid (6.5, 20)
    assert next_target({}, (11, 3), []) == 3


def drone_cell(ego: np.ndarray) -> tuple[int, int]:
    where = np.argwhere(ego == DRONE_VALUE)
    assert where.shape == (1, 2)
    return int(where[0, 0]), int(where[0, 1])


def test_navigate_ego_map_recentres_on_reaching_the_local_target() -> None:
    env = NavigateEnv(NavigateEnvConfig(world=WORLD), maps=[grid(80)])
    obs, _ = env.reset(seed=0, options={"start": (13, 13), "target_region": 2})
    assert drone_cell(obs["ego"]) == (12, 12)
    assert obs["ego"][12, 24] == TARGET_VALUE  # T_L = (13, 25)
    for k in range(1, 10):
        obs, *_ = env.step(R)
        assert drone_cell(obs["ego"]) == (12, 12 + k)  # the window stays, the drone moves
        assert obs["ego"][12, 24] == TARGET_VALUE
    obs, reward, *_ = env.step(R)  # T_L inside the footprint: re-centred on the drone
    assert reward == 700.0
    assert drone_cell(obs["ego"]) == (12, 12)
    assert obs["ego"][12, 24] == TARGET_VALUE and obs["state"][-2:].tolist() == [0.0, 12.0]
    # the cells imaged so far now sit left of the centre
    assert np.all(obs["ego"][10:15, 0:12] >= 0.0)


def test_exploit_ego_map_recentres_when_the_drone_leaves_it() -> None:
    env = ExploitEnv(ExploitEnvConfig(world=WORLD), maps=[grid(80)])
    obs, _ = env.reset(seed=0, options={"start": (40, 20)})
    assert drone_cell(obs["ego"]) == (12, 12)
    for k in range(1, 13):
        obs, *_ = env.step(R)
        assert drone_cell(obs["ego"]) == (12, 12 + k)
        assert not np.any(obs["ego"] == TARGET_VALUE)  # no T_L in exploitation
    obs, *_ = env.step(R)  # 13 cells from the centre: out of the window, new one around it
    assert drone_cell(obs["ego"]) == (12, 12)
    for k in range(1, 4):
        obs, *_ = env.step(U)
        assert drone_cell(obs["ego"]) == (12 - k, 12)


def test_selector_kernel_equals_the_worlds_numpy_selector() -> None:
    from aoisearch.sim import SelectorConfig, World
    from aoisearch.sim.regions import region_features, region_scores
    from aoisearch.sim.selector import best_regions

    from .conftest import blob_maps

    world = World(blob_maps(3, size=60), 16, WorldConfig(region_rows=4, region_cols=3))
    world.reset(np.arange(16))
    rng = np.random.default_rng(0)
    configs = [SelectorConfig(), SelectorConfig(coverage_weight=-10.0, distance_weight=-0.5)]
    for t in range(300):
        world.step(rng.integers(0, 5, size=16))
        if t % 50:
            continue
        alpha, beta, zeta = region_features(
            world.region_flown, world.region_aoi_seen, world.segmentation.num_cells,
            world.segmentation.centroids, world.pos,
        )  # fmt: skip
        for cfg in configs:
            scores = region_scores(alpha, beta, zeta, world.current_region, cfg)
            everyone = np.arange(16)
            assert np.array_equal(best_regions(world, everyone, cfg, False), scores.argmax(1))
            assert np.array_equal(world.select_regions(cfg), scores.argmax(1))
            scores[everyone, world.current_region] = -np.inf
            assert np.array_equal(best_regions(world, everyone, cfg, True), scores.argmax(1))
