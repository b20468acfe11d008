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


BLOCK = 16
"""Side of the blocks of views whose largest A, C and U bound a plan's search."""


@nb.njit(cache=True, nogil=True)
def block_maxima(
    missions, slots, lo, hi, terms, flyable, map_index, block, out
):  # pragma: no cover - jitted
    """Recompute the largest A, C, U over the flyable views of every block the windows touch.

    Args:
        missions, slots, lo, hi: the missions, their rows of ``terms`` and the view windows of
            :func:`update_terms`.
        terms: (slots, 3, H, W) A, C, U per view centre.
        flyable: (M, H, W) the world's flyable cells; map_index: (B,) map of each mission.
        block: block side in views.
        out: (slots, 3, ceil(H / block), ceil(W / block)) written for the touched blocks.
    """
    height = terms.shape[2]
    width = terms.shape[3]
    for i in range(missions.shape[0]):
        b = slots[i]
        m = map_index[missions[i]]
        br0, br1 = max(lo[i, 0], 0) // block, min(hi[i, 0], height - 1) // block
        bc0, bc1 = max(lo[i, 1], 0) // block, min(hi[i, 1], width - 1) // block
        for br in range(br0, br1 + 1):
            for bc in range(bc0, bc1 + 1):
                best_a = 0.0
                best_c = 0.0
                best_u = 0.0
                for r in range(br * block, min((br + 1) * block, height)):
                    for c in range(bc * block, min((bc + 1) * block, width)):
                        if flyable[m, r, c] and terms[b, 2, r, c] != 0.0:
                            best_a = max(best_a, terms[b, 0, r, c])
                            best_c = max(best_c, terms[b, 1, r, c])
                            best_u = max(best_u, terms[b, 2, r, c])
                out[b, 0, br, bc] = best_a
                out[b, 1, br, bc] = best_c
                out[b, 2, br, bc] = best_u


@nb.njit(cache=True, nogil=True)
def _search_block(
    q, i, m, k, nbc, block, pr, pc, p, bonus, terms, flyable, slot, fields, best
):  # pragma: no cover - jitted
    """Scan block k's views as :func:`plan_views` does; ``best`` = (score, gain, index, r, c)."""
    height = terms.shape[2]
    width = terms.shape[3]
    score_best, gain_best, at_best, r_best, c_best = best
    br = k // nbc
    bc = k % nbc
    for r in range(br * block, min((br + 1) * block, height)):
        for c in range(bc * block, min((bc + 1) * block, width)):
            if not flyable[m, r, c] or terms[q, 2, r, c] == 0.0:
                continue
            travel = travel_at(fields, slot[i], pr, pc, r, c)
            if travel == UNREACHABLE:
                continue
            gain = terms[q, 0, r, c] + p * terms[q, 1, r, c] + bonus * terms[q, 2, r, c]
            score = gain / (travel + 1.0)
            at = r * width + c
            if gain > 1e-12 and (
                score > score_best or (score == score_best and at_best >= 0 and at < at_best)
            ):
                score_best, gain_best, at_best, r_best, c_best = score, gain, at, r, c
    return score_best, gain_best, at_best, r_best, c_best


@nb.njit(cache=True, nogil=True)
def plan_views_bounded(
    missions, slots, pos, terms, prior, bonus, flyable, map_index, slot, fields, maxima, block,
    targets, gains,
):  # pragma: no cover - jitted  # fmt: skip
    """What :func:`plan_views` chooses without claims (one drone per mission), searching only the
    blocks that could hold the best view.

    A block's views gain at most ``max A + prior * max C + bonus * max U`` (every term is
    non-negative, and rounding is monotone, so the bound holds in floating point too) and lie at
    least the Manhattan distance to the block away (a flyable path is never shorter). The block of
    the largest bound is searched first, then the others whose bound reaches the best score so
    far, in decreasing order of bound; ties go to the first view in row-major order, as in the
    full scan. A plan costs one pass over the blocks plus the blocks searched, not the map.

    Args:
        missions ... fields: as :func:`plan_views` (without the claims).
        maxima: (slots, 3, nbr, nbc) the blocks' largest A, C, U (:func:`block_maxima`).
        block: block side in views.
        targets, gains: written for the listed missions.
    """
    height = terms.shape[2]
    width = terms.shape[3]
    nbr = maxima.shape[2]
    nbc = maxima.shape[3]
    bounds = np.empty(nbr * nbc)
    for i in range(missions.shape[0]):
        b = missions[i]
        q = slots[i]
        m = map_index[b]
        pr = pos[b, 0]
        pc = pos[b, 1]
        p = prior[b]
        top_k = -1
        top = 0.0
        for br in range(nbr):
            r0 = br * block
            r1 = min(r0 + block, height) - 1
            dr = r0 - pr if pr < r0 else (pr - r1 if pr > r1 else 0)
            for bc in range(nbc):
                k = br * nbc + bc
                if maxima[q, 2, br, bc] == 0.0:
                    bounds[k] = 0.0  # no view with anything new
                    continue
                c0 = bc * block
                c1 = min(c0 + block, width) - 1
                dc = c0 - pc if pc < c0 else (pc - c1 if pc > c1 else 0)
                gain = maxima[q, 0, br, bc] + p * maxima[q, 1, br, bc]
                gain = gain + bonus * maxima[q, 2, br, bc]
                bounds[k] = gain / (dr + dc + 1.0)
                if bounds[k] > top:
                    top = bounds[k]
                    top_k = k
        best = (0.0, 0.0, -1, pr, pc)
        if top_k >= 0:
            args = (nbc, block, pr, pc, p, bonus, terms, flyable, slot, fields)
            best = _search_block(q, i, m, top_k, *args, best)
            candidates = np.flatnonzero((bounds >= best[0]) & (bounds > 0.0))
            order = candidates[np.argsort(-bounds[candidates])]
            for j in range(order.shape[0]):
                k = order[j]
                if bounds[k] < best[0]:
                    break
                if k != top_k:
                    best = _search_block(q, i, m, k, *args, best)
        targets[b, 0] = best[3]
        targets[b, 1] = best[4]
        gains[b] = best[1]


@nb.njit(cache=True, nogil=True)
def row_sums(missions, slots, lo, hi, seen, known, sums, counts):  # pragma: no cover - jitted
    """Recompute the detector sum and the count of the imaged cells of rows lo..hi (inclusive,
    clipped) of each listed mission into its slot's row of ``sums``, ``counts`` (slots, H)."""
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        q = slots[i]
        for r in range(max(lo[i], 0), min(hi[i], height - 1) + 1):
            total = 0.0
            count = 0
            for c in range(width):
                if seen[b, r, c]:
                    total += known[b, r, c]
                    count += 1
            sums[q, r] = total
            counts[q, r] = count


@nb.njit(cache=True, nogil=True)
def means_of_rows(missions, slots, sums, counts, out):  # pragma: no cover - jitted
    """out[b]: the mean detector value over the imaged cells, from :func:`row_sums` (0 if none).

    The same mean as :func:`seen_means` up to rounding (the sum is taken row by row), read in
    O(H) instead of O(H W).
    """
    for i in range(missions.shape[0]):
        b = missions[i]
        q = slots[i]
        total = 0.0
        count = 0
        for r in range(sums.shape[1]):
            total += sums[q, r]
            count += counts[q, r]
        out[b] = total / count if count > 0 else 0.0
