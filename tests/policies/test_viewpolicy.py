"""The policy over viewpoints: truth-blind, world rules, candidates = a NumPy/BFS reference."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.policies import make_policy, viewplan_kernels, viewpolicy_kernels
from aoisearch.policies.viewplan import ViewPlanConfig, ViewPlanPolicy
from aoisearch.policies.viewpolicy import (
    NUM_FEATURES,
    PLANNER,
    ScorerConfig,
    ViewPolicy,
    ViewPolicyConfig,
    load_scorer,
    put_first,
    scores,
)
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.testing import check_policy, random_map


def _params(seed: int = 0, hidden: int = 8) -> dict[str, np.ndarray]:
    import torch

    from aoisearch.training.viewpolicy_net import ViewScorer

    torch.manual_seed(seed)
    net = ViewScorer(ScorerConfig(hidden=hidden))
    with torch.no_grad():
        net.w3.normal_()  # a scorer that disagrees with the planner often
    return {k: v.detach().numpy().copy() for k, v in net.state_dict().items()}


def _maps(n: int = 2, size: int = 40) -> list:
    return [random_map(size, size, seed=i) for i in range(n)]


@pytest.mark.parametrize("which", ["random", "shipped"])
def test_viewpolicy_obeys_the_world_and_never_reads_the_truth(which) -> None:
    if which == "shipped":
        policy = make_policy("viewpolicy", belief_every=11)
    else:
        config = ViewPolicyConfig(plan=ViewPlanConfig(belief="local"), num_score=5, num_far=3)
        policy = ViewPolicy(config, params=_params())
    check = check_policy(policy, _maps(), num_missions=4, steps=200, max_stall_steps=60)
    assert check.steps == 200 and (check.imaged_area > 0.3).all()


def _bfs(allowed: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    dist = np.full(allowed.shape, UNREACHABLE, dtype=np.int64)
    dist[start] = 0
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nr, nc = r + dr, c + dc
            inside = 0 <= nr < allowed.shape[0] and 0 <= nc < allowed.shape[1]
            if inside and allowed[nr, nc] and dist[nr, nc] == UNREACHABLE:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


def _reference(belief, seen, allowed, pos, remaining, s, bonus, e, e_far, num_score, num_far):
    """Brute force: every view's worth with BFS travel, the tiles' best views, greedy picks."""
    H, W = seen.shape
    side = 2 * s + 1
    dist = _bfs(allowed, pos)
    n_t = ((H + side - 1) // side, (W + side - 1) // side)
    tiles = {g: {} for g in (0, 1)}
    for r, c in zip(*np.nonzero(allowed), strict=True):
        fp = (slice(r - s, r + s + 1), slice(c - s, c + s + 1))
        new = (~seen[fp]).sum()
        gain = ((belief[fp] + bonus) * ~seen[fp]).sum()
        d = dist[r, c]
        if new == 0 or gain <= 1e-12 or d == UNREACHABLE or d > remaining:
            continue
        for g, ex in ((0, e), (1, e_far)):
            v = gain / (d + 1.0) ** ex
            t = (r // side, c // side)
            if v > tiles[g].get(t, (0.0,))[0]:
                tiles[g][t] = (v, r, c)
    picks, kinds = [], []
    suppressed = np.zeros(n_t, bool)
    for g, num in ((0, num_score), (1, num_far)):
        for _ in range(num):
            free = [(v, t) for t, (v, _, _) in tiles[g].items() if not suppressed[t]]
            if not free:
                break
            best = max(v for v, _ in free)
            t = min(t for v, t in free if v == best)  # the kernel's first in tile order
            picks.append(tiles[g][t][1:])
            kinds.append(g)
            suppressed[max(t[0] - 1, 0) : t[0] + 2, max(t[1] - 1, 0) : t[1] + 2] = True
    return picks, kinds, dist


@pytest.mark.parametrize("seed", range(6))
def test_candidates_equal_a_brute_force_reference_with_bfs_travel(seed) -> None:
    """The kernel's candidates are the NumPy reference's (BFS travel around a no-fly wall, or
    Manhattan without zones), and the first is the view planner's own best view."""
    rng = np.random.default_rng(seed)
    H, W, s = 27, 31, 2
    belief = (rng.random((H, W)).astype(np.float32) ** 3).round(3)
    seen = rng.random((H, W)) < 0.5
    pos = (int(rng.integers(s, H - s)), int(rng.integers(s, W - s)))
    remaining = int(rng.integers(5, 60))
    e, e_far, bonus = float(rng.choice([1.0, 1.5])), 0.5, 1e-3
    for zones in (False, True):
        allowed = np.zeros((H, W), bool)
        allowed[s : H - s, s : W - s] = True
        if zones:
            wall = int(rng.integers(s + 2, W - s - 2))
            allowed[s : H - s - 3, wall] = False
            allowed[pos] = True
        picks, kinds, dist = _reference(
            belief, seen, allowed, pos, remaining, s, bonus, e, e_far, 5, 3
        )
        flyable = allowed[None].copy()
        fields = dist[None].astype(np.int32) if zones else np.zeros((0, H, W), np.int32)
        slot = np.array([0 if zones else -1])
        C = 8
        cand = np.zeros((1, C, 2), np.int64)
        kind = np.zeros((1, C), np.int64)
        count = np.zeros(1, np.int64)
        values, row_max = np.zeros((1, H, W)), np.zeros((1, H))
        viewplan_kernels.view_values(
            np.array([0]), belief[None], seen[None], s, bonus, flyable, np.array([0]), values,
            row_max,
        )  # fmt: skip
        viewpolicy_kernels.candidate_views(
            np.array([0]), np.array([pos]), values, row_max, np.array([remaining]), s, e, e_far,
            np.array([0]), slot, fields, 5, 3, cand, kind, count,
        )  # fmt: skip
        assert count[0] == len(picks)
        assert [tuple(x) for x in cand[0, : count[0]]] == [tuple(map(int, p)) for p in picks]
        assert list(kind[0, : count[0]]) == kinds and (kind[0, count[0] :] == -1).all()


def test_window_stats_equal_numpy_slices() -> None:
    rng = np.random.default_rng(3)
    B, H, W, C = 2, 20, 24, 4
    value = rng.random((3, H, W)).astype(np.float32)
    seen = rng.random((B, H, W)) < 0.4
    known = rng.random((B, H, W)).astype(np.float32) * seen
    cand = rng.integers(0, 20, size=(B, C, 2))
    count = np.array([C, 2])
    index = np.array([2, 0])
    out = np.zeros((B, C, 4))
    viewpolicy_kernels.window_stats(
        np.arange(B), cand, count, value, index, seen, known, 3, 0.1, out
    )
    for b in range(B):
        for k in range(C):
            if k >= count[b]:
                assert (out[b, k] == 0).all()
                continue
            r, c = cand[b, k]
            win = (slice(max(r - 3, 0), r + 4), slice(max(c - 3, 0), c + 4))
            un = ~seen[b][win]
            expect = [
                ((value[index[b]][win] + 0.1) * un).sum(), un.sum(),
                (known[b][win] * ~un).sum(), (~un).sum(),
            ]  # fmt: skip
            np.testing.assert_allclose(out[b, k], expect, rtol=1e-5)


def test_numpy_scores_equal_the_torch_scorer() -> None:
    import torch

    from aoisearch.training.viewpolicy_net import ViewScorer

    torch.manual_seed(1)
    net = ViewScorer(ScorerConfig(hidden=6))
    x = torch.randn(5, 7, NUM_FEATURES)
    valid = torch.rand(5, 7) < 0.7
    valid[:, 0] = True
    with torch.no_grad():
        net.w3.normal_()
        expect = net(x, valid).numpy()
    params = {k: v.detach().numpy() for k, v in net.state_dict().items()}
    got = scores(params, x.numpy(), valid.numpy())
    assert np.array_equal(np.isinf(got), ~valid.numpy())
    np.testing.assert_allclose(got[valid.numpy()], expect[valid.numpy()], rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize(("belief", "net", "margin"), [
    ("local", "zero", 1e-3), ("cnn", "zero", 1e-3), ("local", "random", 1e6),
])  # fmt: skip
def test_with_its_margin_the_scorer_flies_the_planner_step_for_step(belief, net, margin) -> None:
    """The warm start: with the network's output constant (or any network and a margin beyond
    its scores), the planner's candidate (the view planner's own choice, look-ahead included)
    wins, so the flights are the view planner's exactly; the recorder sees the planner's choice
    as candidate 0 every time."""
    params = _params()
    if net == "zero":
        params["w3"][:] = 0.0
        params["skip"][...] = 0.0
    picked = []

    def recorder(world, cand, score):
        assert cand.features[:, 0, PLANNER].all() and not cand.features[:, 1:, PLANNER].any()
        picked.append(np.argmax(score, axis=1))
        return None

    flown = []
    for policy in (
        ViewPolicy(ViewPolicyConfig(plan=ViewPlanConfig(belief=belief), margin=margin),
                   params=params, recorder=recorder),
        ViewPlanPolicy(ViewPlanConfig(belief=belief)),
    ):  # fmt: skip
        world = World(_maps(), 3, WorldConfig(budget_steps=150))
        world.reset(np.arange(3))
        policy.reset(world)
        path = []
        while not world.done.all():
            world.step(policy.act(world))
            path.append(world.pos.copy())
        flown.append(np.stack(path))
    np.testing.assert_array_equal(flown[0], flown[1])
    assert len(picked) > 10 and all((p == 0).all() for p in picked)


def test_put_first_moves_or_inserts_the_planners_choice() -> None:
    rng = np.random.default_rng(4)
    B, C = 5, 6
    for _ in range(20):
        cells = rng.integers(0, 4, (B, C, 2))
        count = rng.integers(0, C + 1, B)
        kind = np.where(np.arange(C)[None] < count[:, None], rng.integers(0, 2, (B, C)), -1)
        cells[kind < 0] = -1
        planner = rng.integers(0, 4, (B, 2))
        has = rng.random(B) < 0.8
        missions = np.array([0, 2, 3, 4])
        expect_c, expect_k, expect_n = cells.copy(), kind.copy(), count.copy()
        for b in missions[has[missions]]:
            items = [(tuple(cells[b, k]), kind[b, k]) for k in range(count[b])]
            hit = [k for k, (c, _) in enumerate(items) if c == tuple(planner[b])]
            first = items.pop(hit[0]) if hit else (tuple(planner[b]), 0)
            items = [first, *items][:C]
            rest = [((-1, -1), -1)] * (C - len(items))
            expect_c[b] = [c for c, _ in items + rest]
            expect_k[b] = [k for _, k in items + rest]
            expect_n[b] = len(items)
        flag = np.zeros((B, C), bool)
        put_first(missions, cells, kind, count, flag, planner, has)
        np.testing.assert_array_equal(cells, expect_c)
        np.testing.assert_array_equal(kind, expect_k)
        np.testing.assert_array_equal(count, expect_n)
        assert (flag[:, 0] == np.isin(np.arange(B), missions[has[missions]])).all()
        assert not flag[:, 1:].any()


def test_bad_options_and_weights_are_refused(tmp_path) -> None:
    with pytest.raises(ConfigError, match="num_score"):
        make_policy("viewpolicy", num_score=0)
    with pytest.raises(ConfigError, match="travel_exponentt"):
        make_policy("viewpolicy", travel_exponentt=1.0)
    with pytest.raises(CheckpointError, match="cannot load the viewpoint scorer"):
        load_scorer(tmp_path / "missing")
    (tmp_path / "x.json").write_text('{"format": "other"}')
    from safetensors.numpy import save_file

    save_file({"w1": np.zeros(1, np.float32)}, str(tmp_path / "x.safetensors"))
    with pytest.raises(CheckpointError, match="not a viewpoint scorer"):
        load_scorer(tmp_path / "x")


def test_a_fleet_is_refused_with_the_methods_that_fly_fleets() -> None:
    from aoisearch.sim.fleet import FleetWorld

    world = FleetWorld(_maps(), 2, WorldConfig(budget_steps=50), drones=2)
    world.reset([1, 2])
    policy = ViewPolicy(ViewPolicyConfig(plan=ViewPlanConfig(belief="local")), params=_params())
    with pytest.raises(ConfigError, match=r"one drone per mission.*2 drones.*viewplan, "):
        policy.reset(world)
    single = FleetWorld(_maps(), 2, WorldConfig(budget_steps=50), drones=1)
    single.reset([1, 2])
    policy.reset(single)  # one drone per mission: flies


def test_the_methods_the_refusal_names_fly_a_fleet() -> None:
    from aoisearch.policies import policy_names
    from aoisearch.policies.viewpolicy import FLEET_METHODS
    from aoisearch.sim.fleet import FleetWorld

    assert set(FLEET_METHODS) <= set(policy_names())
    for method in ("viewplan-local", "greedy", "frontier", "lawnmower"):  # the quick ones
        world = FleetWorld(_maps(1), 1, WorldConfig(budget_steps=30), drones=2)
        world.reset([3])
        policy = make_policy(method)
        policy.reset(world)
        while not world.done.all():
            world.step(policy.act(world))
