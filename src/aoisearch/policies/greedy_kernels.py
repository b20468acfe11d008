"""Compiled kernels of the greedy planner: cached view values, updated where the drone images.

Greedy's value of imaging an unimaged cell u is ``E(u) + bonus`` with the shrunk local mean

    E(u) = (m_u + c * prior) / (n_u + c),

where n_u and m_u are the number and the detector sum of the imaged cells within ``radius`` of u,
and c = ``prior_count``. The value of a view x (its footprint's unimaged cells) splits into three
sums that do not depend on the prior, which changes at every plan:

    G(x) = A(x) + prior * C(x) + bonus * U(x),
    A(x) = sum m_u / (n_u + c),  C(x) = sum c / (n_u + c),  U(x) = number of unimaged u.

The (3, H, W) ``terms`` of each mission hold A, C, U for every view centre. Imaging changes them
only near the drone (views within 2s + radius of it), so each step recomputes that window from
summed-area tables instead of the whole map, and a plan is one scan of the flyable area.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.policies.claims import is_claimed, nearer_to_another
from aoisearch.sim.paths import UNREACHABLE, travel_at


@nb.njit(cache=True, nogil=True)
def _integral(grid):  # pragma: no cover - jitted
    """Summed-area table with a zero first row and column: box sums in O(1)."""
    height, width = grid.shape
    out = np.zeros((height + 1, width + 1), dtype=np.float64)
    for r in range(height):
        acc = 0.0
        for c in range(width):
            acc += grid[r, c]
            out[r + 1, c + 1] = out[r, c + 1] + acc
    return out


@nb.njit(cache=True, nogil=True)
def _box(table, r0, r1, c0, c1):  # pragma: no cover - jitted
    """Sum over rows r0..r1-1 and columns c0..c1-1 of the grid behind ``table``."""
    return table[r1, c1] - table[r0, c1] - table[r1, c0] + table[r0, c0]


@nb.njit(cache=True, nogil=True)
def update_terms(
    missions, slots, lo, hi, seen, known, s, box, radius, prior_count, terms
):  # pragma: no cover - jitted
    """Recompute A, C, U of the views centred in rows lo..hi, cols lo..hi (inclusive, clipped).

    Args:
        missions: (K,) missions to update (the rows of ``seen`` and ``known`` to read).
        slots: (K,) the rows of ``terms`` they write (a fleet's drones share their mission's).
        lo: (K, 2) first view row and column of each window.
        hi: (K, 2) last view row and column of each window.
        seen: (B, H, W) imaged cells.
        known: (B, H, W) latest detector values (the allocentric map M).
        s: camera half size.
        box: (first row, last row, first col, last col) of the views whose footprint fits
            (:attr:`aoisearch.sim.World.allowed_box`).
        radius: neighbourhood half side of the estimate.
        prior_count: c, the weight of the prior in cells.
        terms: (slots, 3, H, W) A, C, U per view centre; written in the windows.
    """
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        slot_b = slots[i]
        vr0, vr1 = max(lo[i, 0], box[0]), min(hi[i, 0], box[1])
        vc0, vc1 = max(lo[i, 1], box[2]), min(hi[i, 1], box[3])
        if vr0 > vr1 or vc0 > vc1:
            continue
        ur0, ur1, uc0, uc1 = vr0 - s, vr1 + s + 1, vc0 - s, vc1 + s + 1  # their cells, half-open
        gr0, gr1 = max(ur0 - radius, 0), min(ur1 + radius, height)  # the cells' neighbourhoods
        gc0, gc1 = max(uc0 - radius, 0), min(uc1 + radius, width)
        count = np.zeros((gr1 - gr0, gc1 - gc0))
        mass = np.zeros((gr1 - gr0, gc1 - gc0))
        for r in range(gr0, gr1):
            for c in range(gc0, gc1):
                if seen[b, r, c]:
                    count[r - gr0, c - gc0] = 1.0
                    mass[r - gr0, c - gc0] = known[b, r, c]
        n_tab = _integral(count)
        m_tab = _integral(mass)
        a_cell = np.zeros((ur1 - ur0, uc1 - uc0))
        c_cell = np.zeros((ur1 - ur0, uc1 - uc0))
        u_cell = np.zeros((ur1 - ur0, uc1 - uc0))
        for r in range(ur0, ur1):
            a0, a1 = max(r - radius, gr0) - gr0, min(r + radius + 1, gr1) - gr0
            for c in range(uc0, uc1):
                if seen[b, r, c]:
                    continue
                b0, b1 = max(c - radius, gc0) - gc0, min(c + radius + 1, gc1) - gc0
                n = _box(n_tab, a0, a1, b0, b1)
                m = _box(m_tab, a0, a1, b0, b1)
                a_cell[r - ur0, c - uc0] = m / (n + prior_count)
                c_cell[r - ur0, c - uc0] = prior_count / (n + prior_count)
                u_cell[r - ur0, c - uc0] = 1.0
        a_tab = _integral(a_cell)
        c_tab = _integral(c_cell)
        u_tab = _integral(u_cell)
        side = 2 * s + 1
        for r in range(vr0, vr1 + 1):
            for c in range(vc0, vc1 + 1):
                r_lo, c_lo = r - s - ur0, c - s - uc0
                terms[slot_b, 0, r, c] = _box(a_tab, r_lo, r_lo + side, c_lo, c_lo + side)
                terms[slot_b, 1, r, c] = _box(c_tab, r_lo, r_lo + side, c_lo, c_lo + side)
                terms[slot_b, 2, r, c] = _box(u_tab, r_lo, r_lo + side, c_lo, c_lo + side)


@nb.njit(cache=True, nogil=True)
def plan_views(
    missions, slots, pos, terms, prior, bonus, flyable, map_index, slot, fields, claims, reach,
    targets, gains,
):  # pragma: no cover - jitted  # fmt: skip
    """The flyable view maximising G(x) / (travel + 1) for each listed mission.

    Travel is the shortest flyable path (:func:`aoisearch.sim.paths.travel_at`: the Manhattan
    distance on maps without zones). Ties go to the first view in row-major order. A mission with
    nothing left to gain gets its own cell and gain 0.

    Args:
        missions: (K,) missions to plan.
        slots: (K,) the rows of ``terms`` they read (:func:`update_terms`).
        pos: (B, 2) drone cells.
        terms: (slots, 3, H, W) A, C, U per view centre (:func:`update_terms`).
        prior: (B,) the uninformed prior of each mission.
        bonus: value added per unimaged cell.
        flyable: (M, H, W) the world's flyable cells.
        map_index: (B,) map of each mission.
        slot, fields: travel fields of the listed missions (:meth:`World.travel_fields`).
        claims: (K, C, 4) the views other drones of each listed drone's mission fly to (views
            within ``reach`` of one are skipped) and their cells (views nearer to another drone
            are taken only when none is nearer to this one): :mod:`aoisearch.policies.claims`;
            C = 0 without a fleet.
        reach: Chebyshev distance of a skipped view to a claim.
        targets: (B, 2) written for the listed missions.
        gains: (B,) written: the chosen view's value G.
    """
    height = terms.shape[2]
    width = terms.shape[3]
    for i in range(missions.shape[0]):
        b = missions[i]
        q = slots[i]
        m = map_index[b]
        pr = pos[b, 0]
        pc = pos[b, 1]
        p = prior[b]
        best = 0.0
        best_gain = 0.0
        br = pr
        bc = pc
        fleet = claims.shape[1] > 0
        other = 0.0  # a fleet drone's best view outside its share (taken if the share is empty)
        other_gain = 0.0
        orr = pr
        oc = pc
        for r in range(height):
            for c in range(width):
                if not flyable[m, r, c] or terms[q, 2, r, c] == 0.0:
                    continue  # not a view, or nothing new in its footprint
                if fleet and is_claimed(claims, i, r, c, reach):
                    continue  # another drone of the mission flies there
                travel = travel_at(fields, slot[i], pr, pc, r, c)
                if travel == UNREACHABLE:
                    continue
                gain = terms[q, 0, r, c] + p * terms[q, 1, r, c] + bonus * terms[q, 2, r, c]
                score = gain / (travel + 1.0)
                if fleet and nearer_to_another(claims, i, r, c, pr, pc):
                    if score > other and gain > 1e-12:
                        other = score
                        other_gain = gain
                        orr = r
                        oc = c
                elif score > best and gain > 1e-12:
                    best = score
                    best_gain = gain
                    br = r
                    bc = c
        if best_gain == 0.0:
            best_gain = other_gain
            br = orr
            bc = oc
        targets[b, 0] = br
        targets[b, 1] = bc
        gains[b] = best_gain


@nb.njit(cache=True, nogil=True)
def seen_means(missions, seen, known, out):  # pragma: no cover - jitted
    """out[b]: the mean detector value over the cells mission b has imaged (0 if none)."""
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        total = 0.0
        count = 0
        for r in range(height):
            for c in range(width):
                if seen[b, r, c]:
                    total += known[b, r, c]
                    count += 1
        out[b] = total / count if count > 0 else 0.0
