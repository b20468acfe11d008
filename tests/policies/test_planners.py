"""Frontier and greedy: their searches match plain NumPy, they obey the rules, they never stall."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.policies import greedy_kernels, kernels, make_policy
from aoisearch.policies.reference import (
    frontier_distance,
    greedy_cell_values,
    view_gains,
    view_scores,
)
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import check_policy, grid_map, random_map

SETTINGS = settings(max_examples=25, deadline=None)


def _random_state(seed: int, height: int, width: int, s: int, seen_fraction: float):
    rng = np.random.default_rng(seed)
    seen = rng.random((1, height, width)) < seen_fraction
    known = np.where(seen, rng.random((1, height, width)), -0.5).astype(np.float32)
    pos = np.array([[rng.integers(s, height - s), rng.integers(s, width - s)]], dtype=np.int64)
    return seen, known, pos


@SETTINGS
@given(
    st.integers(0, 10_000),
    st.integers(7, 30),
    st.integers(7, 30),
    st.integers(0, 2),
    st.integers(0, 4),
    st.integers(0, 60),
)
def test_greedy_cached_view_values_equal_a_full_numpy_recompute(
    seed, height, width, s, radius, steps
) -> None:
    config = WorldConfig(camera_half_size=s, budget_steps=100, region_rows=1, region_cols=1)
    world = World([random_map(height, width, seed)], 1, config)
    world.reset([seed])
    policy = make_policy("greedy", smoothing_radius=radius, replan_every=7)
    policy.reset(world)
    for _ in range(steps):  # the cache is updated step by step, around the drone
        world.step(policy.act(world))
    policy._refresh(world)
    prior, bonus, count = 0.3, 1e-3, policy.config.prior_count
    A, C, U = policy.terms[0]
    cached = A + prior * C + bonus * U
    values = greedy_cell_values(world.seen[0], world.known[0], radius, prior, count, bonus)
    expected = view_gains(values, s, world.flyable[0])
    allowed = np.isfinite(expected)
    np.testing.assert_allclose(cached[allowed], expected[allowed], rtol=1e-9, atol=1e-9)
    # and a plan picks a view as good as the best of a full scan
    targets, gains = np.zeros((1, 2), np.int64), np.zeros(1)
    slot, fields = world.travel_fields([0])
    greedy_kernels.plan_views(
        np.array([0]), np.array([0]), world.pos, policy.terms, np.array([prior]), bonus,
        world.flyable, world.map_index, slot, fields, np.zeros((1, 0, 4), np.int64), 0, targets,
        gains,
    )  # fmt: skip
    scores = view_scores(values, tuple(world.pos[0]), s, world.flyable[0])
    if scores.max() <= 0:
        assert tuple(targets[0]) == tuple(world.pos[0]) and gains[0] == 0.0
    else:
        assert scores[tuple(targets[0])] == pytest.approx(scores.max(), rel=1e-9)


@SETTINGS
@given(st.integers(0, 10_000), st.integers(7, 40), st.integers(7, 40), st.integers(0, 2))
def test_frontier_bfs_finds_a_nearest_frontier_view(seed, height, width, s) -> None:
    seen, _, pos = _random_state(seed, height, width, s, 0.97)
    targets = np.zeros((1, 2), dtype=np.int64)
    flyable = World([random_map(height, width, seed)], 1, WorldConfig(camera_half_size=s)).flyable
    kernels.frontier_targets(np.array([0]), pos, seen, s, flyable, np.zeros(1, np.int64), targets)
    expected = frontier_distance(seen[0], tuple(pos[0]), s, flyable[0])
    travel = int(np.abs(targets[0] - pos[0]).sum())
    if expected is None:
        assert travel == 0
    else:
        assert travel == expected
        r, c = targets[0]
        assert not seen[0, r - s : r + s + 1, c - s : c + s + 1].all()


def test_label_components_are_8_connected() -> None:
    mask = np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 0, 0], [1, 1, 0, 1]], dtype=np.bool_)
    labels, count = kernels.label_components(mask)
    assert count == 4  # the diagonal pair joins; the right column, bottom pair and corner apart
    assert labels[0, 0] == labels[1, 1]
    assert labels[0, 3] == labels[1, 3]
    assert labels[3, 0] == labels[3, 1]
    assert (labels[~mask] == -1).all()


@pytest.mark.parametrize("name", ["frontier", "greedy"])
def test_planners_never_stall_and_image_the_whole_map(name: str) -> None:
    maps = [random_map(30, 30, 3), random_map(30, 30, 4)]
    config = WorldConfig(budget_steps=900, start_low=2, start_high=27)
    # steps without a new cell are the flights across imaged ground to the next view: never
    # longer than the allowed area's diameter
    diameter = 2 * (30 - 2 * 2 - 1)
    report = check_policy(
        make_policy(name), maps, num_missions=3, steps=900, config=config, max_stall_steps=diameter
    )
    assert np.all(report.imaged_area == 1.0)


def _band_coverage(steps: int, **options) -> float:
    truth = np.zeros((30, 30), dtype=np.float32)
    truth[13:17, :] = 1.0  # an AoI band across the map, through the start
    config = WorldConfig(budget_steps=steps, region_rows=1, region_cols=1)
    world = World([grid_map(truth)], 1, config)
    world.reset([0], starts=[(15, 4)])
    policy = make_policy("greedy", **options)
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    return float(world.aoi_coverage[0])


def test_greedy_follows_the_aoi_it_has_seen() -> None:
    # the estimate from seen detector values pulls greedy along the band; the prior alone
    # (smoothing_radius 0) only maximises new cells and wanders off it
    informed = _band_coverage(60, prior=0.1)
    uninformed = _band_coverage(60, prior=0.1, smoothing_radius=0)
    assert informed > 0.9
    assert informed > uninformed + 0.3
