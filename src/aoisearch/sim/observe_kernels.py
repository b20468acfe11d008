"""Compiled observation kernels: both sub-policies' inputs, written from the world's arrays.

:func:`observe_kernel` writes every listed mission's observation from scratch. At large batches
that is a read of the whole (2s+1)^2-cell window of M per mission, scattered over an array far
larger than the caches, every step — it cost as much as the step itself.
:func:`observe_update_kernel` keeps the world's own buffer up to date instead: since the last
observation of a mission its M changed only inside the footprint of the one step it took (if it
took one) and its marks moved; while its window stays put (navigation re-centres m_t only on
reaching T_L, exploitation on leaving the window) the kernel writes the footprint and the mark
cells and nothing else. Where that does not hold (a moved window, a reset, more than one step, a
jump, no previous observation) the row is written from scratch: shifting the old window in place
was measured twice as slow as writing it again. Both follow the same cell rule, so they
agree bit for bit (tests/sim/test_observe_update.py checks it on random rollouts).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.constants import (
    BLOCKED_NEIGHBOUR_V,
    DRONE_VALUE,
    NEIGHBOUR_DELTAS,
    NOFLY_VALUE,
    OFF_MAP_VALUE,
    TARGET_VALUE,
)
from aoisearch.sim.kernels import _JIT, SERIAL, _flyable, _serial_twin

_OFF_MAP = np.float32(OFF_MAP_VALUE)
_TARGET = np.float32(TARGET_VALUE)
_DRONE = np.float32(DRONE_VALUE)
_NOFLY = np.float32(NOFLY_VALUE)
_BLOCKED_V = np.float32(BLOCKED_NEIGHBOUR_V)


@nb.njit(**_JIT)
def _observe_state(
    row, b, m, s, binary_visits, flyable, detector, pos, visits, local_target, out_state
):  # pragma: no cover - jitted
    """Row ``row`` of out_state: o_t, V of the 4 neighbours, the offset to T_L of mission b."""
    height = detector.shape[1]
    width = detector.shape[2]
    r = pos[b, 0]
    c = pos[b, 1]
    k = 0
    for rr in range(r - s, r + s + 1):
        for cc in range(c - s, c + s + 1):
            out_state[row, k] = detector[m, rr, cc]
            k += 1
    for j in range(4):
        nr = r + NEIGHBOUR_DELTAS[j, 0]
        nc = c + NEIGHBOUR_DELTAS[j, 1]
        if not _flyable(flyable, m, nr, nc, height, width):
            out_state[row, k] = _BLOCKED_V
        else:
            n = visits[b, nr, nc]
            if binary_visits:
                out_state[row, k] = 1.0 if n > 0 else 0.0
            else:
                out_state[row, k] = n / (n + 1.0)
        k += 1
    out_state[row, k] = local_target[b, 0] - r
    out_state[row, k + 1] = local_target[b, 1] - c


@nb.njit(**_JIT)
def _write_marks(
    row, b, r0, c0, side, mark_target, mark_drone, pos, local_target, out_ego
):  # pragma: no cover - jitted
    """Mark T_L (``mark_target``), then the drone on top of it (``mark_drone``), in row ``row``
    of out_ego (window corner r0, c0). Without a mark a cell shows what the cell rule gives it."""
    ti = local_target[b, 0] - r0
    tj = local_target[b, 1] - c0
    if mark_target and 0 <= ti < side and 0 <= tj < side:
        out_ego[row, ti, tj] = _TARGET
    di = pos[b, 0] - r0
    dj = pos[b, 1] - c0
    if mark_drone and 0 <= di < side and 0 <= dj < side:
        out_ego[row, di, dj] = _DRONE


@nb.njit(**_JIT)
def _ego_full(
    row, b, m, ego_half, with_zones, mark_target, mark_drone, pos, ego_center, local_target,
    nofly, known, out_ego,
):  # pragma: no cover - jitted  # fmt: skip
    """Row ``row`` of out_ego, mission b's whole window written from scratch."""
    height = known.shape[1]
    width = known.shape[2]
    side = 2 * ego_half + 1
    r0 = ego_center[b, 0] - ego_half
    c0 = ego_center[b, 1] - ego_half
    for i in range(side):
        rr = r0 + i
        if rr < 0 or rr >= height:
            for j in range(side):
                out_ego[row, i, j] = _OFF_MAP
            continue
        for j in range(side):
            cc = c0 + j
            if cc < 0 or cc >= width:
                out_ego[row, i, j] = _OFF_MAP
            elif with_zones and nofly[m, rr, cc]:
                out_ego[row, i, j] = _NOFLY
            else:
                out_ego[row, i, j] = known[b, rr, cc]
    _write_marks(row, b, r0, c0, side, mark_target, mark_drone, pos, local_target, out_ego)


@nb.njit(parallel=True, **_JIT)
def observe_kernel(
    missions,
    map_index,
    flyable,
    nofly,
    zoned,
    s,
    ego_half,
    binary_visits,
    mark_target,
    mark_drone,
    detector,
    pos,
    visits,
    known,
    ego_center,
    local_target,
    out_state,
    out_ego,
):  # pragma: no cover - jitted
    """Fill o_t, V of the 4 neighbours, the offset to T_L (out_state) and m_t (out_ego).

    Row ``row`` of the outputs is mission ``missions[row]``.
    """
    for row in nb.prange(missions.shape[0]):
        b = missions[row]
        m = map_index[b]
        _observe_state(
            row, b, m, s, binary_visits, flyable, detector, pos, visits, local_target, out_state
        )
        _ego_full(
            row, b, m, ego_half, zoned[m], mark_target, mark_drone, pos, ego_center,
            local_target, nofly, known, out_ego,
        )  # fmt: skip


@nb.njit(**_JIT)
def _ego_update(
    b, lo, hi, m, s, ego_half, with_zones, mark_target, mark_drone, pos, ego_center,
    local_target, nofly, known, last_pos, last_target, out_ego,
):  # pragma: no cover - jitted  # fmt: skip
    """Bring row b of out_ego (its m_t as last observed) up to date.

    Valid when M changed since then only inside the footprints around ``pos[lo:hi]`` (the
    drones of b's mission, which image into its M) and the window stayed where it was; the
    caller checks that.
    """
    side = 2 * ego_half + 1
    r0 = ego_center[b, 0] - ego_half
    c0 = ego_center[b, 1] - ego_half
    # what changed inside the window: the footprints (M; on the map), the old marks' cells, then
    # the new marks (the drone's on top of T_L's, as _ego_full writes them)
    for k in range(lo, hi):
        pr = pos[k, 0]
        pc = pos[k, 1]
        for rr in range(pr - s, pr + s + 1):
            i = rr - r0
            if 0 <= i < side:
                for cc in range(pc - s, pc + s + 1):
                    j = cc - c0
                    if 0 <= j < side:
                        if with_zones and nofly[m, rr, cc]:
                            out_ego[b, i, j] = _NOFLY
                        else:
                            out_ego[b, i, j] = known[b, rr, cc]
    for k in range(2):
        rr = last_target[b, 0] if k == 0 else last_pos[b, 0]
        cc = last_target[b, 1] if k == 0 else last_pos[b, 1]
        i = rr - r0
        j = cc - c0
        if 0 <= i < side and 0 <= j < side:  # cells the drone stood on, or T_L: on the map
            if with_zones and nofly[m, rr, cc]:
                out_ego[b, i, j] = _NOFLY
            else:
                out_ego[b, i, j] = known[b, rr, cc]
    _write_marks(b, b, r0, c0, side, mark_target, mark_drone, pos, local_target, out_ego)


@nb.njit(parallel=True, **_JIT)
def observe_update_kernel(
    missions,
    first,
    map_index,
    flyable,
    nofly,
    zoned,
    s,
    ego_half,
    binary_visits,
    mark_target,
    mark_drone,
    detector,
    pos,
    steps,
    visits,
    known,
    ego_center,
    local_target,
    last_valid,
    last_steps,
    last_pos,
    last_center,
    last_target,
    out_state,
    out_ego,
):  # pragma: no cover - jitted
    """Bring the world's own observation buffers (one row per drone; mission q's drones are rows
    ``first[q] .. first[q + 1] - 1`` and share its M) up to date for the listed ``missions``
    (every row of each; the other rows stay as they were, their ``last_*`` with them), and
    record what each row now shows (``last_*``).

    A row is updated in place when its window did not move and every drone of its mission is at
    most one step on from the row's last observation (``steps`` up by 0 or 1, the drone at most
    one cell away: then M changed only inside the drones' current footprints); otherwise it is
    written from scratch. The cells of the old marks are written again whatever ``mark_target``
    was then, so a call may show T_L's mark or not regardless of the last one (a task without a
    target, the environments' ``show_target=False``, asks for none: no copy to take it out).
    """
    for i in nb.prange(missions.shape[0]):
        q = missions[i]
        lo = first[q]
        hi = first[q + 1]
        recent = True  # every drone of the mission at most one step on (checked before writing)
        for d in range(lo, hi):
            gap = steps[d] - last_steps[d]
            moved = abs(pos[d, 0] - last_pos[d, 0]) + abs(pos[d, 1] - last_pos[d, 1])
            if not (last_valid[d] and 0 <= gap <= 1 and moved <= gap):
                recent = False
        for b in range(lo, hi):
            m = map_index[b]
            _observe_state(
                b, b, m, s, binary_visits, flyable, detector, pos, visits, local_target,
                out_state,
            )  # fmt: skip
            same_window = (
                ego_center[b, 0] == last_center[b, 0] and ego_center[b, 1] == last_center[b, 1]
            )
            if recent and same_window:
                _ego_update(
                    b, lo, hi, m, s, ego_half, zoned[m], mark_target, mark_drone, pos,
                    ego_center, local_target, nofly, known, last_pos, last_target, out_ego,
                )  # fmt: skip
            else:
                _ego_full(
                    b, b, m, ego_half, zoned[m], mark_target, mark_drone, pos, ego_center,
                    local_target, nofly, known, out_ego,
                )  # fmt: skip
        for b in range(lo, hi):  # after every row of the mission is written (they read last_*)
            last_valid[b] = True
            last_steps[b] = steps[b]
            last_pos[b, 0] = pos[b, 0]
            last_pos[b, 1] = pos[b, 1]
            last_center[b, 0] = ego_center[b, 0]
            last_center[b, 1] = ego_center[b, 1]
            last_target[b, 0] = local_target[b, 0]
            last_target[b, 1] = local_target[b, 1]


@nb.njit(**_JIT)
def missions_of_rows(first, rows):  # pragma: no cover - jitted
    """The missions (sorted, each once) that the drone rows ``rows`` belong to."""
    wanted = np.zeros(first.shape[0] - 1, dtype=np.bool_)
    for r in range(rows.shape[0]):
        wanted[np.searchsorted(first, rows[r], side="right") - 1] = True
    return np.flatnonzero(wanted)


SERIAL.update({kernel: _serial_twin(kernel) for kernel in (observe_kernel, observe_update_kernel)})
