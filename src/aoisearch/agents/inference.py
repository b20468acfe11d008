"""One forward of the two-stream network for acting over a whole batch, in one compiled call.

At act time the paper's small networks (:mod:`aoisearch.agents.networks`) cost more in torch's
per-call overhead (a dozen module calls, the re-centring's gather, oneDNN's LSTM set-up) than in
arithmetic. :class:`FusedActor` copies a trained network's weights out of torch once and runs the
step on preallocated buffers in one Numba call (:func:`aoisearch.agents.inference_kernels.forward`):
it gathers the acting missions' observations and recurrent state (scaling the state and
re-centring m_t on the drone on the way), runs every linear layer by calling the BLAS's
``sgemm_`` that torch's ``addmm`` calls, with the same arguments, and the LSTM cell as torch's
calls compute it (its vectorised sigmoid, MKL's tanh: :mod:`aoisearch.agents.activations`),
and writes h and c back. The LSTM cell is written out (two products and its gates) instead of
oneDNN's LSTM, whose set-up per call costs more than its arithmetic at these sizes. Where torch
exposes no ``sgemm_`` / ``vmstanh_`` or they do not give its own bits (checked on probe
forwards), the same steps run as torch calls on the same buffers. It runs on torch's current
thread count and never changes it.

The logits equal torch's forward within float32 rounding (tested to 1e-5) but are not
bit-identical to it (oneDNN sums the LSTM in its own order); the compiled forward gives the bits
of the torch calls it replaces (tested).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from aoisearch.agents import inference_kernels as kernels
from aoisearch.agents.blas import address, torch_sgemm, torch_vml_tanh
from aoisearch.agents.inference_kernels import PROGRAM_COLUMNS, SLOTS, gather_inputs, scatter_rows
from aoisearch.agents.networks import TwoStreamNet, TwoStreamTrunk
from aoisearch.types import BoolArray, FloatArray, Int32Array, IntArray

__all__ = ["DENSE_MIN_ROWS", "FusedActor", "gather_inputs", "scatter_rows"]


def _linears(stream: nn.Sequential) -> list[nn.Linear]:
    return [m for m in stream if isinstance(m, nn.Linear)]


class FusedActor:
    """The acting half of a trained :class:`TwoStreamNet` or ``ActorCritic``, with few calls.

    Args:
        model: a navigation ``TwoStreamNet`` (its head gives Q-values) or an ``ActorCritic``
            (its policy logits; with separate networks only the actor runs — the critic never
            changes an action).

    Attributes:
        hidden_size: width of each of h and c (0 for the no-LSTM ablation).
        num_actions: width of the head.
        state_size: entries of the state vector.
    """

    def __init__(self, model: nn.Module) -> None:
        trunk, head = _trunk_and_head(model)
        self.center = bool(trunk.config.center_on_drone)
        self.hidden_size = trunk.hidden_size
        self.num_actions = head.out_features
        self.state_size = trunk.config.state_size
        self.map_size = trunk.config.map_size
        self.side = trunk.config.map_side
        self.feature_size = trunk.config.feature_size
        self.scale = _np(trunk.state_scale)
        self.state_layers = [_weights(lin) for lin in _linears(trunk.state_stream)]
        self.map_layers = [_weights(lin) for lin in _linears(trunk.map_stream)]
        self.widths = {
            **{f"state{i}": w.shape[1] for i, (w, _) in enumerate(self.state_layers)},
            **{f"ego{i}": w.shape[1] for i, (w, _) in enumerate(self.map_layers)},
        }  # the outputs of the streams' layers
        self.lstm: tuple[Tensor, Tensor, Tensor, Tensor] | None = None
        self.fc: tuple[Tensor, Tensor] | None = None
        if trunk.lstm is not None:
            p = {k: v.detach() for k, v in trunk.lstm.named_parameters()}
            w_ih, w_hh, b_ih, b_hh = (
                p[k] for k in ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0")
            )
            self.lstm = (w_ih.t(), w_hh.t(), b_ih, b_hh)
        else:
            assert trunk.fc is not None
            (self.fc,) = [_weights(lin) for lin in _linears(trunk.fc)]
        self.head = _weights(head)
        self.hidden_width = self.head[0].shape[0]
        self._layers = self._layer_list()
        self._params, self._weight_offsets, self._bias_hh = _pack_params(self._layers, self.lstm)
        self._capacity = 0
        self._dense: dict[int, tuple[Tensor, Tensor]] = {}  # id of a W^T view -> (it, its copy)
        self._compiled = self._choose_compiled()

    def initial_state(self, num_missions: int) -> tuple[FloatArray, FloatArray]:
        """Zero (h, c), each (num_missions, hidden_size) float32."""
        shape = (num_missions, self.hidden_size)
        return np.zeros(shape, np.float32), np.zeros(shape, np.float32)

    def __getstate__(self) -> dict[str, Any]:
        # ctypes functions and views into buffers do not pickle: the copy makes its own
        state = self.__dict__.copy()
        for key in ("_compiled", "_np", "_t", "_plans", "_scratch", "_program", "_slots", "_rows"):
            state.pop(key, None)
        state["_capacity"], state["_dense"] = 0, {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._compiled = self._choose_compiled()

    def _layer_list(self) -> list[_Layer]:
        """The forward's linear layers in order: the streams (each one's last layer into its
        columns of the features), the LSTM's two products or the ablation's layer, the head."""
        layers = []
        width = self.state_layers[-1][0].shape[1]
        for name, stream, column in (
            ("state", self.state_layers, 0), ("ego", self.map_layers, width)
        ):  # fmt: skip
            x = name
            for i, (w, b) in enumerate(stream):
                last = i == len(stream) - 1
                out = "features" if last else f"{name}{i}"
                layers.append(_Layer(x, out, column if last else 0, w, b, relu=True))
                x = out
        if self.lstm is not None:
            w_ih, w_hh, b_ih, _ = self.lstm
            layers.append(_Layer("features", "gates", 0, w_ih, b_ih, relu=False))
            layers.append(_Layer("h", "gates", 0, w_hh, None, relu=False))  # addmm_: adds
        else:
            assert self.fc is not None
            layers.append(_Layer("features", "hidden", 0, *self.fc, relu=True))
        layers.append(_Layer("hidden", "logits", 0, *self.head, relu=False))
        return layers

    def _allocate(self, rows: int) -> None:
        """Input, hidden and output buffers for up to ``rows`` missions (numpy and torch views
        into one flat array, each 64-byte aligned) and the compiled forward's program on them."""
        H = self.hidden_size
        widths = {
            "state": self.state_size, "ego": self.map_size, "h": H, "c": H,
            "features": self.feature_size, "gates": 4 * H, "hidden": self.hidden_width,
            "logits": self.num_actions, **self.widths,
        }  # fmt: skip
        offsets, size = {}, 0
        for k, w in widths.items():
            offsets[k], size = size, size + _aligned_size(rows * w)
        self._scratch = _aligned_zeros(size)
        self._np = {
            k: self._scratch[offsets[k] : offsets[k] + rows * w].reshape(rows, w)
            for k, w in widths.items()
        }
        self._t = {k: torch.from_numpy(v) for k, v in self._np.items()}
        program = []
        for layer, (w_rows, w_cols, bias) in zip(self._layers, self._weight_offsets, strict=True):
            out, x = widths[layer.output], widths[layer.input]
            K, width = layer.weight_t.shape
            program.append((
                offsets[layer.input], x, K, offsets[layer.output] + layer.column, out, width,
                w_rows, w_cols, bias, int(layer.relu),
            ))  # fmt: skip
        self._program = np.array(program, dtype=np.int64).reshape(-1, len(PROGRAM_COLUMNS))
        before = len(self._layers) - 1 if self.lstm is not None else len(self._layers)
        slots = {
            "capacity": rows, **{k: offsets[k] for k in ("state", "ego", "h", "c", "gates")},
            "hidden": offsets["hidden"], "num_before_gates": before,
            "bias_hh": self._bias_hh,
            "state_width": self.state_size, "ego_width": self.map_size, "hidden_size": H,
        }  # fmt: skip
        self._slots = np.array([slots[k] for k in SLOTS], dtype=np.int64)
        self._capacity = rows
        self._rows = np.arange(rows, dtype=np.int64)  # row r of compact inputs
        self._plans: dict[int, _Plan] = {}  # row count -> the calls on the buffers' first rows

    def _choose_compiled(self) -> _Compiled | None:
        """torch's own ``sgemm_`` and ``vmstanh_`` (and the block of its vectorised loops) for the
        compiled forward where they give the bits of torch's calls on probes (a few rows, over
        DENSE_MIN_ROWS and 100 rows, every layer, h and c not zero); None (torch's calls)
        otherwise."""
        sgemm, vml_tanh = torch_sgemm(), torch_vml_tanh()
        block = _VECTOR_BLOCK.get(torch.backends.cpu.get_cpu_capability())
        if sgemm is None or vml_tanh is None or block is None:
            return None
        functions = np.array([0, 0], dtype=np.uint64)
        functions[kernels.SGEMM], functions[kernels.VML_TANH] = address(sgemm), address(vml_tanh)
        compiled = _Compiled(functions, kernels.call_words(), block)
        rng = np.random.default_rng(0)
        for n in (3, DENSE_MIN_ROWS + 5, 100):
            state = rng.uniform(-2, 2, (n, self.state_size)).astype(np.float32)
            ego = rng.uniform(-1, 1, (n, self.side, self.side)).astype(np.float32)
            start = rng.uniform(-1, 1, (2, n, self.hidden_size)).astype(np.float32)
            results = []
            for backend in (None, compiled):
                self._compiled = backend
                h, c = start[0].copy(), start[1].copy()
                logits = self(state, ego, np.arange(n), np.zeros(n, np.bool_), (h, c))
                results.append((logits.copy(), h, c))
            for torch_result, direct in zip(*results, strict=True):
                if not np.array_equal(torch_result, direct):
                    return None
        return compiled

    def _layout(self, w: Tensor, dense: bool) -> Tensor:
        """W^T as the transposed view of the layer's weight, or (``dense``) its contiguous copy,
        made once per weight."""
        if not dense:
            return w
        entry = self._dense.get(id(w))
        if entry is None or entry[0] is not w:  # (an unpickled actor's views are new objects)
            entry = self._dense[id(w)] = (w, w.contiguous())
        return entry[1]

    def _plan(self, n: int) -> _Plan:
        """The torch calls of one forward over ``n`` rows, with every view made once."""
        t = {k: v[:n] for k, v in self._t.items()}
        # each stream's last layer writes straight into its columns of the features
        width = self.state_layers[-1][0].shape[1]
        ends = {"state": t["features"][:, :width], "ego": t["features"][:, width:]}
        calls: list[tuple[Tensor, Tensor, Tensor, Tensor]] = []
        dense = n >= DENSE_MIN_ROWS
        for name, layers in (("state", self.state_layers), ("ego", self.map_layers)):
            x = t[name]
            for i, (w, b) in enumerate(layers):
                out = ends[name] if i == len(layers) - 1 else t[f"{name}{i}"]
                calls.append((b, x, self._layout(w, dense), out))
                x = out
        H = self.hidden_size
        g = t["gates"]  # gate order i, f, g, o (torch.nn.LSTM)
        lstm = None if self.lstm is None else tuple(self._layout(w, dense) for w in self.lstm[:2])
        return _Plan(
            streams=calls, lstm=lstm,
            fc=None if self.fc is None else self._layout(self.fc[0], dense),
            head=self._layout(self.head[0], dense),
            features=t["features"], h=t["h"], c=t["c"], gates=g,
            sig_if=g[:, : 2 * H], sig_o=g[:, 3 * H :], tanh_g=g[:, 2 * H : 3 * H],
            gate_i=g[:, :H], gate_f=g[:, H : 2 * H], hidden=t["hidden"], logits=t["logits"],
        )  # fmt: skip

    def __call__(
        self,
        state: FloatArray,
        ego: FloatArray,
        idx: IntArray,
        starts: BoolArray,
        hidden: tuple[FloatArray, FloatArray],
        rows: IntArray | None = None,
    ) -> FloatArray:
        """(n, num_actions) logits of the missions ``idx``; ``hidden`` advances in place.

        Args:
            state: (n, S) float32 states of the missions ``idx``, one row each (S >= state_size:
                the first state_size entries are read), or any rows with ``rows``.
            ego: (n, E, E) float32 egocentric maps of the missions ``idx``, or any rows with
                ``rows``.
            idx: (n,) int64 missions to run (rows of ``hidden``).
            starts: (n,) bool, True where a mission starts a new leg.
            hidden: (h, c) of the whole batch, each (B, hidden_size) float32; advanced in place.
            rows: (n,) int64 the row of ``state`` and ``ego`` of each mission of ``idx`` (e.g.
                ``idx`` itself for the world's own buffers of the whole batch); None: row r.

        Returns:
            A view into a buffer that the next call overwrites.
        """
        n = len(idx)
        if rows is None and (state.shape[0] != n or ego.shape[0] != n):
            raise ValueError(
                f"FusedActor needs one state and ego row per mission of idx ({n}); got "
                f"{state.shape[0]} and {ego.shape[0]}"
            )
        if state.shape[1] < self.state_size or ego.shape[1:] != (self.side, self.side):
            raise ValueError(
                f"FusedActor needs states of at least {self.state_size} entries and "
                f"{self.side} x {self.side} maps; got {state.shape[1:]} and {ego.shape[1:]}"
            )
        if n > self._capacity:
            self._allocate(max(n, hidden[0].shape[0]))
        a = self._np
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        h, c = hidden
        if rows is None:
            rows = self._rows[:n]
        elif len(rows) != n:
            raise ValueError(f"FusedActor needs one row per mission of idx ({n}); got {len(rows)}")
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        starts = np.ascontiguousarray(starts, dtype=np.bool_)
        compiled = self._compiled
        if compiled is not None and (
            n * 2 * self.hidden_size < _GRAIN_SIZE or torch.get_num_threads() == 1
        ):  # (torch splits a larger activation between threads: its runs end elsewhere)
            inside = kernels.forward(
                compiled.functions, compiled.words, state, ego, rows, idx, starts, h, c,
                self.scale, self.center, self._params, self._program, self._scratch, self._slots,
                n >= DENSE_MIN_ROWS, compiled.block,
            )  # fmt: skip
        else:
            inside = self._torch(n, state, ego, rows, idx, starts, h, c)
        if not inside:
            raise ValueError(
                f"FusedActor rows must lie in [0, {min(state.shape[0], ego.shape[0])}); got "
                f"{np.asarray(rows)}"
            )
        return a["logits"][:n]

    def _torch(
        self, n: int, state: FloatArray, ego: FloatArray, rows: IntArray, idx: IntArray,
        starts: BoolArray, h: FloatArray, c: FloatArray,
    ) -> bool:  # fmt: skip
        """The forward over ``n`` rows as torch calls on the buffers (where torch's sgemm_ is not
        at hand or would not give torch's bits)."""
        plan = self._plans.get(n)
        if plan is None:  # at most one plan per row count (views: no memory of their own)
            plan = self._plans[n] = self._plan(n)
        a = self._np
        inside = gather_inputs(
            state, ego, rows, idx, starts, h, c, self.scale, self.center,
            a["state"], a["ego"], a["h"], a["c"],
        )  # fmt: skip
        if not inside:
            return False
        for b, x, w, out in plan.streams:
            torch.addmm(b, x, w, out=out).relu_()
        if self.lstm is not None:
            assert plan.lstm is not None
            w_ih, w_hh = plan.lstm
            b_ih, b_hh = self.lstm[2:]
            torch.addmm(b_ih, plan.features, w_ih, out=plan.gates)
            plan.gates.addmm_(plan.h, w_hh).add_(b_hh)
            plan.sig_if.sigmoid_()
            plan.sig_o.sigmoid_()
            plan.tanh_g.tanh_()
            plan.c.mul_(plan.gate_f).addcmul_(plan.gate_i, plan.tanh_g)
            torch.tanh(plan.c, out=plan.hidden).mul_(plan.sig_o)
            scatter_rows(idx, a["hidden"], a["c"], h, c)
        else:
            assert self.fc is not None and plan.fc is not None
            torch.addmm(self.fc[1], plan.features, plan.fc, out=plan.hidden).relu_()
        torch.addmm(self.head[1], plan.hidden, plan.head, out=plan.logits)
        return True


@dataclass(frozen=True, slots=True)
class _Compiled:
    """What the compiled forward calls (:mod:`aoisearch.agents.blas`, by address) and the
    elements of one block of torch's vectorised loops (two vectors: their last partial block runs
    in scalar code, :func:`aoisearch.agents.activations.sigmoid_run`)."""

    functions: np.ndarray  # (2,) uint64 addresses (kernels.SGEMM, kernels.VML_TANH)
    words: Int32Array  # kernels.call_words(): arguments passed by reference, rewritten per call
    block: int


_VECTOR_BLOCK = {"AVX512": 32, "AVX2": 16}
"""torch's CPU capability -> two vectors of float32."""
_GRAIN_SIZE = 32768
"""Elements from which torch's elementwise loops may split between threads (at::GRAIN_SIZE)."""


@dataclass(frozen=True, slots=True)
class _Layer:
    """One linear layer of the forward: ``output[:, column:] = input @ W^T (+ bias)``."""

    input: str  # buffer names (FusedActor._allocate)
    output: str
    column: int  # first column written in the output buffer
    weight_t: Tensor  # W^T (K, O), the transposed view of the layer's weight
    bias: Tensor | None  # None: added to what the output holds (torch's addmm_)
    relu: bool


def _aligned_size(size: int) -> int:
    """``size`` floats rounded up to a whole number of 64-byte lines."""
    return -(-size // 16) * 16


def _aligned_zeros(size: int) -> FloatArray:
    """(size,) float32 zeros starting on a 64-byte boundary (as torch's own allocations)."""
    raw = np.zeros(size + 16, np.float32)
    start = (-raw.ctypes.data // 4) % 16
    return raw[start : start + size]


def _pack_params(
    layers: list[_Layer], lstm: tuple[Tensor, Tensor, Tensor, Tensor] | None
) -> tuple[FloatArray, list[tuple[int, int, int]], int]:
    """(params, per layer the offsets of W (O, K), W^T (K, O) and the bias (-1: none), the
    offset of the LSTM's b_hh (-1: none)): every weight in one flat, 64-byte aligned array."""
    pieces: list[np.ndarray] = []
    size = 0

    def put(array: np.ndarray) -> int:
        nonlocal size
        pieces.append(array.ravel())
        offset, size = size, size + _aligned_size(array.size)
        return offset

    offsets = []
    for layer in layers:
        w_t = _np(layer.weight_t)
        w_rows, w_cols = put(np.ascontiguousarray(w_t.T)), put(np.ascontiguousarray(w_t))
        offsets.append((w_rows, w_cols, -1 if layer.bias is None else put(_np(layer.bias))))
    b_hh = -1 if lstm is None else put(_np(lstm[3]))
    params = _aligned_zeros(size)
    at = 0
    for piece in pieces:
        params[at : at + piece.size] = piece
        at += _aligned_size(piece.size)
    return params, offsets, b_hh


@dataclass(frozen=True, slots=True)
class _Plan:
    """The views one forward over n rows runs on (see :meth:`FusedActor._plan`)."""

    streams: list[tuple[Tensor, Tensor, Tensor, Tensor]]  # (bias, input, W^T, output) per layer
    lstm: tuple[Tensor, ...] | None  # W_ih^T, W_hh^T (None: the no-LSTM ablation)
    fc: Tensor | None  # W^T of the no-LSTM ablation's layer
    head: Tensor  # W^T of the head
    features: Tensor
    h: Tensor
    c: Tensor
    gates: Tensor
    sig_if: Tensor
    sig_o: Tensor
    tanh_g: Tensor
    gate_i: Tensor
    gate_f: Tensor
    hidden: Tensor
    logits: Tensor


DENSE_MIN_ROWS = 16
"""Fewest rows for which a forward multiplies by contiguous copies of the W^T (the weights'
transposed views below it). From 16 rows MKL's sgemm gives the same bits either way on the
development machine (AVX-512; a property of the BLAS, tested to float32 rounding only) and the
copies are faster (28 rows x 625 x 100: 42 -> 31 us, out of cache 110 -> 79 us); below it its
small-matrix kernels sum in an order that depends on the layout, and the views keep the results
the forward always gave."""


def _weights(linear: nn.Linear) -> tuple[Tensor, Tensor]:
    """(W^T, b) of a linear layer: x @ W^T + b is one addmm."""
    return linear.weight.detach().t(), linear.bias.detach()


def _np(tensor: object) -> np.ndarray:
    return tensor.detach().cpu().numpy().astype(np.float32)  # type: ignore[attr-defined,no-any-return]


def _trunk_and_head(model: nn.Module) -> tuple[TwoStreamTrunk, nn.Linear]:
    if isinstance(model, TwoStreamNet):
        return model.trunk, model.head
    if getattr(model, "shared", None) is True:
        return model.trunk, model.policy_head  # type: ignore[return-value]
    actor = getattr(model, "actor", None)
    if isinstance(actor, TwoStreamNet):
        return actor.trunk, actor.head
    raise TypeError(f"FusedActor needs a TwoStreamNet or an ActorCritic, got {type(model)}")
