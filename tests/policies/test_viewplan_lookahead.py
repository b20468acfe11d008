"""The planner's two-view look-ahead: the kernel equals a brute-force NumPy reference."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from aoisearch.policies import make_policy, viewplan_kernels, viewplan_lookahead
from aoisearch.sim import flight
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.testing import check_policy, random_map


def _bfs(allowed: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    dist = np.full(allowed.shape, -1, dtype=np.int64)
    dist[start] = 0
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nr, nc = r + dr, c + dc
            inside = 0 <= nr < allowed.shape[0] and 0 <= nc < allowed.shape[1]
            if inside and allowed[nr, nc] and dist[nr, nc] < 0:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


def _reference(value, flyable, dist, budget, s, e, k, ratio, radius, discount, tour_views):
    """Brute force: the myopic scores of every reachable view, the top k within ratio of the
    best, each scored by its best tour of one or two views (footprints as sets of cells), and
    with ``tour_views`` = 3 the best pair followed by a third view."""
    H, W = value.shape

    def worth(cells: set) -> float:
        return float(sum(value[u] for u in cells))

    def foot(r: int, c: int) -> set:
        return {(y, x) for y in range(r - s, r + s + 1) for x in range(c - s, c + s + 1)}

    views = [
        (r, c)
        for r in range(s, H - s)
        for c in range(s, W - s)
        if flyable[r, c] and 0 <= dist[r, c] <= budget and worth(foot(r, c)) > 1e-12
    ]
    scores = {v: worth(foot(*v)) / (dist[v] + 1.0) ** e for v in views}
    top = max(scores.values())
    ranked = sorted((v for v in views if scores[v] >= ratio * top), key=lambda v: -scores[v])
    best, choice = -1.0, None
    for r, c in ranked[:k]:
        fx, d = foot(r, c), int(dist[r, c])
        tour = scores[(r, c)]
        pair: tuple = (-1.0, None, 0.0, 0)
        for y in range(max(r - radius, s), min(r + radius + 1, H - s)):
            for x in range(max(c - radius, s), min(c + radius + 1, W - s)):
                step = abs(y - r) + abs(x - c)
                if (y, x) == (r, c) or not flyable[y, x] or d + step > budget:
                    continue
                gy = worth(foot(y, x) - fx)
                if worth(foot(y, x)) <= 1e-12:
                    continue
                score = (worth(fx) + discount * gy) / (d + step + 1.0) ** e
                tour = max(tour, score)
                if score > pair[0]:
                    pair = (score, (y, x), gy, step)
        if tour_views == 3 and pair[1] is not None:  # the best pair, then one more view near y
            _, (y0, x0), gy, step0 = pair
            fy = foot(y0, x0)
            for v in range(max(y0 - radius, s), min(y0 + radius + 1, H - s)):
                for w in range(max(x0 - radius, s), min(x0 + radius + 1, W - s)):
                    step = step0 + abs(v - y0) + abs(w - x0)
                    if (v, w) in ((r, c), (y0, x0)) or not flyable[v, w] or d + step > budget:
                        continue
                    if worth(foot(v, w)) <= 1e-12:
                        continue
                    gz = worth(foot(v, w) - fx - fy)
                    tour = max(tour, (worth(fx) + discount * (gy + gz)) / (d + step + 1.0) ** e)
        if tour > best:
            best, choice = tour, (r, c)
    return best, choice


@pytest.mark.parametrize("views", [2, 3])
@pytest.mark.parametrize("seed", range(6))
def test_lookahead_is_the_best_short_tour_by_brute_force(seed, views) -> None:
    rng = np.random.default_rng(seed)
    H, W, s = 21, 25, 2
    belief = (rng.random((1, H, W)) ** 3).astype(np.float32)
    seen = rng.random((1, H, W)) < 0.5
    allowed = np.zeros((H, W), bool)
    allowed[s : H - s, s : W - s] = True
    pos = np.array([[rng.integers(s, H - s), rng.integers(s, W - s)]])
    remaining = np.array([int(rng.integers(5, 40))])
    if views == 3:  # the views near the drone imaged: far tours, where a third view pays
        r0, c0 = pos[0]
        seen[0, max(r0 - 7, 0) : r0 + 8, max(c0 - 7, 0) : c0 + 8] = True
        remaining += 30
    e, bonus = float(rng.choice([1.0, 1.5])), 1e-3
    k, ratio, radius, discount = int(rng.integers(1, 12)), 0.3, int(rng.integers(2, 8)), 0.7
    for zones in (False, True):
        flyable = allowed.copy()
        if zones:  # a wall with a gap, away from the drone
            flyable[9, 2:18] = False
            flyable[tuple(pos[0])] = True
        dist = _bfs(flyable, (int(pos[0, 0]), int(pos[0, 1])))
        if zones:
            slot = np.array([0])
            fields = flight.distance_fields(flyable[None], np.array([0]), pos)
            assert np.array_equal(np.where(fields[0] == UNREACHABLE, -1, fields[0]), dist)
        else:
            slot, fields = np.array([-1]), np.zeros((0, H, W), np.int32)
        values = np.zeros((1, H, W))
        row_max = np.zeros((1, H))
        viewplan_kernels.view_values(
            np.array([0]), belief, seen, s, bonus, flyable[None], np.array([0]), values, row_max
        )
        targets, gains = np.zeros((1, 2), np.int64), np.zeros(1)
        viewplan_kernels.plan_on_values(
            np.array([0]), pos, values, row_max, remaining, e, slot, fields,
            np.zeros((1, 0, 4), np.int64), 0, targets, gains,
        )  # fmt: skip
        viewplan_lookahead.plan_lookahead(
            np.array([0]), pos, values, row_max, belief, seen, s, bonus, remaining, e, slot,
            fields, k, ratio, radius, discount, np.zeros((1, 0, 4), np.int64), 0, views, targets,
            gains,
        )  # fmt: skip
        value = np.where(seen[0], 0.0, belief[0].astype(np.float64) + bonus)
        best, choice = _reference(
            value, flyable, dist, int(remaining[0]), s, e, k, ratio, radius, discount, views
        )
        r, c = targets[0]
        assert gains[0] == values[0, r, c] > 0
        got = viewplan_lookahead.tour_worth(
            0, r, c, int(dist[r, c]), int(remaining[0]), values, belief, seen, s, bonus, e,
            radius, discount, np.zeros((1, 0, 4), np.int64), 0, 0, views,
        )  # fmt: skip
        assert got == pytest.approx(best, rel=1e-9), ((r, c), choice)


def test_viewplan_with_lookahead_obeys_the_world_and_never_reads_the_truth() -> None:
    policy = make_policy("viewplan-local", lookahead_candidates=32, lookahead_radius=3)
    maps = [random_map(40, 40, seed=i) for i in range(2)]
    check = check_policy(policy, maps, num_missions=4, steps=200, max_stall_steps=60)
    assert check.steps == 200 and (check.imaged_area > 0.3).all()
