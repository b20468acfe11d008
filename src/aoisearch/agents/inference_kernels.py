"""Compiled parts of :class:`~aoisearch.agents.inference.FusedActor`'s forward.

The actor keeps its input, hidden and output buffers in one flat float32 array (``scratch``) and
the weights in another (``params``); a *program* (an int64 table, one row per linear layer, columns
``PROGRAM_COLUMNS``) says where each layer reads, writes and finds its weights. A layer is what
``torch.addmm(b, x, W^T, out=y)`` does on CPU: the bias copied into y, then the BLAS's ``sgemm_``
with beta = 1 (:mod:`aoisearch.agents.blas`), with W^T given as the transposed view of W (few rows)
or its contiguous copy (from ``DENSE_MIN_ROWS`` rows) as torch was given it; so the results are
torch's bits. The LSTM cell computes what torch's in-place activations compute on the same views
(:mod:`aoisearch.agents.activations`). C functions are called by address (:func:`call_c`).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from aoisearch.agents.activations import fma, sigmoid_run
from aoisearch.agents.blas import VML_MODE
from aoisearch.sim.constants import DRONE_VALUE, UNSEEN_VALUE
from aoisearch.types import Int32Array

_DRONE = np.float32(DRONE_VALUE)
_UNSEEN = np.float32(UNSEEN_VALUE)

PROGRAM_COLUMNS = (
    "in_offset", "in_stride", "in_width", "out_offset", "out_stride", "out_width",
    "weight_rows", "weight_cols", "bias", "relu",
)  # fmt: skip
"""A program row: the layer's input (offset into scratch, row stride, width K), its output (offset,
row stride, width O), its weights in params (W as (O, K) rows: torch's transposed view; W^T as
(K, O) rows: the contiguous copy), its bias in params (-1: add to what the output holds, as
``addmm_``) and whether a ReLU follows."""

SLOTS = (
    "capacity", "state", "ego", "h", "c", "gates", "hidden", "num_before_gates", "bias_hh",
    "state_width", "ego_width", "hidden_size",
)  # fmt: skip
"""The entries of the int64 ``slots`` array the forward kernels read: the buffers' row capacity,
the offsets into scratch of the gathered inputs (state, ego, h, c), of the LSTM gates and of the
head's input, how many program rows run before the gates (all of them without an LSTM), the
offset in params of b_hh (-1: no LSTM), and the widths of the state, ego and h rows."""
_CAP, _STATE, _EGO, _H, _C, _GATES, _HIDDEN, _BEFORE, _B_HH, _STATE_W, _EGO_W, _HSIZE = range(
    len(SLOTS)
)


@nb.njit(cache=True, nogil=True)
def gather_inputs(
    state, ego, rows, idx, starts, h, c, scale, center, out_state, out_ego, out_h, out_c
):  # pragma: no cover - jitted
    """Copy the observations of the missions ``idx`` (row ``rows[r]`` of ``state``/``ego`` is
    mission ``idx[r]``) and their recurrent state into the network's input buffers (n rows each).

    The first ``len(scale)`` state entries are taken, scaled by ``scale``; m_t is re-centred on
    its drone mark when ``center`` (cells shifted in from beyond the window read UNSEEN_VALUE, as
    networks.center_on_drone); the recurrent state is zeroed where ``starts``. Returns False
    (and copies nothing) when a row lies outside ``state`` or ``ego``.
    """
    for r in range(rows.shape[0]):
        if not (0 <= rows[r] < state.shape[0] and rows[r] < ego.shape[0]):
            return False
    side = ego.shape[1]
    half = side // 2
    for r in range(idx.shape[0]):
        b = idx[r]
        q = rows[r]
        for k in range(scale.shape[0]):
            out_state[r, k] = state[q, k] * scale[k]
        d_row, d_col = 0, 0
        if center:  # the first drone mark in row-major order
            for i in range(side):
                marks = 0
                for j in range(side):  # a count, not a search: it vectorises
                    marks += ego[q, i, j] == _DRONE
                if marks:
                    for j in range(side):
                        if ego[q, i, j] == _DRONE:
                            d_row, d_col = i - half, j - half
                            break
                    break
        for i in range(side):
            ii = i + d_row
            for j in range(side):
                jj = j + d_col
                inside = 0 <= ii < side and 0 <= jj < side
                out_ego[r, i * side + j] = ego[q, ii, jj] if inside else _UNSEEN
        for k in range(h.shape[1]):
            out_h[r, k] = 0.0 if starts[r] else h[b, k]
            out_c[r, k] = 0.0 if starts[r] else c[b, k]
    return True


@nb.njit(cache=True, nogil=True)
def scatter_rows(idx, h_rows, c_rows, h, c):  # pragma: no cover - jitted
    """h[idx[r]] = h_rows[r] and c[idx[r]] = c_rows[r] for the first len(idx) rows."""
    for r in range(idx.shape[0]):
        b = idx[r]
        for k in range(h.shape[1]):
            h[b, k] = h_rows[r, k]
            c[b, k] = c_rows[r, k]


@intrinsic
def call_c(typingctx, address, pointers):  # pragma: no cover - compiled
    """Call the C function at ``address`` (uint64) with the pointer arguments ``pointers`` (a
    tuple of uint64 addresses): a function pointer passed as a number, since numba's dispatch
    types a ctypes function argument anew on every call (32 us)."""
    if not isinstance(pointers, types.UniTuple):
        return None
    sig = types.void(address, pointers)

    def codegen(context, builder, signature, args):
        count = signature.args[1].count
        pointer = ir.IntType(8).as_pointer()
        function = builder.inttoptr(
            args[0], ir.FunctionType(ir.VoidType(), [pointer] * count).as_pointer()
        )
        builder.call(
            function,
            [builder.inttoptr(builder.extract_value(args[1], i), pointer) for i in range(count)],
        )
        return context.get_dummy_value()

    return sig, codegen


SGEMM, VML_TANH = 0, 1
"""Entries of the ``functions`` (uint64) array the forward kernels call: the addresses of torch's
``sgemm_`` and ``vmstanh_`` (:mod:`aoisearch.agents.blas`)."""
_DIMS, _COUNT, _CHARS, _ONE, _MODE = 0, 24, 28, 32, 40  # byte offsets into ``words``


def call_words() -> Int32Array:
    """(12,) int32 the arguments the forward kernels pass by reference (little-endian): sgemm's
    m, n, k, lda, ldb, ldc (bytes 0-23, written per call), vmstanh's count (24), the characters
    'N' and 'T' (28, 29), float32 1.0 (alpha and beta, 32) and the int64 VML mode (40)."""
    words = np.zeros(12, np.int32)
    words[_CHARS // 4] = ord("N") | ord("T") << 8
    words[_ONE // 4] = np.float32(1.0).view(np.int32)
    words[_MODE // 4 : _MODE // 4 + 2] = np.array([VML_MODE], np.int64).view(np.int32)
    return words


@nb.njit(cache=True, nogil=True, inline="always")
def _at(array, offset):  # pragma: no cover - jitted
    """The address of float32 element ``offset`` of ``array``."""
    return array.ctypes.data + np.uint64(4 * offset)


@nb.njit(cache=True, nogil=True)
def run_program(
    functions, words, program, first, last, n, dense, params, scratch
):  # pragma: no cover
    """Run the program rows [first, last) over the first ``n`` rows of their buffers."""
    base = words.ctypes.data
    dims = [base + np.uint64(_DIMS + 4 * i) for i in range(6)]
    one = base + np.uint64(_ONE)
    for layer in range(first, last):
        x, x_stride, K, y, y_stride, M, w_rows, w_cols, bias, relu = program[layer]
        # loops over one row's view at a time: they vectorise (numba's slice assignment and
        # computed indices do not)
        if bias >= 0:
            b = params[bias : bias + M]
            for r in range(n):
                row = scratch[y + r * y_stride : y + r * y_stride + M]
                for k in range(M):
                    row[k] = b[k]
        # column-major: y^T (M, n) = W (M, K) x^T (K, n), W given as torch was given W^T
        words[0], words[1], words[2], words[4], words[5] = M, n, K, x_stride, y_stride
        words[3] = M if dense else K
        transa = base + np.uint64(_CHARS if dense else _CHARS + 1)
        call_c(functions[SGEMM], (
            transa, base + np.uint64(_CHARS), dims[0], dims[1], dims[2], one,
            _at(params, w_cols if dense else w_rows), dims[3], _at(scratch, x), dims[4], one,
            _at(scratch, y), dims[5],
        ))  # fmt: skip
        if relu:  # torch's clamp_min(0): a value below 0 becomes 0 (-0.0 and NaN stay)
            for r in range(n):
                row = scratch[y + r * y_stride : y + r * y_stride + M]
                for k in range(M):
                    v = row[k]
                    row[k] = np.float32(0.0) if v < 0 else v


@nb.njit(cache=True, nogil=True, inline="always")
def _vml_tanh(functions, words, values, out, count):  # pragma: no cover - jitted
    """out[:count] = torch's tanh of values[:count] (MKL's vmsTanh, torch's mode)."""
    words[_COUNT // 4] = count
    base = words.ctypes.data
    call_c(functions[VML_TANH], (
        base + np.uint64(_COUNT), values.ctypes.data, out.ctypes.data, base + np.uint64(_MODE),
    ))  # fmt: skip


@nb.njit(cache=True, nogil=True)
def _rows(scratch, offset, capacity, width):  # pragma: no cover - jitted
    return scratch[offset : offset + capacity * width].reshape((capacity, width))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def lstm_cell(functions, words, gates, c, hidden, n, block):  # pragma: no cover - jitted
    """The LSTM cell over the first ``n`` rows as torch's calls run it on these buffers:
    ``sigmoid_`` of the i, f and o gates (each row's run of i and f, then of o), ``tanh_`` of the
    g gates, c = c * f then ``addcmul_`` (one fused multiply-add: c + i * g), h = tanh(c) * o
    into ``hidden`` (gate order i, f, g, o as torch.nn.LSTM)."""
    H = c.shape[1]
    for r in range(n):
        row = gates[r]
        sigmoid_run(row[: 2 * H], block)
        sigmoid_run(row[3 * H :], block)
        g = row[2 * H : 3 * H]
        _vml_tanh(functions, words, g, g, H)
        c_row = c[r]
        for k in range(H):
            c_row[k] = fma(row[k], g[k], c_row[k] * row[H + k])
    _vml_tanh(functions, words, c, hidden, n * H)  # the first n rows: one contiguous run each
    for r in range(n):
        into, o = hidden[r], gates[r, 3 * H :]
        for k in range(H):
            into[k] *= o[k]


@nb.njit(cache=True, nogil=True)
def forward(
    functions, words, state, ego, rows, idx, starts, h, c, scale, center, params, program,
    scratch, slots, dense, block,
):  # fmt: skip  # pragma: no cover - jitted
    """The whole forward: gather the inputs (:func:`gather_inputs`), run the program up to the
    LSTM's gates (x W_ih^T + b_ih + h W_hh^T + b_hh), the cell (:func:`lstm_cell`), write h and
    c back to the missions ``idx`` and run the rest of the program (the head); without an LSTM
    the whole program. False: a row lies outside ``state`` or ``ego`` (nothing runs)."""
    cap, H = slots[_CAP], slots[_HSIZE]
    inside = gather_inputs(
        state, ego, rows, idx, starts, h, c, scale, center,
        _rows(scratch, slots[_STATE], cap, slots[_STATE_W]),
        _rows(scratch, slots[_EGO], cap, slots[_EGO_W]),
        _rows(scratch, slots[_H], cap, H), _rows(scratch, slots[_C], cap, H),
    )  # fmt: skip
    if not inside:
        return False
    n = idx.shape[0]
    run_program(functions, words, program, 0, slots[_BEFORE], n, dense, params, scratch)
    b_hh = slots[_B_HH]
    if b_hh >= 0:  # torch's gates.add_(b_hh): one rounding per entry, as here
        gates, b = _rows(scratch, slots[_GATES], cap, 4 * H), params[b_hh : b_hh + 4 * H]
        for r in range(n):
            row = gates[r]
            for k in range(4 * H):
                row[k] += b[k]
        c_rows = _rows(scratch, slots[_C], cap, H)
        hidden = _rows(scratch, slots[_HIDDEN], cap, H)
        lstm_cell(functions, words, gates, c_rows, hidden, n, block)
        scatter_rows(idx, hidden, c_rows, h, c)
    last = program.shape[0]
    run_program(functions, words, program, slots[_BEFORE], last, n, dense, params, scratch)
    return True
