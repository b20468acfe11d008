"""One forward of the two-stream network for acting over a whole batch, with few calls.

At act time the paper's small networks (:mod:`aoisearch.agents.networks`) cost more in torch's
per-call overhead (a dozen module calls, the re-centring's gather, oneDNN's LSTM set-up) than in
arithmetic. :class:`FusedActor` copies a trained network's weights out of torch once and runs the
step in a dozen calls: one Numba call gathers the acting missions' observations and recurrent
state into preallocated buffers (scaling the state and re-centring m_t on the drone on the way),
then torch's matrix products and in-place activations run on those buffers, without autograd or
module dispatch; the LSTM cell is written out (two products and its gates) instead of oneDNN's
LSTM, whose set-up per call costs more than its arithmetic at these sizes. It runs on torch's
current thread count and never changes it.

The logits equal torch's forward within float32 rounding (tested to 1e-5) but are not
bit-identical to it (oneDNN sums the LSTM in its own order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import torch
from torch import Tensor, nn

from aoisearch.agents.networks import TwoStreamNet, TwoStreamTrunk
from aoisearch.sim.constants import DRONE_VALUE, UNSEEN_VALUE
from aoisearch.types import BoolArray, FloatArray, IntArray

_DRONE = np.float32(DRONE_VALUE)
_UNSEEN = np.float32(UNSEEN_VALUE)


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
        self._capacity = 0
        self._dense: dict[int, tuple[Tensor, Tensor]] = {}  # id of a W^T view -> (it, its copy)

    def initial_state(self, num_missions: int) -> tuple[FloatArray, FloatArray]:
        """Zero (h, c), each (num_missions, hidden_size) float32."""
        shape = (num_missions, self.hidden_size)
        return np.zeros(shape, np.float32), np.zeros(shape, np.float32)

    def _allocate(self, rows: int) -> None:
        """Input, hidden and output buffers for up to ``rows`` missions (numpy and torch views)."""
        H = self.hidden_size
        widths = {
            "state": self.state_size, "ego": self.map_size, "h": H, "c": H,
            "features": self.feature_size, "gates": 4 * H, "hidden": self.hidden_width,
            "logits": self.num_actions, **self.widths,
        }  # fmt: skip
        self._np = {k: np.zeros((rows, w), np.float32) for k, w in widths.items()}
        self._t = {k: torch.from_numpy(v) for k, v in self._np.items()}
        self._capacity = rows
        self._rows = np.arange(rows, dtype=np.int64)  # row r of compact inputs
        self._plans: dict[int, _Plan] = {}  # row count -> the calls on the buffers' first rows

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
        plan = self._plans.get(n)
        if plan is None:  # at most one plan per row count (views: no memory of their own)
            plan = self._plans[n] = self._plan(n)
        a = self._np
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        h, c = hidden
        if rows is None:
            rows = self._rows[:n]
        elif len(rows) != n:
            raise ValueError(f"FusedActor needs one row per mission of idx ({n}); got {len(rows)}")
        inside = gather_inputs(
            state, ego, np.ascontiguousarray(rows, dtype=np.int64), idx,
            np.ascontiguousarray(starts, dtype=np.bool_), h, c, self.scale, self.center,
            a["state"], a["ego"], a["h"], a["c"],
        )  # fmt: skip
        if not inside:
            raise ValueError(
                f"FusedActor rows must lie in [0, {min(state.shape[0], ego.shape[0])}); got "
                f"{np.asarray(rows)}"
            )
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
        return a["logits"][:n]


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


@nb.njit(cache=True, nogil=True)
def scatter_rows(idx, h_rows, c_rows, h, c):  # pragma: no cover - jitted
    """h[idx[r]] = h_rows[r] and c[idx[r]] = c_rows[r] for the first len(idx) rows."""
    for r in range(idx.shape[0]):
        b = idx[r]
        for k in range(h.shape[1]):
            h[b, k] = h_rows[r, k]
            c[b, k] = c_rows[r, k]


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
