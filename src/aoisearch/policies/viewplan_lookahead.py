"""A two-view look-ahead for the view planner: choose the first view of the best short tour.

The myopic planner (:func:`aoisearch.policies.viewplan_kernels.plan_on_values`) flies to the view
with the largest worth per step of travel, G(x) / (d(x) + 1) ** e. Here the first view x of a
two-view tour x -> y is chosen by the tour's worth per step,

    max( G(x) / (d(x) + 1) ** e,  max over y of (G(x) + g * G(y | x)) / (d(x) + |x y| + 1) ** e ),

with G(y | x) the worth of y once x's footprint is imaged (the overlap of the two footprints
removed), |x y| the Manhattan distance (a lower bound of the second leg; the first leg is the
world's shortest flyable path), y within ``radius`` of x and the tour within the remaining budget.
x ranges over the ``num_candidates`` views of the best myopic worth among those within
``ratio`` of the myopic best, so a view that leads on to more worth nearby (inside a cluster)
is preferred over one of the same worth at its edge, and a view on the way to a rich one is
taken first.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.policies.claims import is_claimed, nearer_to_another
from aoisearch.sim.paths import UNREACHABLE, travel_at


@nb.njit(cache=True, nogil=True)
def _cost(x, exponent):  # pragma: no cover - jitted
    return x if exponent == 1.0 else x**exponent


@nb.njit(cache=True, nogil=True)
def _overlap(b, r, c, y, x, belief, seen, s, bonus):  # pragma: no cover - jitted
    """Worth of the unimaged cells in both footprints F(r, c) and F(y, x)."""
    acc = 0.0
    for rr in range(max(r, y) - s, min(r, y) + s + 1):
        for cc in range(max(c, x) - s, min(c, x) + s + 1):
            if not seen[b, rr, cc]:
                acc += belief[b, rr, cc] + bonus
    return acc


@nb.njit(cache=True, nogil=True)
def _overlap3(b, r, c, y, x, v, w, belief, seen, s, bonus):  # pragma: no cover - jitted
    """Worth of the unimaged cells in all three footprints F(r, c), F(y, x) and F(v, w)."""
    acc = 0.0
    for rr in range(max(r, y, v) - s, min(r, y, v) + s + 1):
        for cc in range(max(c, x, w) - s, min(c, x, w) + s + 1):
            if not seen[b, rr, cc]:
                acc += belief[b, rr, cc] + bonus
    return acc


@nb.njit(cache=True, nogil=True)
def tour_worth(
    b, r, c, d, budget, values, belief, seen, s, bonus, e, radius, discount, claims, i, reach,
    views,
):  # pragma: no cover - jitted  # fmt: skip
    """The best worth per step of x = (r, c) alone or followed by one view within ``radius``
    (``d``: travel to x; the pair must fit in ``budget``; in a fleet, no second view within
    ``reach`` of a view another drone of the mission flies to: ``claims[i]``). With ``views``
    = 3 the best pair x -> y is extended by a third view z within ``radius`` of y (its worth
    with the cells of both earlier footprints removed, the tour within the budget)."""
    height = values.shape[1]
    width = values.shape[2]
    g = values[b, r, c]
    best = g / _cost(d + 1.0, e)
    pair = -1.0
    br = -1
    bc = -1
    bgy = 0.0
    bstep = 0
    for y in range(max(r - radius, s), min(r + radius + 1, height - s)):
        for x in range(max(c - radius, s), min(c + radius + 1, width - s)):
            gy = values[b, y, x]
            if gy <= 1e-12 or (y == r and x == c):
                continue
            if claims.shape[1] > 0 and is_claimed(claims, i, y, x, reach):
                continue
            step = abs(y - r) + abs(x - c)
            if d + step > budget:
                continue
            if abs(y - r) <= 2 * s and abs(x - c) <= 2 * s:
                gy -= _overlap(b, r, c, y, x, belief, seen, s, bonus)
            score = (g + discount * gy) / _cost(d + step + 1.0, e)
            if score > best:
                best = score
            if score > pair:
                pair = score
                br = y
                bc = x
                bgy = gy
                bstep = step
    if views < 3 or br < 0:
        return best
    for v in range(max(br - radius, s), min(br + radius + 1, height - s)):
        for w in range(max(bc - radius, s), min(bc + radius + 1, width - s)):
            gz = values[b, v, w]
            if gz <= 1e-12 or (v == r and w == c) or (v == br and w == bc):
                continue
            if claims.shape[1] > 0 and is_claimed(claims, i, v, w, reach):
                continue
            step = bstep + abs(v - br) + abs(w - bc)
            if d + step > budget:
                continue
            near_x = abs(v - r) <= 2 * s and abs(w - c) <= 2 * s
            near_y = abs(v - br) <= 2 * s and abs(w - bc) <= 2 * s
            if near_x:
                gz -= _overlap(b, r, c, v, w, belief, seen, s, bonus)
            if near_y:
                gz -= _overlap(b, br, bc, v, w, belief, seen, s, bonus)
            if near_x and near_y and abs(br - r) <= 2 * s and abs(bc - c) <= 2 * s:
                gz += _overlap3(b, r, c, br, bc, v, w, belief, seen, s, bonus)
            score = (g + discount * (bgy + gz)) / _cost(d + step + 1.0, e)
            if score > best:
                best = score
    return best


@nb.njit(cache=True, nogil=True)
def plan_lookahead(
    missions, pos, values, row_max, belief, seen, s, bonus, remaining, travel_exponent, slot,
    fields, num_candidates, ratio, radius, discount, claims, reach, views, targets, gains,
):  # pragma: no cover - jitted  # fmt: skip
    """Re-choose each listed mission's view by :func:`tour_worth` among its best myopic views.

    ``targets`` / ``gains`` hold the myopic plan on entry (:func:`plan_on_values`, which found
    the best myopic worth per step) and the look-ahead's choice on return. Candidates: the
    ``num_candidates`` views of largest G / (d + 1) ** e (ties: the first found, rows outwards
    from the drone as :func:`plan_on_values` scans) that reach ``ratio`` times the best; each
    is scored by :func:`tour_worth`; the best wins (ties: the larger myopic worth).

    In a fleet (``claims``: (len(missions), C, 4), :func:`aoisearch.policies.claims.claims_of`;
    C = 0 for one drone) the candidates obey the myopic plan's claim rules: none within ``reach``
    of another drone's view, and none outside the drone's share (views nearer to another drone)
    unless the myopic plan had to leave it (its share held nothing).
    """
    height = values.shape[1]
    width = values.shape[2]
    e = travel_exponent
    k_max = num_candidates
    cand_r = np.zeros(k_max, dtype=np.int64)
    cand_c = np.zeros(k_max, dtype=np.int64)
    cand_d = np.zeros(k_max, dtype=np.int64)
    cand_s = np.zeros(k_max, dtype=np.float64)
    for i in range(missions.shape[0]):
        b = missions[i]
        if gains[b] <= 0.0:
            continue
        pr = pos[b, 0]
        pc = pos[b, 1]
        budget = remaining[b]
        tr = targets[b, 0]
        tc = targets[b, 1]
        d0 = travel_at(fields, slot[i], pr, pc, tr, tc)
        fleet = claims.shape[1] > 0
        share = fleet and not nearer_to_another(claims, i, tr, tc, pr, pc)
        top = values[b, tr, tc] / _cost(d0 + 1.0, e)
        thr = ratio * top
        g_max = 0.0
        for r in range(height):
            if row_max[b, r] > g_max:
                g_max = row_max[b, r]
        n = 0
        for dr in range(height):
            floor = thr if n < k_max else max(thr, cand_s[n - 1])
            if dr > budget or g_max / _cost(dr + 1.0, e) < floor:
                break
            for sign in (-1, 1):
                if dr == 0 and sign == 1:
                    continue
                r = pr + sign * dr
                if r < 0 or r >= height:
                    continue
                floor = thr if n < k_max else max(thr, cand_s[n - 1])
                if row_max[b, r] / _cost(dr + 1.0, e) < floor:
                    continue
                span = (row_max[b, r] / floor) ** (1.0 / e) - 1.0 - dr
                cols = int(span) + 1
                for c in range(max(pc - cols, 0), min(pc + cols + 1, width)):
                    g = values[b, r, c]
                    if g <= 1e-12:
                        continue
                    floor = thr if n < k_max else max(thr, cand_s[n - 1])
                    near = dr + abs(c - pc)
                    if near > budget or g / _cost(near + 1.0, e) < floor:
                        continue
                    if fleet and is_claimed(claims, i, r, c, reach):
                        continue
                    if share and nearer_to_another(claims, i, r, c, pr, pc):
                        continue
                    d = travel_at(fields, slot[i], pr, pc, r, c)
                    if d == UNREACHABLE or d > budget:
                        continue
                    score = g / _cost(d + 1.0, e)
                    if score < floor or (n == k_max and score <= cand_s[n - 1]):
                        continue
                    j = n if n < k_max else k_max - 1  # insert, sorted by score, stable
                    while j > 0 and cand_s[j - 1] < score:
                        if j < k_max:
                            cand_s[j] = cand_s[j - 1]
                            cand_r[j] = cand_r[j - 1]
                            cand_c[j] = cand_c[j - 1]
                            cand_d[j] = cand_d[j - 1]
                        j -= 1
                    cand_s[j] = score
                    cand_r[j] = r
                    cand_c[j] = c
                    cand_d[j] = d
                    if n < k_max:
                        n += 1
        best = -1.0
        for j in range(n):
            w = tour_worth(
                b, cand_r[j], cand_c[j], cand_d[j], budget, values, belief, seen, s, bonus, e,
                radius, discount, claims, i, reach, views,
            )  # fmt: skip
            if w > best:
                best = w
                targets[b, 0] = cand_r[j]
                targets[b, 1] = cand_c[j]
                gains[b] = values[b, cand_r[j], cand_c[j]]
