"""The compiled sigmoid and tanh give torch's CPU bits (where its kernels are the ones known)."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest
import torch

from aoisearch.agents.activations import sigmoid_run
from aoisearch.agents.blas import address, torch_vml_tanh
from aoisearch.agents.inference import _VECTOR_BLOCK
from aoisearch.agents.inference_kernels import VML_TANH, _vml_tanh, call_words

BLOCK = _VECTOR_BLOCK.get(torch.backends.cpu.get_cpu_capability())


@nb.njit
def _sigmoid_rows(values, block):  # pragma: no cover - jitted
    for r in range(values.shape[0]):
        sigmoid_run(values[r], block)


@nb.njit
def _tanh(functions, words, values, out):  # pragma: no cover - jitted
    _vml_tanh(functions, words, values, out, values.size)


def _spread(rng: np.random.Generator, count: int) -> np.ndarray:
    """Values over the whole float32 range: every 61st bit pattern (as many as fit) and normals
    at several scales, infinities and NaN."""
    bits = np.arange(0, 2**32, 61, dtype=np.uint64)[:count].astype(np.uint32).view(np.float32)
    scales = [rng.standard_normal(count // 8).astype(np.float32) * s for s in (0.01, 1, 10, 100)]
    special = np.array([np.inf, -np.inf, np.nan, 0.0, -0.0, 88.7, -88.7, 104.0, -104.0], np.float32)
    return np.concatenate([bits, *scales, special])


@pytest.mark.skipif(BLOCK is None, reason="torch's vectorised loops of this CPU are not known")
@pytest.mark.parametrize("width", [1, 31, 32, 110, 220])
def test_sigmoid_equals_torchs_in_place_sigmoid_bit_for_bit(width: int) -> None:
    torch.set_num_threads(1)
    x = _spread(np.random.default_rng(0), 2_000_000)
    rows = x.size // width
    x = np.concatenate([x[: rows * width].reshape(rows, width), np.zeros((rows, 3), np.float32)], 1)
    # runs of ``width`` elements, as the gates' views (torch merges the rows of a contiguous array)
    want = torch.from_numpy(x.copy())
    want[:, :width].sigmoid_()
    got = x.copy()
    assert BLOCK is not None
    _sigmoid_rows(got[:, :width], BLOCK)
    np.testing.assert_array_equal(got, want.numpy())


def test_vml_tanh_equals_torchs_tanh_bit_for_bit() -> None:
    tanh = torch_vml_tanh()
    if tanh is None:
        pytest.skip("torch exposes no vmstanh_")
    functions = np.zeros(2, np.uint64)
    functions[VML_TANH] = address(tanh)
    x = _spread(np.random.default_rng(1), 1_000_000)
    out = np.empty_like(x)
    _tanh(functions, call_words(), x, out)
    np.testing.assert_array_equal(out, torch.tanh(torch.from_numpy(x)).numpy())
