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
    state, ego, idx, starts, h, c, scale, center, out_state, out_ego, out_h, out_c
):  # pragma: no cover - jitted
    """Copy the observations of the missions ``idx`` (row r of ``state``/``ego`` is mission
    ``idx[r]``) and their recurrent state into the network's input buffers (n rows each).

    The state is scaled by ``scale``; m_t is re-centred on its drone mark when ``center`` (cells
    shifted in from beyond the window read UNSEEN_VALUE, as networks.center_on_drone); the
    recurrent state is zeroed where ``starts``.
    """
    side = ego.shape[1]
    half = side // 2
    for r in range(idx.shape[0]):
        b = idx[r]
        for k in range(state.shape[1]):
            out_state[r, k] = state[r, k] * scale[k]
        d_row, d_col = 0, 0
        if center:  # the first drone mark in row-major order
            for i in range(side):
                marks = 0
                for j in range(side):  # a count, not a search: it vectorises
                    marks += ego[r, i, j] == _DRONE
                if marks:
                    for j in range(side):
                        if ego[r, i, j] == _DRONE:
                            d_row, d_col = i - half, j - half
                            break
                    break
        for i in range(side):
            ii = i + d_row
            for j in range(side):
                jj = j + d_col
                inside = 0 <= ii < side and 0 <= jj < side
                out_ego[r, i * side + j] = ego[r, ii, jj] if inside else _UNSEEN
        for k in range(h.shape[1]):
            out_h[r, k] = 0.0 if starts[r] else h[b, k]
            out_c[r, k] = 0.0 if starts[r] else c[b, k]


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
        self._views: dict[int, dict[str, Tensor]] = {}  # row count -> the buffers' first rows

    def __call__(
        self,
        state: FloatArray,
        ego: FloatArray,
        idx: IntArray,
        starts: BoolArray,
        hidden: tuple[FloatArray, FloatArray],
    ) -> FloatArray:
        """(n, num_actions) logits of the missions ``idx``; ``hidden`` advances in place.

        Args:
            state: (n, state_size) float32 states of the missions ``idx``, one row each.
            ego: (n, E, E) float32 egocentric maps of the missions ``idx``.
            idx: (n,) int64 missions to run (rows of ``hidden``).
            starts: (n,) bool, True where a mission starts a new leg.
            hidden: (h, c) of the whole batch, each (B, hidden_size) float32; advanced in place.

        Returns:
            A view into a buffer that the next call overwrites.
        """
        n = len(idx)
        if state.shape[0] != n or ego.shape[0] != n:
            raise ValueError(
                f"FusedActor needs one state and ego row per mission of idx ({n}); got "
                f"{state.shape[0]} and {ego.shape[0]}"
            )
        if n > self._capacity:
            self._allocate(max(n, hidden[0].shape[0]))
        t = self._views.get(n)
        if t is None:  # at most one set per row count (views: no memory of their own)
            t = self._views[n] = {k: v[:n] for k, v in self._t.items()}
        a = self._np
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        h, c = hidden
        gather_inputs(
            state, ego, idx, np.ascontiguousarray(starts, dtype=np.bool_), h, c, self.scale,
            self.center, a["state"], a["ego"], a["h"], a["c"],
        )  # fmt: skip
        s = _stream(t, "state", self.state_layers)
        e = _stream(t, "ego", self.map_layers)
        torch.cat([s, e], dim=1, out=t["features"])
        if self.lstm is not None:
            w_ih, w_hh, b_ih, b_hh = self.lstm
            gates = torch.addmm(b_ih, t["features"], w_ih, out=t["gates"])
            gates.addmm_(t["h"], w_hh).add_(b_hh)
            H = self.hidden_size
            gates[:, : 2 * H].sigmoid_()  # gate order i, f, g, o (torch.nn.LSTM)
            gates[:, 3 * H :].sigmoid_()
            gates[:, 2 * H : 3 * H].tanh_()
            cell = t["c"].mul_(gates[:, H : 2 * H]).addcmul_(gates[:, :H], gates[:, 2 * H : 3 * H])
            torch.tanh(cell, out=t["hidden"]).mul_(gates[:, 3 * H :])
            h[idx] = a["hidden"][:n]
            c[idx] = a["c"][:n]
        else:
            assert self.fc is not None
            torch.addmm(self.fc[1], t["features"], self.fc[0], out=t["hidden"]).relu_()
        w, b = self.head
        torch.addmm(b, t["hidden"], w, out=t["logits"])
        return a["logits"][:n]


def _stream(t: dict[str, Tensor], name: str, layers: list[tuple[Tensor, Tensor]]) -> Tensor:
    """Linear + ReLU layers from buffer ``name`` into the buffers ``name0``, ``name1``, ..."""
    x = t[name]
    for i, (w, b) in enumerate(layers):
        x = torch.addmm(b, x, w, out=t[f"{name}{i}"]).relu_()
    return x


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
