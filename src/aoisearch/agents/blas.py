"""The matrix product and tanh that torch's CPU float32 calls run, for compiled kernels.

On CPU, ``torch.addmm(b, x, w, out=y)`` (float32, the default ``highest`` matmul precision) copies
the bias into ``y`` and calls the BLAS's Fortran ``sgemm_`` with beta = 1 (MKL in torch's Linux
wheels, linked into ``libtorch_cpu``). A Numba kernel that calls that same ``sgemm_`` with the same
arguments gets the same bits without torch's per-call dispatch (a few microseconds a call, more
than the arithmetic of the act-time networks' smaller layers).
:class:`~aoisearch.agents.inference.FusedActor` checks the bits on a probe forward before it uses
it and otherwise keeps torch's own calls. torch's ``tanh`` of float32 is MKL's ``vmsTanh`` (high
accuracy, denormals kept, errors ignored: :data:`VML_MODE`) on each contiguous run of elements.
"""

from __future__ import annotations

import ctypes
from functools import cache
from pathlib import Path
from typing import Any

import torch

VML_MODE = 0x2 | 0x100 | 0x140000
"""The mode torch passes to MKL's vector math: VML_HA | VML_ERRMODE_IGNORE | VML_FTZDAZ_OFF."""


@cache
def _torch_library() -> Any | None:
    if not torch.backends.mkl.is_available():
        return None
    try:
        return ctypes.CDLL(str(Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"))
    except OSError:
        return None


def _function(name: str, arguments: int) -> Any | None:
    library = _torch_library()
    function = getattr(library, name, None) if library is not None else None
    if function is None:
        return None
    function.argtypes = [ctypes.c_void_p] * arguments
    function.restype = None
    return function


@cache
def torch_vml_tanh() -> Any | None:
    """MKL's Fortran ``vmstanh_`` inside torch's CPU library (n, a, y, mode: pointers to int32,
    float32, float32, int64), or None where torch exposes none."""
    return _function("vmstanh_", 4)


@cache
def torch_sgemm() -> Any | None:
    """The ``sgemm_`` of the BLAS inside torch's CPU library as a ctypes function of 13 pointer
    arguments (column-major: transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc), or
    None where torch exposes none (no BLAS, another platform's library names)."""
    return _function("sgemm_", 13)


def address(function: Any) -> int:
    """The address of a ctypes function (what a compiled kernel calls it by)."""
    value = ctypes.cast(function, ctypes.c_void_p).value
    assert value is not None  # a function from a loaded library
    return value
