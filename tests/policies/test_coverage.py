"""Exact paths of the coverage baselines, and the lawnmower's steps to image a whole map."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.policies import make_policy
from aoisearch.policies.coverage import lawnmower_steps_to_image, pass_rows
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import check_policy, random_map


def _fly(name: str, height: int, width: int, starts, steps: int, s: int = 2, **options):
    config = WorldConfig(camera_half_size=s, budget_steps=steps, region_rows=1, region_cols=1)
    world = World([random_map(height, width, 0)], len(starts), config)
    world.reset(np.arange(len(starts)), starts=np.asarray(starts))
    policy = make_policy(name, **options)
    policy.reset(world)
    paths = [[tuple(p)] for p in world.pos.tolist()]
    while not world.done.all():
        world.step(policy.act(world))
        for b, p in enumerate(world.pos.tolist()):
            paths[b].append(tuple(p))
    return world, paths


def test_sweep_path_on_a_7x7_map_is_the_zigzag_it_claims() -> None:
    # allowed cells are rows/cols 2..4; the drone goes up, then left, then zigzags one row down
    _, (path,) = _fly("sweep", 7, 7, [(3, 3)], steps=13)
    expected = [
        (3, 3), (2, 3), (2, 2),  # to the top-left allowed cell, rows first
        (2, 3), (2, 4), (3, 4), (3, 3), (3, 2), (4, 2), (4, 3), (4, 4),  # the zigzag
        (4, 4), (4, 4), (4, 4),  # finished: hover
    ]  # fmt: skip
    assert path == expected


def test_sweep_zigzag_never_reflies_a_cell() -> None:
    world, (path,) = _fly("sweep", 12, 15, [(2, 2)], steps=400)
    H, W, s = 12, 15, 2
    zigzag = path[: (H - 2 * s) * (W - 2 * s)]
    assert len(set(zigzag)) == len(zigzag)  # every allowed cell once, none twice
    assert set(zigzag) == {(r, c) for r in range(s, H - s) for c in range(s, W - s)}
    assert world.flown_coverage[0] == pytest.approx((H - 2 * s) * (W - 2 * s) / (H * W))


def test_lawnmower_path_on_a_7x7_map() -> None:
    # two passes (rows 2 and 4, the footprint's 5 rows apart clamped to the last allowed row)
    _, (path,) = _fly("lawnmower", 7, 7, [(3, 3)], steps=10)
    expected = [
        (3, 3), (2, 3), (2, 2),  # nearest corner: all four tie, the top-left one wins
        (2, 3), (2, 4), (3, 4), (4, 4), (4, 3), (4, 2),
        (4, 2), (4, 2),
    ]  # fmt: skip
    assert path == expected


@pytest.mark.parametrize(
    ("height", "width", "start", "overlap"),
    [
        (30, 30, (3, 4), 0),  # top-left corner
        (30, 40, (25, 36), 0),  # bottom-right corner: passes go up and leftwards
        (32, 29, (4, 24), 0),  # top-right; 32 rows leave a remainder pass
        (33, 31, (27, 5), 1),  # bottom-left, with side overlap
        (60, 60, (20, 12), 2),
    ],
)
def test_lawnmower_images_the_whole_map_in_the_computed_steps(height, width, start, overlap):
    s = 2
    spacing = 2 * s + 1 - overlap
    corners = [(r, c) for r in (s, height - 1 - s) for c in (s, width - 1 - s)]
    approach = min(abs(start[0] - r) + abs(start[1] - c) for r, c in corners)
    # D + P (W - 2s - 1) + (H - 2s - 1), with P = 1 + ceil((H - 2s - 1) / d) passes
    num_passes = 1 + -(-(height - 2 * s - 1) // spacing)
    by_hand = approach + num_passes * (width - 2 * s - 1) + (height - 2 * s - 1)
    assert lawnmower_steps_to_image(height, width, s, spacing, approach) == by_hand
    assert len(pass_rows(s, height - 1 - s, spacing)) == num_passes
    world, _ = _fly("lawnmower", height, width, [start], steps=by_hand + 20, side_overlap=overlap)
    first_full = int(np.argmax(world.hist_imaged[0] >= 1.0))
    assert world.hist_imaged[0, -1] == 1.0
    assert first_full == by_hand


def test_lawnmower_on_the_paper_map_size_needs_about_6500_steps() -> None:
    # BRIEF §4: 36 passes of 175 moves plus 175 moves down = 6,475 steps after the corner
    assert lawnmower_steps_to_image(180, 180, 2, 5, 0) == 6475


def test_lawnmower_hovers_after_imaging_everything() -> None:
    world, (path,) = _fly("lawnmower", 12, 12, [(2, 2)], steps=100)
    end = lawnmower_steps_to_image(12, 12, 2, 5, 0)
    assert len(set(path[end:])) == 1
    assert world.imaged_area[0] == 1.0


def test_lawnmower_refuses_an_overlap_as_wide_as_the_footprint() -> None:
    from aoisearch.errors import ConfigError

    with pytest.raises(ConfigError, match="spacing"):
        _fly("lawnmower", 12, 12, [(2, 2)], steps=5, side_overlap=5)


@pytest.mark.parametrize("name", ["sweep", "lawnmower"])
def test_coverage_baselines_obey_the_world_rules(name: str) -> None:
    maps = [random_map(30, 30, 1), random_map(30, 30, 2)]
    config = WorldConfig(budget_steps=400, start_low=2, start_high=27)
    check_policy(make_policy(name), maps, num_missions=4, steps=400, config=config)


def test_batched_missions_fly_as_they_would_alone() -> None:
    starts = [(3, 4), (25, 26), (4, 25), (26, 3)]
    _, together = _fly("lawnmower", 30, 30, starts, steps=200)
    for b, start in enumerate(starts):
        _, (alone,) = _fly("lawnmower", 30, 30, [start], steps=200)
        assert alone == together[b]
