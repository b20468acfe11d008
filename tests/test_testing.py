"""The shipped checkers catch the faults they claim to catch."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.sim import Action, World
from aoisearch.testing import check_policy, random_map


class _Right:
    name = "right"
    uses_ground_truth = False

    def reset(self, world: World) -> None:
        pass

    def act(self, world: World) -> np.ndarray:
        return np.full(world.num_missions, int(Action.RIGHT), dtype=np.int64)


class _Cheat(_Right):
    name = "cheat"

    def act(self, world: World) -> np.ndarray:
        # moves towards the side with more ground-truth AoI: reads what it must not
        r = world.pos[:, 0]
        up = np.array(
            [world.truth[m, :row].sum() for m, row in zip(world.map_index, r, strict=True)]
        )
        down = np.array(
            [world.truth[m, row:].sum() for m, row in zip(world.map_index, r, strict=True)]
        )
        return np.where(up > down, int(Action.BACK), int(Action.FORWARD)).astype(np.int64)


class _BadShape(_Right):
    name = "bad-shape"

    def act(self, world: World) -> np.ndarray:
        return np.zeros(world.num_missions + 1, dtype=np.int64)


def test_an_honest_policy_passes_and_a_stall_is_measured() -> None:
    maps = [random_map(20, 20, 0)]
    report = check_policy(_Right(), maps, num_missions=2, steps=40)
    assert report.steps == 40
    # it hits the right border after at most 15 moves and then stalls there
    assert report.longest_stall >= 20
    with pytest.raises(AssertionError, match="without imaging a new cell"):
        check_policy(_Right(), maps, num_missions=2, steps=40, max_stall_steps=10)


def test_a_policy_reading_the_ground_truth_is_caught() -> None:
    with pytest.raises(AssertionError, match="reads truth"):
        check_policy(_Cheat(), [random_map(30, 30, 1)], num_missions=2, steps=30)


def test_a_wrong_action_shape_is_caught() -> None:
    with pytest.raises(AssertionError, match="shape"):
        check_policy(_BadShape(), [random_map(20, 20, 0)], num_missions=2, steps=5)
