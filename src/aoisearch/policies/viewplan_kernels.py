"""Compiled kernels of the view planner: footprint sums of the belief, the best view per mission.

A view x (an allowed drone cell) is worth the expected AoI mass of the unimaged cells of its
footprint under the belief b, plus a small bonus per unimaged cell,

    G(x) = sum over unimaged u in F(x) of (b(u) + bonus),

and the planner flies to the view maximising G(x) / (d(x) + 1) ** travel_exponent among the views
it can reach before the battery is spent (d(x) <= remaining steps), with d(x) the travel from the
drone: the length of the shortest flyable path (:func:`aoisearch.sim.paths.travel_at`). Rows of
views are scanned outwards from the drone and pruned by an upper bound of a view's worth.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.paths import UNREACHABLE, travel_at


@nb.njit(cache=True, nogil=True)
def _row_sums(b, row, belief, seen, bonus, side, value_row, count_row):  # pragma: no cover
    """Sums of (belief + bonus) and of unimaged cells over every run of ``side`` columns."""
    width = seen.shape[2]
    acc = 0.0
    n = 0.0
    for c in range(width):
        if not seen[b, row, c]:
            acc += belief[b, row, c] + bonus
            n += 1.0
        if c >= side and not seen[b, row, c - side]:
            acc -= belief[b, row, c - side] + bonus
            n -= 1.0
        if c >= side - 1:
            value_row[c - side + 1] = acc
            count_row[c - side + 1] = n


@nb.njit(cache=True, nogil=True)
def plan_views(
    missions, pos, belief, seen, remaining, s, bonus, travel_exponent, flyable, map_index, slot,
    fields, targets, gains,
):  # pragma: no cover - jitted  # fmt: skip
    """The best reachable view of each listed mission (ties: the nearer row, then the first).

    Rows of views are scanned outwards from the drone and the scan stops once no view further
    out can beat the best found (a footprint holds at most (2s+1)^2 (max belief + bonus)), so a
    plan usually reads a few rows of the map, not all of it.

    Args:
        missions: (K,) missions to plan.
        pos: (B, 2) drone cells.
        belief: (B, H, W) float32 expected AoI value of every cell (only unimaged cells count).
        seen: (B, H, W) imaged cells.
        remaining: (B,) steps left in each mission's budget.
        s: camera half size.
        bonus: value added per unimaged cell (breaks ties towards new ground).
        travel_exponent: the travel cost's exponent (1: gain per step of travel).
        flyable: (M, H, W) the world's flyable cells (the views).
        map_index: (B,) map of each mission.
        slot, fields: travel fields of the listed missions (:meth:`World.travel_fields`): the
            shortest flyable path, the Manhattan distance on maps without zones (a path is never
            shorter than Manhattan, which the pruning relies on).
        targets: (B, 2) written: the chosen view (the drone's cell when nothing is left).
        gains: (B,) written: G of the chosen view (0 when nothing is left).
    """
    height = seen.shape[1]
    width = seen.shape[2]
    side = 2 * s + 1
    num_cols = width - side + 1
    values = np.zeros((height, num_cols), dtype=np.float64)  # row sums of (belief + bonus)
    counts = np.zeros((height, num_cols), dtype=np.float64)  # row counts of unimaged cells
    done = np.zeros(height, dtype=np.bool_)  # row sums computed in this plan
    for i in range(missions.shape[0]):
        b = missions[i]
        m = map_index[b]
        top = 0.0
        for r in range(height):
            done[r] = False
            for c in range(width):
                if not seen[b, r, c] and belief[b, r, c] > top:
                    top = belief[b, r, c]
        g_max = side * side * (top + bonus)
        pr = pos[b, 0]
        pc = pos[b, 1]
        budget = remaining[b]
        best = 0.0
        best_gain = 0.0
        br = pr
        bc = pc
        for dr in range(height):
            if dr > budget or (best > 0.0 and g_max / (dr + 1.0) ** travel_exponent <= best):
                break
            for sign in (-1, 1):
                if dr == 0 and sign == 1:
                    continue
                r = pr + sign * dr
                if r < 0 or r >= height:
                    continue
                summed = False  # the footprint rows' sums, on the first view of the row
                for c in range(width):
                    if not flyable[m, r, c]:
                        continue  # not a view (flyable cells keep their footprint on the map)
                    if not summed:
                        for rr in range(r - s, r + s + 1):
                            if not done[rr]:
                                _row_sums(b, rr, belief, seen, bonus, side, values[rr], counts[rr])
                                done[rr] = True
                        summed = True
                    d_col = abs(c - pc)
                    if best > 0.0 and g_max / (dr + d_col + 1.0) ** travel_exponent <= best:
                        continue
                    k = c - s
                    new = 0.0
                    gain = 0.0
                    for rr in range(r - s, r + s + 1):
                        new += counts[rr, k]
                        gain += values[rr, k]
                    if new < 0.5:
                        continue  # nothing unimaged in this footprint
                    d = travel_at(fields, slot[i], pr, pc, r, c)
                    if d == UNREACHABLE or d > budget:
                        continue
                    score = gain / (d + 1.0) ** travel_exponent
                    if score > best and gain > 1e-12:
                        best = score
                        best_gain = gain
                        br = r
                        bc = c
        targets[b, 0] = br
        targets[b, 1] = bc
        gains[b] = best_gain


@nb.njit(cache=True, nogil=True)
def _logit(p):  # pragma: no cover - jitted
    p = min(max(p, 1e-4), 1.0 - 1e-4)
    return np.log(p / (1.0 - p))


@nb.njit(cache=True, nogil=True)
def _belief_of(n, m, p, prior_count, z0, l0, weight, use_logits):  # pragma: no cover - jitted
    local = (m + prior_count * p) / (n + prior_count)
    if not use_logits:
        return local
    z = z0 + weight * (_logit(local) - l0)
    return 1.0 / (1.0 + np.exp(-z))


@nb.njit(cache=True, nogil=True)
def refresh_local(
    missions, seen, known, radius, prior_count, prior, logits, use_logits, mine, n_near, m_near,
    l0, belief,
):  # pragma: no cover - jitted  # fmt: skip
    """Recount the local statistics of the listed missions and restart their belief.

    ``n_near[b, u]`` / ``m_near[b, u]`` are the count and detector sum of the imaged cells within
    ``radius`` of u; ``l0`` the logit of the local mean with ``prior[b]``; ``belief`` the sigmoid
    of ``logits`` (the learned belief, where ``use_logits``) or the local mean itself. ``mine``
    becomes a copy of ``seen`` (what the statistics count).
    """
    height = seen.shape[1]
    width = seen.shape[2]
    n_tab = np.zeros((height + 1, width + 1), dtype=np.float64)
    m_tab = np.zeros((height + 1, width + 1), dtype=np.float64)
    for i in range(missions.shape[0]):
        b = missions[i]
        for r in range(height):
            acc_n = 0.0
            acc_m = 0.0
            for c in range(width):
                mine[b, r, c] = seen[b, r, c]
                if seen[b, r, c]:
                    acc_n += 1.0
                    acc_m += known[b, r, c]
                n_tab[r + 1, c + 1] = n_tab[r, c + 1] + acc_n
                m_tab[r + 1, c + 1] = m_tab[r, c + 1] + acc_m
        p = prior[b]
        for r in range(height):
            r0, r1 = max(r - radius, 0), min(r + radius + 1, height)
            for c in range(width):
                c0, c1 = max(c - radius, 0), min(c + radius + 1, width)
                n = n_tab[r1, c1] - n_tab[r0, c1] - n_tab[r1, c0] + n_tab[r0, c0]
                m = m_tab[r1, c1] - m_tab[r0, c1] - m_tab[r1, c0] + m_tab[r0, c0]
                n_near[b, r, c] = n
                m_near[b, r, c] = m
                local = (m + prior_count * p) / (n + prior_count)
                l0[b, r, c] = _logit(local)
                if use_logits:
                    belief[b, r, c] = 1.0 / (1.0 + np.exp(-logits[b, r, c]))
                else:
                    belief[b, r, c] = local


@nb.njit(cache=True, nogil=True)
def observe_new(
    missions, pos, s, seen, known, radius, prior_count, prior, logits, weight, use_logits, mine,
    n_near, m_near, l0, belief,
):  # pragma: no cover - jitted  # fmt: skip
    """Fold the cells imaged since the last call (all in the footprint) into the belief.

    Each new cell y adds 1 and its detector value to ``n_near`` / ``m_near`` of the cells within
    ``radius`` of it; the belief of the cells whose statistics changed becomes the local mean
    (``use_logits`` False) or ``sigmoid(logits + weight * (logit(local) - l0))``: the learned
    belief, with its odds moved by as much as the local mean's odds moved since it was computed.
    """
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        pr = pos[b, 0]
        pc = pos[b, 1]
        changed = False
        for y in range(max(pr - s, 0), min(pr + s + 1, height)):
            for x in range(max(pc - s, 0), min(pc + s + 1, width)):
                if seen[b, y, x] and not mine[b, y, x]:
                    mine[b, y, x] = True
                    changed = True
                    v = known[b, y, x]
                    for r in range(max(y - radius, 0), min(y + radius + 1, height)):
                        for c in range(max(x - radius, 0), min(x + radius + 1, width)):
                            n_near[b, r, c] += 1.0
                            m_near[b, r, c] += v
        if not changed:
            continue
        p = prior[b]
        reach = s + radius
        for r in range(max(pr - reach, 0), min(pr + reach + 1, height)):
            for c in range(max(pc - reach, 0), min(pc + reach + 1, width)):
                belief[b, r, c] = _belief_of(
                    n_near[b, r, c], m_near[b, r, c], p, prior_count, logits[b, r, c],
                    l0[b, r, c], weight, use_logits,
                )  # fmt: skip
