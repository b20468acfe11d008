"""Compiled kernels of the policy over viewpoints: the candidate views and their window sums.

A view x (an allowed drone cell) is worth what the view planner gives it and keeps up to date
(:func:`aoisearch.policies.viewplan_kernels.view_values`): the belief mass of the unimaged cells
of its footprint plus a bonus per unimaged cell, G(x), divided by (d(x) + 1) ** e with d(x) the
shortest flyable path from the drone (:func:`aoisearch.sim.paths.travel_at`); views that hold no
unimaged cell, or that the drone cannot reach within the remaining budget, are no candidates.

The map is cut into tiles of one footprint; the candidates of a mission are the best view of
``num_score`` tiles by that worth and of ``num_gain`` further tiles by G(x) / (d(x) + 1) ** e_far
(a weaker travel discount: far, rich ground), picked greedily and suppressing the 8 tiles around
each pick so that the candidates spread over the map. The first candidate is the planner's own
choice up to ties (the best view of the best tile).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.paths import UNREACHABLE, travel_at


@nb.njit(cache=True, nogil=True)
def _discount(x, exponent):  # pragma: no cover - jitted
    """x ** exponent, without a pow for the common exponents (the scan's hot spot)."""
    if exponent == 1.0:
        return x
    if exponent == 0.5:
        return np.sqrt(x)
    if exponent == 0.0:
        return 1.0
    return x**exponent


@nb.njit(cache=True, nogil=True)
def _pick(tile_value, suppressed, tile_r, tile_c, cand, kind, b, k, label):  # pragma: no cover
    """The best unsuppressed tile: written as candidate k of mission b; False when none."""
    best = 0.0
    bi = -1
    bj = -1
    for i in range(tile_value.shape[0]):
        for j in range(tile_value.shape[1]):
            if not suppressed[i, j] and tile_value[i, j] > best:
                best = tile_value[i, j]
                bi = i
                bj = j
    if bi < 0:
        return False
    cand[b, k, 0] = tile_r[bi, bj]
    cand[b, k, 1] = tile_c[bi, bj]
    kind[b, k] = label
    for i in range(max(bi - 1, 0), min(bi + 2, tile_value.shape[0])):
        for j in range(max(bj - 1, 0), min(bj + 2, tile_value.shape[1])):
            suppressed[i, j] = True
    return True


@nb.njit(cache=True, nogil=True)
def candidate_views(
    missions, pos, values, row_max, remaining, s, travel_exponent, far_exponent, map_index, slot,
    fields, num_score, num_gain, cand, kind, count,
):  # pragma: no cover - jitted  # fmt: skip
    """The candidate views of each listed mission.

    Args:
        missions: (K,) missions to plan.
        pos: (B, 2) drone cells.
        values: (B, H, W) every view's G(x), 0 where no view or nothing unimaged (the view
            planner's :func:`~aoisearch.policies.viewplan_kernels.view_values`).
        row_max: (B, H) the largest G of each row (rows at 0 are skipped).
        remaining: (B,) steps left in each mission's budget.
        s: camera half size (tiles are 2 s + 1 cells on a side).
        travel_exponent: e of the planner's worth G / (d + 1) ** e.
        far_exponent: e_far of the second group of candidates.
        map_index: (B,) map of each mission.
        slot, fields: travel fields of the listed missions (:meth:`World.travel_fields`).
        num_score, num_gain: candidates of each group.
        cand: (B, num_score + num_gain, 2) written: the candidate views (unused slots: -1).
        kind: (B, num_score + num_gain) written: 0 planner's worth, 1 far group, -1 unused.
        count: (B,) written: the number of candidates (0: nothing left to image in reach).
    """
    height = values.shape[1]
    width = values.shape[2]
    side = 2 * s + 1
    n_tr = (height + side - 1) // side
    n_tc = (width + side - 1) // side
    score_v = np.zeros((n_tr, n_tc), dtype=np.float64)
    far_v = np.zeros((n_tr, n_tc), dtype=np.float64)
    score_r = np.zeros((n_tr, n_tc), dtype=np.int64)
    score_c = np.zeros((n_tr, n_tc), dtype=np.int64)
    far_r = np.zeros((n_tr, n_tc), dtype=np.int64)
    far_c = np.zeros((n_tr, n_tc), dtype=np.int64)
    suppressed = np.zeros((n_tr, n_tc), dtype=np.bool_)
    for i in range(missions.shape[0]):
        b = missions[i]
        score_v[:] = 0.0
        far_v[:] = 0.0
        suppressed[:] = False
        pr = pos[b, 0]
        pc = pos[b, 1]
        budget = remaining[b]
        for r in range(height):
            if row_max[b, r] <= 1e-12 or abs(r - pr) > budget:
                continue
            for c in range(width):
                gain = values[b, r, c]
                if gain <= 1e-12:
                    continue  # not a view, or nothing unimaged in its footprint
                d = travel_at(fields, slot[i], pr, pc, r, c)
                if d == UNREACHABLE or d > budget:
                    continue
                score = gain / _discount(d + 1.0, travel_exponent)
                far = gain / _discount(d + 1.0, far_exponent)
                tr = r // side
                tc = c // side
                if score > score_v[tr, tc]:
                    score_v[tr, tc] = score
                    score_r[tr, tc] = r
                    score_c[tr, tc] = c
                if far > far_v[tr, tc]:
                    far_v[tr, tc] = far
                    far_r[tr, tc] = r
                    far_c[tr, tc] = c
        n = 0
        for k in range(cand.shape[1]):
            cand[b, k, 0] = -1
            cand[b, k, 1] = -1
            kind[b, k] = -1
        for _ in range(num_score):
            if not _pick(score_v, suppressed, score_r, score_c, cand, kind, b, n, 0):
                break
            n += 1
        for _ in range(num_gain):
            if not _pick(far_v, suppressed, far_r, far_c, cand, kind, b, n, 1):
                break
            n += 1
        count[b] = n


@nb.njit(cache=True, nogil=True)
def window_stats(
    missions, cand, count, value, index, seen, known, half, bonus, out
):  # pragma: no cover - jitted
    """Sums over the window of half side ``half`` (clipped to the map) around each candidate.

    ``out[b, k]`` gets (sum of value + bonus over the unimaged cells, unimaged cells, sum of the
    detector values over the imaged cells, imaged cells), with ``value[index[b]]`` the (H, W)
    value grid of mission b (the belief: ``index`` = the mission; the truth: its map).
    """
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        v = index[b]
        for k in range(count[b]):
            r = cand[b, k, 0]
            c = cand[b, k, 1]
            g = 0.0
            n = 0.0
            ks = 0.0
            ns = 0.0
            for y in range(max(r - half, 0), min(r + half + 1, height)):
                for x in range(max(c - half, 0), min(c + half + 1, width)):
                    if seen[b, y, x]:
                        ks += known[b, y, x]
                        ns += 1.0
                    else:
                        g += value[v, y, x] + bonus
                        n += 1.0
            out[b, k, 0] = g
            out[b, k, 1] = n
            out[b, k, 2] = ks
            out[b, k, 3] = ns
