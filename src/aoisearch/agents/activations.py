"""torch's CPU ``sigmoid_`` and ``tanh`` of float32, bit for bit, inside compiled kernels.

On x86 torch computes ``sigmoid`` as 1 / (1 + exp(0 - x)) with its vectorised exp (SLEEF's
``expf_u10``: a degree-6 polynomial after a Cody-Waite reduction, every step a fused multiply-add)
on whole blocks of two vectors of each contiguous run of elements, and with libm's ``expf`` on the
run's last few elements (fewer than a block); :func:`sigmoid_run` does the same arithmetic in the
same places. ``tanh`` is MKL's ``vmsTanh`` (high accuracy) on each contiguous run, which a kernel
calls itself (:func:`aoisearch.agents.blas.torch_vml_tanh`).
:class:`~aoisearch.agents.inference.FusedActor` checks the bits against torch's own calls before
it uses them.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

_F32 = np.float32
_LOG2_E = _F32(1.442695040888963407359924681001892137426645954152985934135449406931)
_LN2_HIGH = _F32(0.693145751953125)  # ln 2 = _LN2_HIGH + _LN2_LOW, the high part exact in float32
_LN2_LOW = _F32(1.428606765330187045e-06)
_EXP_POLY = tuple(
    _F32(c)
    for c in (
        0.000198527617612853646278381, 0.00139304355252534151077271, 0.00833336077630519866943359,
        0.0416664853692054748535156, 0.166666671633720397949219, 0.5,
    )
)  # fmt: skip
_EXP_LOW, _EXP_HIGH = _F32(-104.0), _F32(100.0)  # below: 0, above: inf
_ROUND = _F32(1.5 * 2**23)


@intrinsic
def fma(typingctx: Any, x: Any, y: Any, z: Any) -> Any:  # pragma: no cover - compiled
    """x * y + z rounded once (float32), as the hardware's fused multiply-add."""
    sig = types.float32(types.float32, types.float32, types.float32)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        f = ir.FloatType()
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(f, [f, f, f]), "llvm.fma.f32"
        )
        return builder.call(fn, args)

    return sig, codegen


@intrinsic
def _float_from_bits(typingctx: Any, bits: Any) -> Any:  # pragma: no cover - compiled
    sig = types.float32(types.int32)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.FloatType())

    return sig, codegen


@nb.njit(cache=True, nogil=True, inline="always")
def _pow2(q):  # pragma: no cover - jitted
    """2**q for q in the normal exponent range (float32 built from its bits)."""
    return _float_from_bits(np.int32((q + np.int32(127)) << np.int32(23)))


@nb.njit(cache=True, nogil=True, inline="always")
def vector_exp(d):  # pragma: no cover - jitted
    """exp(d) of float32 as torch's vectorised exp computes each lane (SLEEF's expf_u10)."""
    # round half to even (as the vector conversion) by the float32 sum with 1.5 * 2**23, exact
    # for |d * log2 e| < 2**22 (beyond, the result is 0 or inf whatever q is)
    qf = (d * _LOG2_E + _ROUND) - _ROUND
    q = np.int32(qf)
    s = fma(qf, -_LN2_HIGH, d)
    s = fma(qf, -_LN2_LOW, s)
    u = _EXP_POLY[0]
    u = fma(u, s, _EXP_POLY[1])
    u = fma(u, s, _EXP_POLY[2])
    u = fma(u, s, _EXP_POLY[3])
    u = fma(u, s, _EXP_POLY[4])
    u = fma(u, s, _EXP_POLY[5])
    u = _F32(1.0) + fma(s * s, u, s)
    half = q >> np.int32(1)
    u = u * _pow2(half) * _pow2(q - half)  # 2**q in two steps: no overflow of the exponent
    if d < _EXP_LOW:
        u = _F32(0.0)
    if d > _EXP_HIGH:
        u = _F32(np.inf)
    return u


@nb.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division: the loop vectorises
def sigmoid_run(values, block):  # pragma: no cover - jitted
    """torch's in-place sigmoid of one contiguous run (1-D float32 view): the vectorised exp on
    its first whole blocks of ``block`` elements (two vectors), libm's on the rest."""
    whole = (values.shape[0] // block) * block
    for k in range(whole):
        values[k] = _F32(1.0) / (_F32(1.0) + vector_exp(_F32(0.0) - values[k]))
    for k in range(whole, values.shape[0]):
        values[k] = _F32(1.0) / (_F32(1.0) + np.exp(-values[k]))
