"""RDE: belief, robustness, the Metropolis-Hastings sampler, and the policy on the world."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.errors import ConfigError
from aoisearch.policies import make_policy
from aoisearch.policies.kernels import rde_window_tables
from aoisearch.policies.rde import (
    RdeConfig,
    RdePolicy,
    acceptance_probability,
    box_offsets,
    diamond_offsets,
    footprint_probability,
    metropolis_hastings,
    new_aoi_belief,
    robustness,
    summed_area,
)
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import check_policy, grid_map, random_map


# ---------------------------------------------------------------- belief and robustness
def test_belief_of_unimaged_cells_is_the_shrunk_neighbourhood_mean() -> None:
    seen = np.zeros((1, 5, 5), dtype=bool)
    known = np.zeros((1, 5, 5), dtype=np.float32)
    seen[0, 2, 2], known[0, 2, 2] = True, 0.9
    seen[0, 0, 0], known[0, 0, 0] = True, 0.1
    belief = new_aoi_belief(seen, known, np.array([0.2]), radius=1, prior_count=2.0)
    assert belief[0, 2, 2] == 0.0 and belief[0, 0, 0] == 0.0  # imaged: nothing new
    assert belief[0, 1, 1] == pytest.approx((0.9 + 0.1 + 2 * 0.2) / (2 + 2))
    assert belief[0, 2, 3] == pytest.approx((0.9 + 2 * 0.2) / (1 + 2))
    assert belief[0, 4, 4] == pytest.approx(0.2)  # nothing imaged nearby: the prior


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    side_r=st.integers(1, 12),
    side_c=st.integers(1, 12),
    radius=st.integers(0, 5),
    prior_count=st.floats(0.1, 10.0),
    density=st.floats(0.0, 1.0),
)
def test_the_compiled_window_tables_equal_numpy_bit_for_bit(
    seed: int, side_r: int, side_c: int, radius: int, prior_count: float, density: float
) -> None:
    # the planner's compiled belief table of each window against summed_area(new_aoi_belief(.))
    rng = np.random.default_rng(seed)
    seen = rng.random((3, 14, 15)) < density
    known = rng.random((3, 14, 15)).astype(np.float32)
    missions = rng.integers(0, 3, 4)
    corner = np.stack(
        [rng.integers(0, 14 - side_r + 1, 4), rng.integers(0, 15 - side_c + 1, 4)], axis=1
    )
    prior = rng.random(4)
    out = np.empty((4, side_r + 1, side_c + 1))
    rde_window_tables(
        seen, known, missions, corner, side_r, side_c, prior, radius, prior_count, out
    )
    rows = corner[:, :1] + np.arange(side_r)
    cols = corner[:, 1:] + np.arange(side_c)
    index = (missions[:, None, None], rows[:, :, None], cols[:, None, :])
    expected = summed_area(new_aoi_belief(seen[index], known[index], prior, radius, prior_count))
    np.testing.assert_array_equal(out, expected)


def _footprint_grid(value: float, s: int = 1) -> np.ndarray:
    """A 7 x 7 belief grid whose footprint around (3, 3) holds ``value``, zero elsewhere."""
    grid = np.zeros((1, 7, 7))
    grid[0, 3 - s : 4 + s, 3 - s : 4 + s] = value
    return summed_area(grid)


@pytest.mark.parametrize(("value", "sign"), [(0.5, 1.0), (0.3, 0.0), (0.1, -1.0)])
def test_robustness_above_at_and_below_threshold(value: float, sign: float) -> None:
    cell = np.array([[[3, 3]]])
    prob = footprint_probability(_footprint_grid(value), cell, s=1)
    assert prob[0, 0] == pytest.approx(value)
    rho = robustness(prob, np.zeros_like(cell[..., 0]), threshold=0.3, discount=0.9)
    assert rho[0, 0] == pytest.approx(value - 0.3)  # no travel: P - theta exactly
    assert np.sign(np.round(rho[0, 0], 12)) == sign


def test_robustness_is_discounted_by_travel_time() -> None:
    table = _footprint_grid(0.8)
    prob = footprint_probability(table, np.array([[[3, 3]]]), s=1)
    near = robustness(prob, np.array([[0]]), threshold=0.3, discount=0.5)[0, 0]
    far = robustness(prob, np.array([[2]]), threshold=0.3, discount=0.5)[0, 0]
    assert near == pytest.approx(0.5)
    assert far == pytest.approx(0.8 * 0.25 - 0.3)  # satisfied near, violated two steps away
    assert far < 0 < near


def test_footprint_probability_counts_only_the_footprint() -> None:
    table = _footprint_grid(1.0, s=1)  # a 3 x 3 block of ones around (3, 3)
    cells = np.array([[[3, 3], [3, 4], [1, 1], [5, 5]]])
    np.testing.assert_allclose(
        footprint_probability(table, cells, s=1)[0], [1, 6 / 9, 1 / 9, 1 / 9]
    )


# ---------------------------------------------------------------- sampler
def test_acceptance_probability() -> None:
    cur = np.array([0.0, -1.0, 0.0, 2.0])
    prop = np.array([-1.0, 0.0, -np.inf, 2.0])
    np.testing.assert_allclose(acceptance_probability(cur, prop), [np.exp(-1.0), 1.0, 0.0, 1.0])


def test_offsets() -> None:
    assert len(diamond_offsets(2)) == 13 and np.abs(diamond_offsets(2)).sum(axis=1).max() == 2
    assert len(box_offsets(1)) == 8 and not np.any(np.all(box_offsets(1) == 0, axis=1))


def _toy_chains(log_pi: np.ndarray, num_chains: int, num_iterations: int, seed: int):
    """Chains on a 7 x 7 box (the whole box lies inside the horizon) with target exp(log_pi)."""
    rng = np.random.default_rng(seed)
    center = np.array([[3, 3]])
    start = rng.integers(0, 7, size=(1, num_chains, 2))
    draws = rng.random((num_iterations, 1, num_chains, 4))
    return metropolis_hastings(
        lambda cells: log_pi[cells[..., 0], cells[..., 1]],
        center, start, lambda cells: np.all((cells >= 0) & (cells <= 6), axis=-1),
        lambda i: draws[i],
        horizon=12, num_iterations=num_iterations, proposal_radius=1, jump_probability=0.2,
    )  # fmt: skip


def test_sampler_reaches_the_target_distribution() -> None:
    rng = np.random.default_rng(1)
    log_pi = rng.normal(scale=1.0, size=(7, 7))
    target = np.exp(log_pi) / np.exp(log_pi).sum()
    chains = _toy_chains(log_pi, num_chains=20_000, num_iterations=60, seed=2)
    final = chains.cells[0, :, -1]
    counts = np.bincount(final[:, 0] * 7 + final[:, 1], minlength=49) / len(final)
    tv = 0.5 * np.abs(counts - target.ravel()).sum()
    assert tv < 0.03, tv
    uniform_tv = 0.5 * np.abs(counts - 1 / 49).sum()
    assert uniform_tv > 0.15  # the test can tell the target from a wrong density
    # states are only ever in the support and the log densities match the states
    np.testing.assert_allclose(
        chains.log_density[0], log_pi[chains.cells[0, ..., 0], chains.cells[0, ..., 1]]
    )


def test_acceptance_rate_of_a_uniform_target_is_the_chance_of_a_proposal_in_the_support() -> None:
    chains = _toy_chains(np.zeros((7, 7)), num_chains=5_000, num_iterations=40, seed=3)
    rate = chains.accepted.sum() / (5_000 * 40)
    # stationary = uniform; a local proposal lands inside the box with mean probability over
    # cells of (#in-box neighbours / 8); a jump, uniform on the 12-diamond around (3, 3) (313
    # cells), lands in the 49 cells of the box
    cells = np.stack(np.meshgrid(np.arange(7), np.arange(7), indexing="ij"), -1).reshape(-1, 2)
    nb = cells[:, None, :] + box_offsets(1)[None]
    inside = np.all((nb >= 0) & (nb <= 6), axis=-1).mean(axis=1).mean()
    assert len(diamond_offsets(12)) == 313
    assert rate == pytest.approx(0.8 * inside + 0.2 * 49 / 313, abs=0.01)


def test_uphill_proposals_are_always_accepted() -> None:
    log_pi = np.tile(np.arange(7.0) * 100.0, (7, 1))  # steeply increasing in the column
    chains = _toy_chains(log_pi, num_chains=200, num_iterations=60, seed=4)
    assert np.all(chains.cells[0, :, -1, 1] == 6)  # every chain climbed to the last column


# ---------------------------------------------------------------- the policy
def test_rde_obeys_the_world_rules_and_never_stalls() -> None:
    maps = [random_map(40, 40, seed=i) for i in range(2)]
    config = RdeConfig(horizon=10)
    report = check_policy(RdePolicy(config), maps, num_missions=3, steps=400,
                          max_stall_steps=40 + 40)  # fmt: skip
    assert np.all(report.imaged_area > 0.5)


def test_rde_images_the_whole_small_map() -> None:
    maps = [random_map(20, 24, seed=5)]
    report = check_policy(
        RdePolicy(RdeConfig(horizon=8)), maps, num_missions=2, steps=600, max_stall_steps=44
    )
    np.testing.assert_allclose(report.imaged_area, 1.0)


def test_rde_goes_for_seen_aoi_before_empty_ground() -> None:
    truth = np.zeros((30, 30), dtype=np.float32)
    truth[10:16, 8:14] = 1.0  # a patch just beside the start footprint
    world = World([grid_map(truth)], 1, WorldConfig(budget_steps=40))
    world.reset([0], starts=[[12, 6]])  # the footprint's right column images the patch's edge
    policy = RdePolicy(RdeConfig(horizon=10))
    policy.reset(world)
    assert policy.best_robustness[0] > 0  # the spec is satisfiable next to seen AoI
    first_target = policy.targets[0].copy()
    assert 8 <= first_target[1] <= 13 + 2  # its footprint lies on the patch
    for _ in range(6):
        world.step(policy.act(world))
    assert world.aoi_coverage[0] > 0.8  # straight into the patch, not over empty ground
    for _ in range(14):
        world.step(policy.act(world))
    assert world.aoi_coverage[0] > 0.9


def test_a_mission_flies_the_same_path_alone_or_in_a_batch() -> None:
    maps = [random_map(32, 32, seed=i) for i in range(3)]
    paths = []
    for num in (1, 3):
        world = World(maps, num, WorldConfig(budget_steps=150))
        world.reset(np.arange(7, 7 + num), np.arange(num))
        policy = RdePolicy()
        policy.reset(world)
        trail = []
        while not world.done.all():
            world.step(policy.act(world))
            trail.append(world.pos[0].copy())
        paths.append(np.array(trail))
    np.testing.assert_array_equal(paths[0], paths[1])


def test_registered_and_validated() -> None:
    assert make_policy("rde").name == "rde"
    with pytest.raises(ConfigError, match="horizon"):
        make_policy("rde", horizon=0)
    with pytest.raises(ConfigError, match="temperature"):
        RdeConfig(temperature=0.0)
