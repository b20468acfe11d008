"""The compiled inverse-CDF draw of the learned exploiter equals its NumPy form bit for bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.policies.learned import sample_logits, sample_logits_numpy

RESOLUTION = 1 << 24


@settings(max_examples=60, deadline=None)
@given(
    rows=st.integers(1, 70),
    scale=st.sampled_from([1e-3, 0.1, 1.0, 10.0, 300.0]),
    masked=st.floats(0.0, 0.6),
    seed=st.integers(0, 2**32 - 1),
)
def test_compiled_draw_equals_numpy(rows: int, scale: float, masked: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    logits = (rng.standard_normal((rows, 5)) * scale).astype(np.float32)
    logits[:, :4][rng.random((rows, 4)) < masked] = -np.inf  # moves into no-fly zones (hover never)
    ints = rng.integers(0, RESOLUTION, rows)
    ints[: rows // 4] = rng.choice([0, RESOLUTION - 1], rows // 4)  # both ends of the stream
    np.testing.assert_array_equal(
        sample_logits(logits, ints, RESOLUTION), sample_logits_numpy(logits, ints, RESOLUTION)
    )


def test_draws_follow_the_softmax() -> None:
    logits = np.log(np.array([[0.1, 0.2, 0.3, 0.15, 0.25]], np.float32)).repeat(20_000, 0)
    ints = np.random.default_rng(0).integers(0, RESOLUTION, 20_000)
    counts = np.bincount(sample_logits(logits, ints, RESOLUTION), minlength=5) / 20_000
    np.testing.assert_allclose(counts, [0.1, 0.2, 0.3, 0.15, 0.25], atol=0.012)
