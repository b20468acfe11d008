"""Compiled kernels of the batched world: pure functions of arrays, one mission per ``prange`` lane.

Every kernel is checked against the slow, obviously-correct :mod:`aoisearch.sim.reference` in the
tests. Arrays are passed in (nothing is allocated here) so the world can reuse its buffers.
"""

from __future__ import annotations

import os
import types
from typing import Any

import numba as nb
import numpy as np

from aoisearch.sim.constants import (
    ACTION_DELTAS,
    UNSEEN_VALUE,
    EgoMode,
)

_NAVIGATE = int(EgoMode.NAVIGATE)
_EXPLOIT = int(EgoMode.EXPLOIT)
_FOLLOW = int(EgoMode.FOLLOW)
_UNSEEN = np.float32(UNSEEN_VALUE)
_MAX_VISITS = 65535

_JIT = {"cache": True, "nogil": True}

# Numba's own thread pool, not OpenMP: the world changes its thread count per batch size, and with
# the OpenMP layer that also changed the thread count torch uses (SB3 training ran 4x slower).
# An explicit NUMBA_THREADING_LAYER still wins.
if "NUMBA_THREADING_LAYER" not in os.environ:
    nb.config.THREADING_LAYER = "workqueue"


@nb.njit(**_JIT)
def _flyable(flyable, m, r, c, height, width):  # pragma: no cover - jitted
    """Whether (r, c) is on the map and flyable on map m (:mod:`aoisearch.sim.flight`)."""
    return 0 <= r < height and 0 <= c < width and flyable[m, r, c]


@nb.njit(**_JIT)
def _local_target(cr, cc, tr, tc, ego_half, s, flyable, m):  # pragma: no cover - jitted
    """The flyable cell of the window centred at (cr, cc) closest to (tr, tc).

    The point is first clamped into the window and the allowed area; if a no-fly zone holds it,
    the flyable window cell nearest to it is taken (Manhattan; ties: the first in row-major order).
    """
    height = flyable.shape[1]
    width = flyable.shape[2]
    lo_r = max(cr - ego_half, s)
    hi_r = min(cr + ego_half, height - 1 - s)
    lo_c = max(cc - ego_half, s)
    hi_c = min(cc + ego_half, width - 1 - s)
    r = min(max(int(np.floor(tr + 0.5)), lo_r), hi_r)
    c = min(max(int(np.floor(tc + 0.5)), lo_c), hi_c)
    if flyable[m, r, c]:
        return r, c
    best = -1
    br, bc = cr, cc  # the drone's own cell is flyable
    for rr in range(lo_r, hi_r + 1):
        for c2 in range(lo_c, hi_c + 1):
            if flyable[m, rr, c2]:
                d = abs(rr - r) + abs(c2 - c)
                if best < 0 or d < best:
                    best = d
                    br, bc = rr, c2
    return br, bc


@nb.njit(**_JIT)
def _image_footprint(
    b0,
    b1,
    i,
    j,
    m,
    r,
    c,
    s,
    truth,
    detector,
    region_id,
    aoi_threshold,
    seen,
    known,
    region_imaged,
    region_aoi_seen,
    owner,
):  # pragma: no cover - jitted
    """Write the footprint of drone j of mission i into M; return (newly imaged cells, their truth
    mass, detector mass, cells now imaged by a second drone).

    Rows b0..b1-1 hold mission i's knowledge (one row per drone, kept equal: one row without a
    fleet, :mod:`aoisearch.sim.fleet`); a cell is new when the mission never imaged it. ``owner``
    (missions, H, W) holds the first drone to image each cell, -1 once a second one did; an empty
    ``owner`` (no fleet) tracks nothing.
    """
    track = owner.shape[0] > 0
    new_cells = 0
    new_truth = 0.0
    new_det = 0.0
    twice = 0
    for rr in range(r - s, r + s + 1):
        for cc in range(c - s, c + s + 1):
            v = detector[m, rr, cc]
            if known[b0, rr, cc] != v:  # M holds the latest value (the field's detector changes)
                for x in range(b0, b1):
                    known[x, rr, cc] = v
            if not seen[b0, rr, cc]:
                new_cells += 1
                new_truth += truth[m, rr, cc]
                new_det += v
                k = region_id[rr, cc]
                for x in range(b0, b1):
                    seen[x, rr, cc] = True
                    region_imaged[x, k] += 1
                    if v > aoi_threshold:
                        region_aoi_seen[x, k] += 1
                if track:
                    owner[i, rr, cc] = j
            elif track:
                o = owner[i, rr, cc]
                if o >= 0 and o != j:
                    owner[i, rr, cc] = -1
                    twice += 1
    return new_cells, new_truth, new_det, twice


@nb.njit(parallel=True, **_JIT)
def reset_kernel(
    missions,
    first,
    starts,
    map_index,
    flyable,
    s,
    ego_half,
    truth,
    detector,
    region_id,
    centroids,
    aoi_threshold,
    pos,
    steps,
    done,
    seen,
    visits,
    known,
    region_flown,
    region_imaged,
    region_aoi_seen,
    aoi_mass,
    imaged_count,
    flown_count,
    aoi_total,
    ego_center,
    local_target,
    target_region,
    hist_aoi,
    hist_flown,
    hist_imaged,
    record_history,
    owner,
    overlap,
):  # pragma: no cover - jitted
    """Start the missions listed in ``missions``: their drones (rows ``first[i]..first[i+1]-1``
    of mission i; row i alone without a fleet) at ``starts`` (one row per drone, in row order)."""
    height = truth.shape[1]
    width = truth.shape[2]
    num_cells = height * width
    offsets = np.zeros(missions.shape[0] + 1, dtype=np.int64)
    for i in range(missions.shape[0]):
        offsets[i + 1] = offsets[i] + first[missions[i] + 1] - first[missions[i]]
    for n in nb.prange(missions.shape[0]):
        i = missions[n]
        b0 = first[i]
        b1 = first[i + 1]
        for b in range(b0, b1):
            seen[b] = False
            visits[b] = 0
            known[b] = _UNSEEN
            region_flown[b] = 0
            region_imaged[b] = 0
            region_aoi_seen[b] = 0
            imaged_count[b] = 0
            aoi_mass[b] = 0.0
        if owner.shape[0] > 0:
            overlap[i] = 0
        for b in range(b0, b1):
            m = map_index[b]
            r = starts[offsets[n] + b - b0, 0]
            c = starts[offsets[n] + b - b0, 1]
            pos[b, 0] = r
            pos[b, 1] = c
            steps[b] = 0
            done[b] = False
            visits[b, r, c] = 1
            region_flown[b, region_id[r, c]] = 1
            flown_count[b] = 1
            cells, mass, _, twice = _image_footprint(
                b0,
                b1,
                i,
                b - b0,
                m,
                r,
                c,
                s,
                truth,
                detector,
                region_id,
                aoi_threshold,
                seen,
                known,
                region_imaged,
                region_aoi_seen,
                owner,
            )
            for x in range(b0, b1):
                imaged_count[x] += cells
                aoi_mass[x] += mass
            if owner.shape[0] > 0:
                overlap[i] += twice
            ego_center[b, 0] = r
            ego_center[b, 1] = c
            k = target_region[b]
            tr, tc = _local_target(r, c, centroids[k, 0], centroids[k, 1], ego_half, s, flyable, m)
            local_target[b, 0] = tr
            local_target[b, 1] = tc
        if record_history:
            for b in range(b0, b1):
                total = aoi_total[map_index[b]]
                hist_aoi[b, 0] = aoi_mass[b] / total if total > 0 else 0.0
                hist_flown[b, 0] = 1.0 / num_cells
                hist_imaged[b, 0] = imaged_count[b] / num_cells


@nb.njit(parallel=True, **_JIT)
def step_kernel(
    actions,
    first,
    map_index,
    flyable,
    s,
    ego_half,
    budget,
    truth,
    detector,
    region_id,
    centroids,
    aoi_threshold,
    pos,
    steps,
    done,
    seen,
    visits,
    known,
    region_flown,
    region_imaged,
    region_aoi_seen,
    aoi_mass,
    imaged_count,
    flown_count,
    aoi_total,
    ego_center,
    local_target,
    target_region,
    ego_mode,
    hist_aoi,
    hist_flown,
    hist_imaged,
    record_history,
    share_cells,
    owner,
    overlap,
    out_active,
    out_moved,
    out_prev_visits,
    out_cell_value,
    out_new_cells,
    out_new_truth,
    out_new_detector,
    out_reached_target,
    out_in_target_region,
):  # pragma: no cover - jitted
    """Advance every drone that is not done by one action; fill the per-step outputs.

    Mission i's drones are rows ``first[i]..first[i+1]-1`` (row i alone without a fleet); they
    move in row order and image into the mission's shared knowledge, so a cell counts as new for
    the first of them to image it. With ``share_cells`` False a move onto a cell another drone of
    the mission holds (its new cell if it moved already) is a hover.
    """
    height = truth.shape[1]
    width = truth.shape[2]
    num_cells = height * width
    for i in nb.prange(first.shape[0] - 1):
        b0 = first[i]
        b1 = first[i + 1]
        mission_cells = 0
        mission_mass = 0.0
        last_t = -1
        last_m = 0
        for b in range(b0, b1):
            if done[b]:
                out_active[b] = False
                out_moved[b] = False
                out_prev_visits[b] = 0
                out_cell_value[b] = 0.0
                out_new_cells[b] = 0
                out_new_truth[b] = 0.0
                out_new_detector[b] = 0.0
                out_reached_target[b] = False
                out_in_target_region[b] = False
                continue
            m = map_index[b]
            a = actions[b]
            r = pos[b, 0]
            c = pos[b, 1]
            nr = r + ACTION_DELTAS[a, 0]
            nc = c + ACTION_DELTAS[a, 1]
            if not _flyable(flyable, m, nr, nc, height, width):
                nr = r
                nc = c
            if not share_cells:
                for o in range(b0, b1):
                    if o != b and pos[o, 0] == nr and pos[o, 1] == nc:
                        nr = r
                        nc = c
            moved = nr != r or nc != c
            pos[b, 0] = nr
            pos[b, 1] = nc
            steps[b] += 1
            prev = visits[b, nr, nc]
            if prev < _MAX_VISITS:
                visits[b, nr, nc] = prev + 1
            if prev == 0:
                flown_count[b] += 1
                region_flown[b, region_id[nr, nc]] += 1
            cells, mass, det_mass, twice = _image_footprint(
                b0,
                b1,
                i,
                b - b0,
                m,
                nr,
                nc,
                s,
                truth,
                detector,
                region_id,
                aoi_threshold,
                seen,
                known,
                region_imaged,
                region_aoi_seen,
                owner,
            )
            mission_cells += cells
            mission_mass += mass
            if owner.shape[0] > 0:
                overlap[i] += twice
            # The local target and the window follow the current ego mode (BRIEF §2).
            tr = local_target[b, 0]
            tc = local_target[b, 1]
            reached = abs(nr - tr) <= s and abs(nc - tc) <= s
            mode = ego_mode[b]
            recentre = (
                mode == _FOLLOW
                or (mode == _NAVIGATE and reached)
                or (
                    mode == _EXPLOIT
                    and (
                        abs(nr - ego_center[b, 0]) > ego_half
                        or abs(nc - ego_center[b, 1]) > ego_half
                    )
                )
            )
            if recentre:
                ego_center[b, 0] = nr
                ego_center[b, 1] = nc
                k = target_region[b]
                tr, tc = _local_target(
                    nr, nc, centroids[k, 0], centroids[k, 1], ego_half, s, flyable, m
                )
                local_target[b, 0] = tr
                local_target[b, 1] = tc
            t = steps[b]
            if t >= budget:
                done[b] = True
            if record_history:
                hist_flown[b, t] = flown_count[b] / num_cells
            last_t = t
            last_m = m
            out_active[b] = True
            out_moved[b] = moved
            out_prev_visits[b] = prev
            out_cell_value[b] = detector[m, nr, nc]
            out_new_cells[b] = cells
            out_new_truth[b] = mass
            out_new_detector[b] = det_mass
            out_reached_target[b] = reached
            out_in_target_region[b] = region_id[nr, nc] == target_region[b]
        if last_t < 0:
            continue  # every drone of the mission was done
        for x in range(b0, b1):
            imaged_count[x] += mission_cells
            aoi_mass[x] += mission_mass
        if record_history:
            total = aoi_total[last_m]
            for x in range(b0, b1):
                hist_aoi[x, last_t] = aoi_mass[x] / total if total > 0 else 0.0
                hist_imaged[x, last_t] = imaged_count[x] / num_cells


@nb.njit(parallel=True, **_JIT)
def retarget_kernel(
    missions,
    regions,
    modes,
    s,
    ego_half,
    centroids,
    flyable,
    map_index,
    pos,
    ego_center,
    local_target,
    target_region,
    ego_mode,
):  # pragma: no cover - jitted
    """Give the listed missions a new target region and ego mode; re-centre m_t on the drone."""
    for i in nb.prange(missions.shape[0]):
        b = missions[i]
        k = regions[i]
        target_region[b] = k
        ego_mode[b] = modes[i]
        r = pos[b, 0]
        c = pos[b, 1]
        ego_center[b, 0] = r
        ego_center[b, 1] = c
        tr, tc = _local_target(
            r, c, centroids[k, 0], centroids[k, 1], ego_half, s, flyable, map_index[b]
        )
        local_target[b, 0] = tr
        local_target[b, 1] = tc


@nb.njit(**_JIT)
def all_below(values, n):  # pragma: no cover - jitted
    """Whether every value lies in [0, n)."""
    for v in values:  # noqa: SIM110 (a compiled loop, not a generator)
        if v < 0 or v >= n:
            return False
    return True


@nb.njit(**_JIT)
def aoi_coverage(aoi_mass, aoi_total, map_index, out):  # pragma: no cover - jitted
    """out[b]: the truth mass mission b imaged / its map's (0 on a map without AoI)."""
    for b in range(out.shape[0]):
        total = aoi_total[map_index[b]]
        out[b] = aoi_mass[b] / total if total > 0 else 0.0


def _serial_twin(kernel: Any) -> Any:
    """``kernel`` compiled again without parallel regions (its ``prange`` runs as ``range``).

    Small batches call the twin: waking a thread pool costs more than a few missions' work, and
    no thread count has to change for it (with the OpenMP layer that would change torch's too).
    The twin is a new function object with its own name, so Numba's disk cache keeps them apart.
    """
    fn = kernel.py_func
    twin = types.FunctionType(
        fn.__code__, fn.__globals__, f"{fn.__name__}_serial", fn.__defaults__, fn.__closure__
    )
    twin.__qualname__ = f"{fn.__qualname__}_serial"
    twin.__doc__ = fn.__doc__
    return nb.njit(**_JIT)(twin)


SERIAL: dict[Any, Any] = {
    kernel: _serial_twin(kernel) for kernel in (reset_kernel, step_kernel, retarget_kernel)
}
"""parallel kernel -> its serial twin (same code, same results; :meth:`World._run` picks);
:mod:`aoisearch.sim.observe_kernels` adds its own."""
