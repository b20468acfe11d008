"""Greedy's incremental bookkeeping (view terms, block maxima, the imaged mean that greedy and RDE
share) equals a from-scratch recompute, and its bounded plan picks exactly the view of the full
scan (:func:`greedy_kernels.plan_views`, the brute force)."""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.policies import greedy_kernels, make_policy
from aoisearch.policies.imaged_mean import ImagedMean
from aoisearch.scenario import AoiMap
from aoisearch.scenario.zones import random_zones
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import random_map


def _world(seed: int, height: int, width: int, s: int, zones: int, batch: int) -> World:
    maps = []
    for k in range(2):
        base = random_map(height, width, seed + k)
        rng = np.random.default_rng(seed + k)
        nofly = random_zones(rng, (height, width), zones, (1.0, 3.0), 2) if zones and k else None
        maps.append(AoiMap(base.truth, base.detector, nofly=nofly))
    config = WorldConfig(
        camera_half_size=s, budget_steps=400, region_rows=1, region_cols=1,
        start_low=s, start_high=min(height, width) - s - 1,
    )  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zones cutting a start off: legal here
        world = World(maps, batch, config)
        world.reset(np.arange(batch) + seed)
    return world


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    height=st.integers(7, 45),
    width=st.integers(7, 45),
    s=st.integers(0, 2),
    radius=st.integers(0, 4),
    zones=st.integers(0, 4),
    steps=st.integers(0, 120),
    prior=st.sampled_from([None, 0.0, 0.4]),
)
def test_bounded_plans_and_running_sums_equal_full_recomputes(
    seed, height, width, s, radius, zones, steps, prior
) -> None:
    if min(height, width) < 2 * s + 3:
        return
    world = _world(seed, height, width, s, zones, batch=3)
    policy = make_policy("greedy", smoothing_radius=radius, replan_every=5, prior=prior)
    policy.reset(world)
    rng = np.random.default_rng(seed)
    for t in range(steps):
        actions = policy.act(world)
        if t % 7 == 3:  # off-plan moves: the views change away from the plan too
            actions = rng.integers(0, 5, world.num_missions)
        world.step(actions)
        if t == steps // 2:  # a mission restarts mid-run: its state is rebuilt in full
            world.reset([seed + 50], missions=[1])
    policy._refresh(world)
    B = world.num_missions
    everywhere = np.full((B, 2), max(world.height, world.width))
    fresh = make_policy("greedy", smoothing_radius=radius, prior=prior)
    fresh.reset(world)  # everything from scratch at the current state
    # the windows' summed-area tables round differently from the whole map's: equal to 1e-9
    np.testing.assert_allclose(policy.terms, fresh.terms, rtol=1e-9, atol=1e-12)
    maxima = np.zeros_like(policy.maxima)  # the block maxima of the cached terms, from scratch
    greedy_kernels.block_maxima(
        np.arange(B), np.arange(B), 0 * everywhere, everywhere, policy.terms, world.flyable,
        world.map_index, greedy_kernels.BLOCK, maxima,
    )  # fmt: skip
    np.testing.assert_array_equal(policy.maxima, maxima)
    if prior is None:  # the imaged mean's row sums, kept step by step, equal a recount
        np.testing.assert_array_equal(policy._mean.sums, ImagedMean(world).sums)
        np.testing.assert_array_equal(policy._mean.counts, ImagedMean(world).counts)
    means = np.zeros(B)
    greedy_kernels.seen_means(np.arange(B), world.seen, world.known, means)
    if prior is None:
        rows = policy._mean.means(np.arange(B))
        np.testing.assert_allclose(rows, means, rtol=1e-12, atol=0)
    # the bounded search chooses the full scan's view, for any prior, from any drone position
    missions = np.arange(B)
    slot, fields = world.travel_fields(missions)
    for p in (means, np.full(B, 0.0), np.full(B, 0.9)):
        full_t, full_g = np.zeros((B, 2), np.int64), np.zeros(B)
        bound_t, bound_g = np.zeros((B, 2), np.int64), np.zeros(B)
        args = (missions, missions, world.pos, policy.terms, p, 1e-3, world.flyable,
                world.map_index, slot, fields)  # fmt: skip
        no_claims = np.zeros((B, 0, 4), np.int64)  # one drone per mission
        greedy_kernels.plan_views(*args, no_claims, 0, full_t, full_g)
        greedy_kernels.plan_views_bounded(
            *args, policy.maxima, greedy_kernels.BLOCK, bound_t, bound_g
        )
        np.testing.assert_array_equal(bound_t, full_t)
        np.testing.assert_array_equal(bound_g, full_g)


def test_bounded_plan_breaks_ties_like_the_full_scan() -> None:
    # a map with no AoI: every view of equal travel ties; the first in row-major order wins
    world = _world(3, 40, 40, 1, 0, batch=2)
    policy = make_policy("greedy", smoothing_radius=0, prior=0.0)
    policy.reset(world)
    B = world.num_missions
    world.pos[:] = [[17, 17], [1, 1]]  # next to a block corner; in the map's corner
    terms = np.zeros_like(policy.terms)
    rows, cols = np.indices((40, 40))
    for b in range(B):  # U = 1 from 5 steps away on, A = C = 0: score bonus / (travel + 1)
        far = np.abs(rows - world.pos[b, 0]) + np.abs(cols - world.pos[b, 1]) >= 5
        terms[b, 2][far] = 1.0  # many views tie at travel 5, across several blocks
    maxima = np.zeros_like(policy.maxima)
    everywhere = np.full((B, 2), 40)
    greedy_kernels.block_maxima(
        np.arange(B), np.arange(B), 0 * everywhere, everywhere, terms, world.flyable,
        world.map_index, greedy_kernels.BLOCK, maxima,
    )  # fmt: skip
    slot, fields = world.travel_fields(np.arange(B))
    out = []
    for plan in (greedy_kernels.plan_views, greedy_kernels.plan_views_bounded):
        targets, gains = np.zeros((B, 2), np.int64), np.zeros(B)
        full = plan is greedy_kernels.plan_views
        extra = (np.zeros((B, 0, 4), np.int64), 0) if full else (maxima, greedy_kernels.BLOCK)
        missions = np.arange(B)
        plan(missions, missions, world.pos, terms, np.zeros(B), 1e-3, world.flyable,
             world.map_index, slot, fields, *extra, targets, gains)  # fmt: skip
        out.append(targets)
    np.testing.assert_array_equal(out[0], out[1])
    np.testing.assert_array_equal(out[0], [[12, 17], [1, 6]])  # the first of the ties
