"""The compiled per-mission random integers equal the NumPy splitmix64 form bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.policies.moves import (
    mission_random_ints,
    mission_random_ints_at,
    mission_random_ints_numpy,
)

_INT64 = st.integers(-(2**63), 2**63 - 1)


@settings(max_examples=60, deadline=None)
@given(
    seeds=st.lists(_INT64, min_size=0, max_size=40),
    counter=st.integers(0, 2**40),
    stream=st.integers(0, 2**32),
    high=st.sampled_from([1, 2, 5, 4096, 1 << 24, 2**62]),
)
def test_compiled_equals_numpy(seeds: list[int], counter: int, stream: int, high: int) -> None:
    s = np.array(seeds, dtype=np.int64)
    counters = counter + np.arange(s.size, dtype=np.int64) * 7919
    got = mission_random_ints(s, counters, stream, high)
    np.testing.assert_array_equal(got, mission_random_ints_numpy(s, counters, stream, high))
    assert got.dtype == np.int64 and got.shape == s.shape
    assert ((got >= 0) & (got < high)).all()


def test_broadcasts_and_keeps_the_shape() -> None:
    seeds = np.arange(12, dtype=np.int64).reshape(3, 4)
    got = mission_random_ints(seeds, np.int64(9), 3, 5)
    np.testing.assert_array_equal(got, mission_random_ints_numpy(seeds, np.int64(9), 3, 5))
    assert got.shape == (3, 4)
    unsigned = seeds.astype(np.uint64) ^ np.uint64(0xDEADBEEF12345678)  # a fleet's mixed seeds
    np.testing.assert_array_equal(
        mission_random_ints(unsigned, np.arange(4), 1, 5),
        mission_random_ints_numpy(unsigned, np.arange(4), 1, 5),
    )


def test_bad_bound_refused() -> None:
    with pytest.raises(ValueError, match="high > 0"):
        mission_random_ints(np.zeros(2, np.int64), np.zeros(2, np.int64), 0, 0)


@settings(max_examples=60, deadline=None)
@given(
    seeds=st.lists(_INT64, min_size=1, max_size=40),
    counter=st.integers(0, 2**40),
    stream=st.integers(0, 2**32),
    high=st.sampled_from([1, 5, 1 << 24, 2**62]),
    data=st.data(),
)
def test_draws_at_missions_equal_the_draws_of_their_rows(
    seeds: list[int], counter: int, stream: int, high: int, data: st.DataObject
) -> None:
    s = np.array(seeds, dtype=np.int64)
    counters = counter + np.arange(s.size, dtype=np.int64) * 7919
    missions = np.array(data.draw(st.lists(st.integers(0, s.size - 1), max_size=20)), np.int64)
    got = mission_random_ints_at(s, counters, missions, stream, high)
    want = mission_random_ints_numpy(s[missions], counters[missions], stream, high)
    np.testing.assert_array_equal(got, want)
    assert got.dtype == np.int64


def test_draws_at_missions_refuse_bad_indices_and_bounds() -> None:
    with pytest.raises(IndexError, match="missions"):
        mission_random_ints_at(np.zeros(2, np.int64), np.zeros(2, np.int64), np.array([2]), 0, 5)
    with pytest.raises(ValueError, match="high > 0"):
        mission_random_ints_at(np.zeros(2, np.int64), np.zeros(2, np.int64), np.array([0]), 0, 0)
