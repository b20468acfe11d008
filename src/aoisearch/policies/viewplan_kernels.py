"""Compiled kernels of the view planner: footprint sums of the belief, the best view per mission.

A view x (an allowed drone cell) is worth the expected AoI mass of the unimaged cells of its
footprint under the belief b, plus a small bonus per unimaged cell,

    G(x) = sum over unimaged u in F(x) of (b(u) + bonus),

and the planner flies to the view maximising G(x) / (d(x) + 1) ** travel_exponent among the views
it can reach before the battery is spent (d(x) <= remaining steps), with d(x) the travel from the
drone: the length of the shortest flyable path (:func:`aoisearch.sim.paths.travel_at`). The
policy keeps every view's G (:func:`view_values`) and recounts only the views around the drone
after each step (:func:`update_view_values`); a plan scans rows of views outwards from the drone,
pruned by upper bounds of a view's worth (:func:`plan_on_values`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.policies.claims import is_claimed, nearer_to_another
from aoisearch.sim.constants import ACTION_DELTAS
from aoisearch.sim.paths import UNREACHABLE, travel_at


@nb.njit(cache=True, nogil=True)
def _cost(x, exponent):  # pragma: no cover - jitted
    return x if exponent == 1.0 else x**exponent


@nb.njit(cache=True, nogil=True)
def _view_box(
    b, r0, r1, c0, c1, belief, seen, s, bonus, flyable_m, values, row_max, scratch
):  # pragma: no cover - jitted
    """Recompute ``values[b, r, c]`` of the views r in [r0, r1), c in [c0, c1) and the row maxima
    of those rows (each value summed in one fixed order, so a box equals a full recount)."""
    height = seen.shape[1]
    width = seen.shape[2]
    r0 = max(r0, s)
    r1 = min(r1, height - s)
    c0 = max(c0, s)
    c1 = min(c1, width - s)
    if r0 >= r1 or c0 >= c1:
        return
    for rr in range(r0 - s, r1 + s):
        for c in range(c0, c1):
            acc = 0.0
            for cc in range(c - s, c + s + 1):
                if not seen[b, rr, cc]:
                    acc += belief[b, rr, cc] + bonus
            scratch[rr, c] = acc
    for r in range(r0, r1):
        for c in range(c0, c1):
            g = 0.0
            if flyable_m[r, c]:
                for rr in range(r - s, r + s + 1):
                    g += scratch[rr, c]
            values[b, r, c] = g
        top = 0.0
        for c in range(width):
            if values[b, r, c] > top:
                top = values[b, r, c]
        row_max[b, r] = top


@nb.njit(cache=True, nogil=True)
def view_values(
    missions, belief, seen, s, bonus, flyable, map_index, values, row_max
):  # pragma: no cover - jitted
    """Every view's worth G(x) of the listed missions, and each row's largest.

    Args:
        missions: (K,) missions to count.
        belief: (B, H, W) float32 expected AoI value of every cell (only unimaged cells count).
        seen: (B, H, W) imaged cells.
        s: camera half size.
        bonus: value added per unimaged cell (> 0, so G > 0 exactly where a cell is unimaged).
        flyable: (M, H, W) the world's flyable cells (the views; others are worth 0).
        map_index: (B,) map of each mission.
        values: (B, H, W) float64 written: G of every view (0: not a view, or nothing new).
        row_max: (B, H) float64 written: the largest G of each row.
    """
    height = seen.shape[1]
    width = seen.shape[2]
    scratch = np.zeros((height, width), dtype=np.float64)
    for i in range(missions.shape[0]):
        b = missions[i]
        values[b] = 0.0
        row_max[b] = 0.0
        _view_box(
            b, 0, height, 0, width, belief, seen, s, bonus, flyable[map_index[b]], values,
            row_max, scratch,
        )  # fmt: skip


@nb.njit(cache=True, nogil=True)
def update_view_values(
    missions, pos, reach, belief, seen, s, bonus, flyable, map_index, values, row_max
):  # pragma: no cover - jitted
    """Recount the views within ``reach`` (Chebyshev) of each listed drone: where the belief or
    the imaged cells changed since :func:`view_values` (equal to a full recount: a test)."""
    height = seen.shape[1]
    width = seen.shape[2]
    scratch = np.zeros((height, width), dtype=np.float64)
    for i in range(missions.shape[0]):
        b = missions[i]
        pr = pos[b, 0]
        pc = pos[b, 1]
        _view_box(
            b, pr - reach, pr + reach + 1, pc - reach, pc + reach + 1, belief, seen, s, bonus,
            flyable[map_index[b]], values, row_max, scratch,
        )  # fmt: skip


@nb.njit(cache=True, nogil=True)
def plan_on_values(
    missions, pos, values, row_max, remaining, travel_exponent, slot, fields, claims, reach,
    targets, gains,
):  # pragma: no cover - jitted  # fmt: skip
    """The best reachable view of each listed mission from its view values (:func:`view_values`).

    The view maximising G(x) / (d(x) + 1) ** travel_exponent with d(x) <= remaining (ties: the
    nearer row, the row above, then the first column). Rows are scanned outwards from the drone;
    the scan stops once the largest G of the map cannot beat the best found that far out, a row
    is skipped when its largest G cannot, and a view when its G over its Manhattan distance
    cannot (a flyable path is never shorter than Manhattan), so a plan reads a few rows.

    Args:
        missions: (K,) missions to plan.
        pos: (B, 2) drone cells.
        values, row_max: the view values and row maxima (:func:`view_values`).
        remaining: (B,) steps left in each mission's budget.
        travel_exponent: the travel cost's exponent (1: gain per step of travel).
        slot, fields: travel fields of the listed missions (:meth:`World.travel_fields`).
        claims: (K, C, 4) the views other drones of each listed drone's mission fly to (views
            within ``reach`` of one are skipped) and their cells (views nearer to another drone
            are taken only when none is nearer to this one): :mod:`aoisearch.policies.claims`;
            C = 0 without a fleet.
        reach: Chebyshev distance of a skipped view to a claim.
        targets: (B, 2) written: the chosen view (the drone's cell when nothing is left).
        gains: (B,) written: G of the chosen view (0 when nothing is left).
    """
    height = values.shape[1]
    width = values.shape[2]
    e = travel_exponent
    for i in range(missions.shape[0]):
        b = missions[i]
        g_max = 0.0
        for r in range(height):
            if row_max[b, r] > g_max:
                g_max = row_max[b, r]
        pr = pos[b, 0]
        pc = pos[b, 1]
        budget = remaining[b]
        best = 0.0
        best_gain = 0.0
        br = pr
        bc = pc
        fleet = claims.shape[1] > 0
        other = 0.0  # a fleet drone's best view outside its share (taken if the share is empty)
        other_gain = 0.0
        orr = pr
        oc = pc
        for dr in range(height):
            if dr > budget or g_max <= 1e-12 or (best > 0.0 and g_max / _cost(dr + 1.0, e) <= best):
                break
            for sign in (-1, 1):
                if dr == 0 and sign == 1:
                    continue
                r = pr + sign * dr
                if r < 0 or r >= height:
                    continue
                top = row_max[b, r]
                if top <= 1e-12 or (best > 0.0 and top / _cost(dr + 1.0, e) <= best):
                    continue
                lo = 0
                hi = width
                if best > 0.0:  # |c - pc| beyond span cannot beat best
                    span = int((top / best) ** (1.0 / e) - 1.0 - dr) + 1
                    lo = max(pc - span, 0)
                    hi = min(pc + span + 1, width)
                for c in range(lo, hi):
                    g = values[b, r, c]
                    if g <= 1e-12:
                        continue
                    near = dr + abs(c - pc)
                    if near > budget or (best > 0.0 and g / _cost(near + 1.0, e) <= best):
                        continue
                    if fleet and is_claimed(claims, i, r, c, reach):
                        continue  # another drone of the mission flies there
                    d = travel_at(fields, slot[i], pr, pc, r, c)
                    if d == UNREACHABLE or d > budget:
                        continue
                    score = g / _cost(d + 1.0, e)
                    if fleet and nearer_to_another(claims, i, r, c, pr, pc):
                        if score > other:
                            other = score
                            other_gain = g
                            orr = r
                            oc = c
                    elif score > best:
                        best = score
                        best_gain = g
                        br = r
                        bc = c
        if best_gain == 0.0:
            best_gain = other_gain
            br = orr
            bc = oc
        targets[b, 0] = br
        targets[b, 1] = bc
        gains[b] = best_gain


def plan_views(
    missions, pos, belief, seen, remaining, s, bonus, travel_exponent, flyable, map_index, slot,
    fields, targets, gains,
):  # fmt: skip
    """The best reachable view of each listed mission, counted from scratch.

    :func:`view_values` + :func:`plan_on_values` (the policy keeps the values between plans and
    recounts only around the drone: :func:`update_view_values`).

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
            shortest flyable path, the Manhattan distance on maps without zones.
        targets: (B, 2) written: the chosen view (the drone's cell when nothing is left).
        gains: (B,) written: G of the chosen view (0 when nothing is left).
    """
    values = np.zeros(belief.shape, dtype=np.float64)
    row_max = np.zeros(belief.shape[:2], dtype=np.float64)
    view_values(missions, belief, seen, s, bonus, flyable, map_index, values, row_max)
    no_claims = np.zeros((missions.shape[0], 0, 4), dtype=np.int64)
    plan_on_values(
        missions, pos, values, row_max, remaining, travel_exponent, slot, fields, no_claims, 0,
        targets, gains,
    )  # fmt: skip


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


@nb.njit(cache=True, nogil=True)
def detection_floor(
    missions, pos, reach, n_near, m_near, prior_count, weight, belief
):  # pragma: no cover - jitted
    """Raise the belief to at least ``weight`` times the detections' share near each cell,
    ``m_near / (n_near + prior_count)`` (the local mean without its prior: only what was
    detected pulls a cell up), within ``reach`` (Chebyshev) of each listed drone, or over the
    whole map where ``reach < 0``; so the cells next to a detected cluster keep the worth that
    the imaged detections give them however low the learned belief puts them."""
    height = belief.shape[1]
    width = belief.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        r0, r1, c0, c1 = 0, height, 0, width
        if reach >= 0:
            r0 = max(pos[b, 0] - reach, 0)
            r1 = min(pos[b, 0] + reach + 1, height)
            c0 = max(pos[b, 1] - reach, 0)
            c1 = min(pos[b, 1] + reach + 1, width)
        for r in range(r0, r1):
            for c in range(c0, c1):
                floor = weight * m_near[b, r, c] / (n_near[b, r, c] + prior_count)
                if belief[b, r, c] < floor:
                    belief[b, r, c] = floor


@nb.njit(cache=True, nogil=True)
def gainful_steps(missions, pos, first, second, values):  # pragma: no cover - jitted
    """Between two steps along shortest paths to the same view (``first`` and ``second``, (B,)
    actions), each listed mission takes the one whose move newly covers more unimaged belief
    mass; ties, and missions whose steps agree, keep ``first``. Written into ``first`` in place;
    both steps shorten the travel alike, so the view is reached as soon, and the cells flown over
    on the way are the more promising ones.

    The drone's own footprint is imaged, so what a move newly covers is the unimaged worth of the
    footprint it moves to: the view value G of the cell it steps onto (:func:`view_values`, kept
    up to date around the drone)."""
    for i in range(missions.shape[0]):
        b = missions[i]
        a1 = first[b]
        a2 = second[b]
        if a1 == a2:
            continue
        g1 = values[b, pos[b, 0] + ACTION_DELTAS[a1, 0], pos[b, 1] + ACTION_DELTAS[a1, 1]]
        g2 = values[b, pos[b, 0] + ACTION_DELTAS[a2, 0], pos[b, 1] + ACTION_DELTAS[a2, 1]]
        if g2 > g1:
            first[b] = a2


def belief_stale(
    live: np.ndarray, age: np.ndarray, new: np.ndarray, every: int, new_cells: int
) -> np.ndarray:
    """Which missions' beliefs are due: live, and ``every`` steps old or ``new_cells`` new
    imaged cells since their last refresh.

    Each mission is judged alone, so a mission flies the same whatever else is in its batch
    (until round 2 session 3 every mission was refreshed half way whenever one was due).
    """
    return live & ((age >= every) | (new >= new_cells))


def knowledge_changed(
    missions: np.ndarray,
    known: np.ndarray,
    known_then: np.ndarray,
    imaged: np.ndarray,
    imaged_then: np.ndarray,
) -> np.ndarray:
    """Which listed missions' knowledge (imaged count, allocentric map M) differs from what it was
    at their last belief refresh: (len(missions),) bool.

    A refresh of a mission whose knowledge did not change gives back the belief and view values
    it has, bit for bit (the network and the local counts read only ``seen`` and ``known``), so
    the planner skips it. ``known`` is compared too, not only the count, because M holds the
    latest detector value and a field detector may change it on a cell already imaged.
    """
    if missions.size == 0:
        return np.zeros(0, dtype=np.bool_)
    moved = imaged[missions] != imaged_then[missions]
    same = np.flatnonzero(~moved)
    if same.size:
        rows = missions[same]
        diff = known[rows] != known_then[rows]
        moved[same] = diff.reshape(rows.size, -1).any(axis=1)
    return moved
