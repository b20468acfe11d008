"""The single-precision matrix product that torch's CPU ``addmm`` calls, for compiled kernels.

On CPU, ``torch.addmm(b, x, w, out=y)`` (float32, the default ``highest`` matmul precision) copies
the bias into ``y`` and calls the BLAS's Fortran ``sgemm_`` with beta = 1 (MKL in torch's Linux
wheels, linked into ``libtorch_cpu``). A Numba kernel that calls that same ``sgemm_`` with the same
arguments gets the same bits without torch's per-call dispatch (a few microseconds a call, more
than the arithmetic of the act-time networks' smaller layers).
:class:`~aoisearch.agents.inference.FusedActor` checks the bits on a probe forward before it uses
it and otherwise keeps torch's own calls.
"""

from __future__ import annotations

import ctypes
from functools import cache
from pathlib import Path
from typing import Any

import torch


@cache
def torch_sgemm() -> Any | None:
    """The ``sgemm_`` of the BLAS inside torch's CPU library as a ctypes function of 13 pointer
    arguments (column-major: transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc), or
    None where torch exposes none (no BLAS, another platform's library names)."""
    if not torch.backends.mkl.is_available():
        return None
    try:
        library = ctypes.CDLL(str(Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"))
        function = library.sgemm_
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.c_void_p] * 13
    function.restype = None
    return function
