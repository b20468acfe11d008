r"""Robustness-driven exploration (RDE; Liu et al., ICAART 2021), vectorised over missions.

The paper gives no formulas; this is the exact method implemented (also in ``docs/rde.md``).
Notation: drone cell :math:`p`, camera half size :math:`s`, footprint :math:`F(v)` the
:math:`(2s+1)^2` cells centred on a view :math:`v`, allowed area :math:`A` (cells whose footprint
is on the map, less no-fly cells), travel :math:`d(v)` the shortest flyable path from :math:`p`
(:meth:`aoisearch.sim.World.travel`: the Manhattan distance where there are no zones).

**Belief** (from what the drone has seen only): an imaged cell's AoI probability is its latest
detector value :math:`M(x)`; an unimaged cell's is the mean of the imaged values within
``smoothing_radius`` of it shrunk towards the prior :math:`p_0` with ``prior_count``
pseudo-cells (AoI comes in patches), :math:`b(x) = (\sum_{y \in N(x), seen} M(y) + k p_0) /
(n(x) + k)`; :math:`p_0` = ``prior``, or by default the mean of :math:`M` over the imaged cells,
at least ``min_prior``. Only unimaged cells can reveal AoI, so the footprint probability is

.. math:: P(v) = \frac{1}{(2s+1)^2} \sum_{x \in F(v),\ x\ \mathrm{unimaged}} b(x),

the expected fraction of the view that is newly imaged AoI (box sums from a summed-area table).

**Specification** (P-MTL): :math:`\varphi = \Diamond_{[0,\tau]}\,(P \ge \theta)`, "within
:math:`\tau` = ``horizon`` steps the drone images a view whose probability of new AoI is at least
:math:`\theta` = ``threshold``". A candidate plan flies straight to :math:`v` and images
:math:`F(v)` at time :math:`d(v) \le \tau`; its **robustness** is

.. math:: \rho(v) = \gamma^{d(v)} P(v) - \theta, \qquad \gamma = \texttt{discount},

positive iff the travel-discounted probability exceeds :math:`\theta` (the spec holds with
margin :math:`\rho`), in :math:`[-\theta, 1 - \theta]`, decreasing with the travel time.

**Sampler**: Metropolis–Hastings on :math:`C = \{v \in A : d(v) \le \tau\}` with target density
:math:`\pi(v) \propto \exp(\rho(v)/T)`, :math:`T` = ``temperature``; ``num_chains`` chains start
at uniform cells of the :math:`\tau`-diamond around :math:`p` (clipped into :math:`A`) and run
``num_iterations`` steps. A proposal is, with probability ``jump_probability``, a uniform cell of
the diamond, otherwise :math:`v + \delta` with :math:`\delta` uniform in
:math:`[-w, w]^2 \setminus \{0\}`, :math:`w` = ``proposal_radius``; both are symmetric, so a
proposal in :math:`C` is accepted with probability :math:`\min(1, \exp((\rho(v') - \rho(v))/T))`
and one outside :math:`C` is rejected. The drone flies (rows first) to the visited state of
highest robustness and plans again when that view holds no unimaged cell any more (on arrival at
the latest). If no visited state holds an unimaged cell, it flies to the nearest view that does
(BFS, as frontier exploration), so it never stalls; with the whole map imaged it hovers.

Random draws are a counter-based hash of (mission seed, plan number, iteration, chain), so a
mission flies the same path alone or in any batch. It reads ``world.seen``, ``world.known`` and
``world.pos`` only.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aoisearch.config import check_int, check_range
from aoisearch.policies import kernels
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.claims import claim_reach, claimed_cells, claims_of, drone_order
from aoisearch.policies.imaged_mean import ImagedMean
from aoisearch.policies.moves import mission_random_ints
from aoisearch.sim import World, flight
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.types import BoolArray, Float64Array, IntArray

_STREAM = 0x5DE
_UNIT = 1 << 30
_DRAWS = 4  # per chain and iteration: jump coin, local offset, jump offset, acceptance


@dataclass(frozen=True, kw_only=True)
class RdeConfig:
    """Parameters of RDE (see the module docstring for where each enters)."""

    horizon: int = 30
    """tau: deadline of the specification, in steps; candidates lie within this travel."""
    threshold: float = 0.05
    """theta: the probability of new AoI in the footprint the specification asks for."""
    discount: float = 0.97
    """gamma: per-step discount of the footprint probability by the travel time."""
    temperature: float = 0.01
    """T: the sampler's target density is exp(robustness / T)."""
    num_chains: int = 16
    """Metropolis-Hastings chains per mission and plan."""
    num_iterations: int = 20
    """Steps of every chain."""
    proposal_radius: int = 5
    """w: a local proposal moves by up to w cells along each axis."""
    jump_probability: float = 0.2
    """Probability that a proposal is a uniform cell of the horizon instead of a local move."""
    prior: float | None = None
    """p_0, the belief of an unimaged cell with nothing imaged near it; None: the mean detector
    value imaged so far (at least ``min_prior``)."""
    min_prior: float = 0.02
    """Floor of the default prior (keeps unimaged ground worth imaging before any AoI is seen)."""
    smoothing_radius: int = 4
    """Half side of the neighbourhood whose imaged values inform an unimaged cell's belief."""
    prior_count: float = 4.0
    """k: weight of the prior against the imaged neighbours, in cells."""
    seed: int = 0
    """Mixed with each mission's seed; changes the samples, not the start cells."""

    def __post_init__(self) -> None:
        owner = "RdeConfig"
        check_int(owner, "horizon", self.horizon, 1, 100_000)
        check_range(owner, "threshold", self.threshold, 0.0, 1.0)
        check_range(owner, "discount", self.discount, 0.0, 1.0, low_open=True)
        check_range(owner, "temperature", self.temperature, 0.0, None, low_open=True)
        check_int(owner, "num_chains", self.num_chains, 1, 10_000)
        check_int(owner, "num_iterations", self.num_iterations, 0, 100_000)
        check_int(owner, "proposal_radius", self.proposal_radius, 1, 100_000)
        check_range(owner, "jump_probability", self.jump_probability, 0.0, 1.0)
        if self.prior is not None:
            check_range(owner, "prior", self.prior, 0.0, 1.0, low_open=True)
        check_range(owner, "min_prior", self.min_prior, 0.0, 1.0, low_open=True)
        check_int(owner, "smoothing_radius", self.smoothing_radius, 0, 1000)
        check_range(owner, "prior_count", self.prior_count, 0.0, None, low_open=True)
        check_int(owner, "seed", self.seed, 0)


def robustness(
    probability: Float64Array, travel: IntArray | Float64Array, threshold: float, discount: float
) -> Float64Array:
    """rho = discount**travel * probability - threshold (elementwise; see the module docstring)."""
    return np.power(discount, travel) * probability - threshold


def summed_area(values: np.ndarray) -> Float64Array:
    """(M, H+1, W+1) summed-area tables of (M, H, W) grids, with a zero first row and column."""
    m, h, w = values.shape
    table = np.zeros((m, h + 1, w + 1), dtype=np.float64)
    np.cumsum(np.cumsum(values, axis=1, dtype=np.float64), axis=2, out=table[:, 1:, 1:])
    return table


def new_aoi_belief(
    seen: np.ndarray, known: np.ndarray, prior: Float64Array, radius: int, prior_count: float
) -> Float64Array:
    """(M, H, W) belief b(x) of every unimaged cell, 0 on imaged cells (the module docstring).

    Args:
        seen: (M, H, W) imaged cells.
        known: (M, H, W) latest detector values (the allocentric map M; ignored where unseen).
        prior: (M,) p_0 of each mission.
        radius: half side of the neighbourhood N(x).
        prior_count: k, the prior's weight in cells.
    """
    _, h, w = seen.shape
    count = summed_area(seen)
    mass = summed_area(np.where(seen, known, 0.0))
    r0 = np.clip(np.arange(h) - radius, 0, h)[:, None]
    r1 = np.clip(np.arange(h) + radius + 1, 0, h)[:, None]
    c0 = np.clip(np.arange(w) - radius, 0, w)[None, :]
    c1 = np.clip(np.arange(w) + radius + 1, 0, w)[None, :]

    def box(t: Float64Array) -> Float64Array:
        return t[:, r1, c1] - t[:, r0, c1] - t[:, r1, c0] + t[:, r0, c0]

    k_p0 = (prior_count * prior)[:, None, None]
    belief = (box(mass) + k_p0) / (box(count) + prior_count)
    return np.where(seen, 0.0, belief)


def footprint_probability(table: Float64Array, cells: IntArray, s: int) -> Float64Array:
    """(M, ...) mean over each view's footprint of the grid behind ``table`` (M, H+1, W+1).

    Args:
        table: summed-area tables, one per mission.
        cells: (M, ..., 2) view cells (row, col), each inside the allowed area.
        s: camera half size.
    """
    m = np.arange(table.shape[0]).reshape((-1,) + (1,) * (cells.ndim - 2))
    r0, c0 = cells[..., 0] - s, cells[..., 1] - s
    r1, c1 = r0 + 2 * s + 1, c0 + 2 * s + 1
    box = table[m, r1, c1] - table[m, r0, c1] - table[m, r1, c0] + table[m, r0, c0]
    return box / float((2 * s + 1) ** 2)


def acceptance_probability(log_current: Float64Array, log_proposed: Float64Array) -> Float64Array:
    """min(1, pi(v') / pi(v)) from log densities (a proposal at -inf is never accepted)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return np.minimum(1.0, np.exp(np.minimum(log_proposed - log_current, 0.0)))


@functools.cache
def diamond_offsets(radius: int) -> IntArray:
    """(D, 2) every (d_row, d_col) with |d_row| + |d_col| <= radius, row-major (read-only)."""
    d = np.arange(-radius, radius + 1)
    grid = np.stack(np.meshgrid(d, d, indexing="ij"), axis=-1).reshape(-1, 2)
    out = grid[np.abs(grid).sum(axis=1) <= radius].astype(np.int64)
    out.flags.writeable = False
    return out


@functools.cache
def box_offsets(radius: int) -> IntArray:
    """(L, 2) every (d_row, d_col) in [-radius, radius]^2 except (0, 0) (read-only)."""
    d = np.arange(-radius, radius + 1)
    grid = np.stack(np.meshgrid(d, d, indexing="ij"), axis=-1).reshape(-1, 2)
    out = grid[np.any(grid != 0, axis=1)].astype(np.int64)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class ChainResult:
    """What :func:`metropolis_hastings` visited."""

    cells: IntArray  # (M, K, N+1, 2) chain states, the start first
    log_density: Float64Array  # (M, K, N+1) their log density
    accepted: IntArray  # (M, K) accepted proposals per chain


def metropolis_hastings(
    log_density: Callable[[IntArray], Float64Array],
    center: IntArray,
    start: IntArray,
    flyable: Callable[[IntArray], BoolArray],
    uniforms: Callable[[int], Float64Array],
    *,
    horizon: int,
    num_iterations: int,
    proposal_radius: int,
    jump_probability: float,
) -> ChainResult:
    """Run K chains for each of M missions at once on C = {v flyable : |v - center|_1 <= horizon}.

    Args:
        log_density: (M, K, 2) cells in C -> (M, K) log target density (up to a constant).
        center: (M, 2) the centre of each mission's horizon (the drone).
        start: (M, K, 2) initial states, in C.
        flyable: (M, K, 2) cells -> (M, K) whether each may be stood on (the world's rule).
        uniforms: iteration i -> (M, K, 4) draws in [0, 1): jump coin, local offset, jump offset,
            acceptance.
        horizon: the Manhattan radius of C.
        num_iterations: N, steps of every chain.
        proposal_radius: w of the local proposal.
        jump_probability: probability of a uniform proposal on the horizon's diamond.
    """
    local, jumps = box_offsets(proposal_radius), diamond_offsets(horizon)
    state = start.copy()
    logp = log_density(state)
    cells = [state.copy()]
    logs = [logp.copy()]
    accepted = np.zeros(state.shape[:2], dtype=np.int64)
    for i in range(num_iterations):
        u = uniforms(i)
        jump = u[..., 0] < jump_probability
        step = local[np.minimum((u[..., 1] * len(local)).astype(np.int64), len(local) - 1)]
        hop = jumps[np.minimum((u[..., 2] * len(jumps)).astype(np.int64), len(jumps) - 1)]
        proposal = np.where(jump[..., None], center[:, None, :] + hop, state + step)
        inside = flyable(proposal) & (np.abs(proposal - center[:, None, :]).sum(axis=-1) <= horizon)
        safe = np.where(inside[..., None], proposal, state)  # evaluate only cells of C
        log_prop = np.where(inside, log_density(safe), -np.inf)
        take = inside & (u[..., 3] < acceptance_probability(logp, log_prop))
        state = np.where(take[..., None], proposal, state)
        logp = np.where(take, log_prop, logp)
        accepted += take
        cells.append(state.copy())
        logs.append(logp.copy())
    return ChainResult(np.stack(cells, axis=2), np.stack(logs, axis=2), accepted)


class RdePolicy:
    """RDE planned for the missions that need a new view, moved as a batch."""

    name = "rde"
    uses_ground_truth = False

    def __init__(self, config: RdeConfig | None = None) -> None:
        self.config = config if config is not None else RdeConfig()

    def reset(self, world: World) -> None:
        """Allocate the per-mission plans and plan every mission's first view."""
        B = world.num_missions
        self.targets = world.pos.copy()  # (B, 2) chosen view of each mission
        self.best_robustness = np.zeros(B, dtype=np.float64)  # (B,) rho of the chosen view
        self.num_plans = np.zeros(B, dtype=np.int64)  # (B,) plans made (the draws' counter)
        self.num_fallbacks = np.zeros(B, dtype=np.int64)  # (B,) plans that fell back to BFS
        self._live = np.zeros(B, dtype=np.bool_)  # (B,) the target still holds unimaged cells
        self._finished = np.zeros(B, dtype=np.bool_)  # (B,) the whole map is imaged
        self._mean = ImagedMean(world)  # the imaged cells' mean, kept row by row
        self._plan(world, np.arange(B, dtype=np.int64))

    def _prior(self, world: World, missions: IntArray) -> Float64Array:
        if self.config.prior is not None:
            return np.full(missions.size, self.config.prior, dtype=np.float64)
        return np.maximum(self._mean.means(missions), self.config.min_prior)

    def _uniforms(self, world: World, missions: IntArray) -> Float64Array:
        """(N+1, M, K, 4) draws in [0, 1): the chains' starts, then one row per iteration."""
        K, N = self.config.num_chains, self.config.num_iterations
        per_plan = (N + 1) * K * _DRAWS
        seeds = np.repeat(world.seeds[missions] + self.config.seed, per_plan)
        lane = np.tile(np.arange(per_plan, dtype=np.int64), missions.size)
        counters = np.repeat(self.num_plans[missions] * per_plan, per_plan) + lane
        ints = mission_random_ints(seeds, counters, _STREAM, _UNIT)
        draws = ((ints + 0.5) / _UNIT).reshape(missions.size, N + 1, K, _DRAWS)
        return draws.transpose(1, 0, 2, 3)

    def _window(self, world: World, missions: IntArray) -> tuple[Float64Array, IntArray]:
        """Summed-area tables of the belief over each drone's neighbourhood, and its corner.

        Only cells within horizon + s of the drone can be imaged by a candidate, and their
        beliefs read ``smoothing_radius`` further, so the belief is computed on that window only.
        """
        c, s = self.config, world.config.camera_half_size
        half = c.horizon + s + c.smoothing_radius
        side = np.minimum(2 * half + 1, [world.height, world.width])
        corner = np.clip(world.pos[missions] - half, 0, [world.height, world.width] - side)
        tables = np.empty((missions.size, side[0] + 1, side[1] + 1), dtype=np.float64)
        kernels.rde_window_tables(
            world.seen, world.known, missions, corner, int(side[0]), int(side[1]),
            self._prior(world, missions), c.smoothing_radius, float(c.prior_count), tables,
        )  # fmt: skip  # == summed_area(new_aoi_belief(window)) bit for bit (tests)
        return tables, corner

    def _plan(self, world: World, missions: IntArray) -> None:
        # a fleet's drones plan in drone order, each skipping the views the others claim
        for group in drone_order(world, missions):
            claims = claims_of(world, group, self.targets)
            self._plan_drones(world, group, claims if claims.shape[1] else None)

    def _plan_drones(self, world: World, missions: IntArray, claims: IntArray | None) -> None:
        c, s = self.config, world.config.camera_half_size
        reach = claim_reach(world)
        table, corner = self._window(world, missions)
        pos = world.pos[missions]
        bounds = world.allowed_box
        slot, fields = world.travel_fields(missions)

        def log_density(cells: IntArray) -> Float64Array:
            travel = flight.lookup_travel(slot, fields, pos, cells)
            prob = footprint_probability(table, cells - corner[:, None, :], s)
            return robustness(prob, travel, c.threshold, c.discount) / c.temperature

        draws = self._uniforms(world, missions)
        hop = diamond_offsets(c.horizon)
        pick = np.minimum((draws[0, ..., 0] * len(hop)).astype(np.int64), len(hop) - 1)
        start = pos[:, None, :] + hop[pick]
        start[..., 0] = np.clip(start[..., 0], bounds[0], bounds[1])
        start[..., 1] = np.clip(start[..., 1], bounds[2], bounds[3])

        def allowed(cells: IntArray) -> BoolArray:
            ok = world.is_flyable(cells, missions)
            return ok if claims is None else ok & ~claimed_cells(claims, cells, reach)

        chains = metropolis_hastings(
            log_density, pos, start, allowed,
            lambda i: draws[i + 1], horizon=c.horizon,
            num_iterations=c.num_iterations, proposal_radius=c.proposal_radius,
            jump_probability=c.jump_probability,
        )  # fmt: skip
        rows = np.arange(missions.size)
        log_flat = chains.log_density.reshape(missions.size, -1)
        visited = chains.cells.reshape(missions.size, -1, 2)
        if claims is not None:  # a chain's start may lie on a claim
            log_flat = np.where(claimed_cells(claims, visited, reach), -np.inf, log_flat)
        best = np.argmax(log_flat, axis=1)
        best_cells = visited[rows, best]
        self.targets[missions] = best_cells
        self.best_robustness[missions] = log_flat[rows, best] * c.temperature
        self.num_plans[missions] += 1
        kernels.footprints_unseen(world.seen, self.targets, s, self._live)
        empty = ~self._live[missions]  # exact (box sums of zeros may round to +1e-16)
        # a view behind a zone the drone cannot reach: the BFS fallback too
        empty |= (
            flight.lookup_travel(slot, fields, pos, best_cells[:, None, :])[:, 0] == UNREACHABLE
        )
        if claims is not None:
            empty |= ~np.isfinite(log_flat[rows, best])  # every visited view is claimed
        if empty.any():  # nothing unimaged in any sampled view: nearest unimaged view (BFS)
            fallback = missions[empty]
            if claims is None:
                kernels.frontier_targets(
                    fallback, world.pos, world.seen, s, world.flyable, world.map_index,
                    self.targets,
                )  # fmt: skip
            else:  # the nearest unclaimed one; a claimed one when nothing else is left
                kernels.claimed_frontier_targets(
                    fallback, world.pos, world.seen, s, world.flyable, world.map_index,
                    self.targets, 1, claims[empty], reach, False,
                )  # fmt: skip
                kernels.footprints_unseen(world.seen, self.targets, s, self._live)
                left = fallback[~self._live[fallback]]
                kernels.frontier_targets(
                    left, world.pos, world.seen, s, world.flyable, world.map_index, self.targets
                )
            self.num_fallbacks[fallback] += 1

    def act(self, world: World) -> IntArray:
        """Plan again where the target is used up, then step every drone towards its own."""
        s = world.config.camera_half_size
        self._mean.update(world)
        kernels.footprints_unseen(world.seen, self.targets, s, self._live)
        stale = np.flatnonzero(~self._live & ~world.done & ~self._finished)
        if stale.size:
            self._plan(world, stale)
            kernels.footprints_unseen(world.seen, self.targets, s, self._live)
            self._finished[stale] = ~self._live[stale]  # no unimaged view left anywhere
        return world.step_towards(self.targets)


def make_rde(**options: object) -> Policy:
    """Robustness-driven exploration; options: :class:`RdeConfig` fields."""
    return RdePolicy(from_options(RdeConfig, options))
