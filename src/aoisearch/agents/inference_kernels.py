"""Compiled parts of :class:`~aoisearch.agents.inference.FusedActor`'s forward.

The actor keeps its input, hidden and output buffers in one flat float32 array (``scratch``) and
the weights in another (``params``); a *program* (an int64 table, one row per linear layer, columns
``PROGRAM_COLUMNS``) says where each layer reads, writes and finds its weights. A layer is what
``torch.addmm(b, x, W^T, out=y)`` does on CPU: the bias copied into y, then the BLAS's ``sgemm_``
with beta = 1 (:mod:`aoisearch.agents.blas`), with W^T given as the transposed view of W (few rows)
or its contiguous copy (from ``DENSE_MIN_ROWS`` rows) as torch was given it; so the results are
torch's bits.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.constants import DRONE_VALUE, UNSEEN_VALUE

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


@nb.njit(cache=True, nogil=True)
def run_program(sgemm, program, first, last, n, dense, params, scratch):  # pragma: no cover
    """Run the program rows [first, last) over the first ``n`` rows of their buffers."""
    dims = np.empty(6, np.int32)  # m, n, k, lda, ldb, ldc (column-major: y^T (M, n) = W x^T)
    chars = np.array([ord("N"), ord("T")], np.uint8)
    one = np.ones(1, np.float32)  # alpha and beta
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
        dims[0], dims[1], dims[2], dims[4], dims[5] = M, n, K, x_stride, y_stride
        dims[3] = M if dense else K
        transa = chars[0:] if dense else chars[1:]
        sgemm(
            transa.ctypes, chars.ctypes, dims[0:].ctypes, dims[1:].ctypes, dims[2:].ctypes,
            one.ctypes, params[w_cols if dense else w_rows :].ctypes, dims[3:].ctypes,
            scratch[x:].ctypes, dims[4:].ctypes, one.ctypes, scratch[y:].ctypes, dims[5:].ctypes,
        )  # fmt: skip
        if relu:  # torch's clamp_min(0): a value below 0 becomes 0 (-0.0 and NaN stay)
            for r in range(n):
                row = scratch[y + r * y_stride : y + r * y_stride + M]
                for k in range(M):
                    v = row[k]
                    row[k] = np.float32(0.0) if v < 0 else v


@nb.njit(cache=True, nogil=True)
def _rows(scratch, offset, capacity, width):  # pragma: no cover - jitted
    return scratch[offset : offset + capacity * width].reshape((capacity, width))


@nb.njit(cache=True, nogil=True)
def forward_to_gates(
    sgemm, state, ego, rows, idx, starts, h, c, scale, center, params, program, scratch, slots,
    dense,
):  # fmt: skip  # pragma: no cover - jitted
    """Gather the inputs (:func:`gather_inputs`) and run the program up to the LSTM's gates
    (x W_ih^T + b_ih + h W_hh^T + b_hh), or all of it without an LSTM. False: a row lies outside
    ``state`` or ``ego`` (nothing runs)."""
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
    run_program(sgemm, program, 0, slots[_BEFORE], n, dense, params, scratch)
    b_hh = slots[_B_HH]
    if b_hh >= 0:  # torch's gates.add_(b_hh): one rounding per entry, as here
        gates, b = _rows(scratch, slots[_GATES], cap, 4 * H), params[b_hh : b_hh + 4 * H]
        for r in range(n):
            row = gates[r]
            for k in range(4 * H):
                row[k] += b[k]
    return True


@nb.njit(cache=True, nogil=True)
def finish_lstm(sgemm, idx, h, c, params, program, scratch, slots, dense):  # pragma: no cover
    """After the cell update (c_t and tanh(c_t) in the buffers): h_t = o * tanh(c_t), h_t and
    c_t back to the missions ``idx``, and the rest of the program (the head)."""
    cap, H, n = slots[_CAP], slots[_HSIZE], idx.shape[0]
    gates = _rows(scratch, slots[_GATES], cap, 4 * H)
    hidden = _rows(scratch, slots[_HIDDEN], cap, H)
    for r in range(n):
        into, o = hidden[r], gates[r, 3 * H :]
        for k in range(H):
            into[k] *= o[k]
    scatter_rows(idx, hidden, _rows(scratch, slots[_C], cap, H), h, c)
    run_program(sgemm, program, slots[_BEFORE], program.shape[0], n, dense, params, scratch)
