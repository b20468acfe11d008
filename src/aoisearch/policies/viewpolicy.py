"""A learned policy over viewpoints: a small scorer chooses the next view among candidates.

The macro-action is "fly to one of the candidate views": the view planner's own choice (its
two-view look-ahead included, :class:`~aoisearch.policies.viewplan.ViewPlanPolicy`), always
candidate 0, and the best views of the map's footprint tiles by the planner's worth plus far,
rich ones (:mod:`aoisearch.policies.viewpolicy_kernels`). Each candidate is described by
truth-blind features (:func:`candidate_features`: its belief mass and unimaged cells, the belief
and detections around it, its travel by the world's shortest paths, the remaining budget,
whether it is the planner's choice, ...); a small network scores every candidate (an MLP per
candidate plus the mean of the candidates' embeddings as context, so each score sees the others)
and the drone flies to the best score, the planner's candidate getting ``margin`` on top (the
learned choice must beat the planner's by that much), deciding again on arrival or every
:attr:`~aoisearch.policies.viewplan.ViewPlanConfig.replan_every` steps.

The belief, its refreshes, the travel and the flight are the view planner's; only the choice of
the view differs. The shipped network is a value Q(state, view) trained by reinforcement
learning on these macro-actions, warm-started from the planner (its first rollouts fly the
planner, with some exploration; the reward is the AoI AUC gained, read from the truth at
training time only: :mod:`aoisearch.training.viewpolicy_train`); at act time it runs as a fused
NumPy forward on the shipped ``weights/viewpolicy.*`` and reads ``world.seen``, ``world.known``,
``world.pos`` and ``world.steps`` only. One drone per mission: a fleet is refused (the view
planner has the fleet form).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.config import check_int, check_range, from_mapping
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.policies import viewpolicy_kernels
from aoisearch.policies.base import Policy
from aoisearch.policies.claims import drones_of
from aoisearch.policies.learned import weights_dir
from aoisearch.policies.viewplan import ViewPlanConfig, ViewPlanPolicy
from aoisearch.sim import World, flight
from aoisearch.types import IntArray

WEIGHTS_STEM = "viewpolicy"
FORMAT = "aoisearch-viewpolicy-2"
FEATURES = (
    "log_worth_ratio", "gain", "unimaged", "log_travel", "travel_of_remaining",
    "remaining", "ring_belief", "ring_unimaged", "ring_detections", "imaged_area",
    "at_previous_target", "rank", "far_group", "planner",
)  # fmt: skip
"""The per-candidate features, in order (:func:`candidate_features`)."""
NUM_FEATURES = len(FEATURES)
PLANNER = FEATURES.index("planner")
"""Feature 1 at the view planner's own choice (look-ahead included; always candidate 0)."""
WORTH_SCALE = 4.0
"""Feature 0 is log(worth / best worth) / WORTH_SCALE: a skip weight of WORTH_SCALE gives back
the planner's log worth (the critic's score, :mod:`aoisearch.training.viewpolicy_train`)."""
FLEET_METHODS = (
    "viewplan", "viewplan-local", "greedy", "rde", "frontier", "oracle", "lawnmower", "sweep",
    "random", "curiosity", "adaptive",
)  # fmt: skip
"""The methods that fly K > 1 drones per mission (README, "Several drones per mission")."""
DEFAULT_MARGIN = 0.3
"""The margin of the shipped scorer, chosen on validation (the README's viewpolicy section)."""
PARAMS = ("w1", "b1", "w2", "b2", "w3", "b3", "skip")
"""The scorer's tensors (:func:`scores`; torch twin: :mod:`aoisearch.training.viewpolicy_net`)."""


@dataclass(frozen=True, kw_only=True)
class ScorerConfig:
    """The shape of the candidate scorer."""

    hidden: int = 32
    """Width of the per-candidate embedding and of the scoring layer."""
    skip_init: float = WORTH_SCALE
    """Initial weight of the planner's log worth ratio in the score (the warm start: the
    untrained scorer prefers the planner's choice; the critic keeps it at WORTH_SCALE)."""

    def __post_init__(self) -> None:
        check_int("ScorerConfig", "hidden", self.hidden, 1, 1024)
        check_range("ScorerConfig", "skip_init", self.skip_init, 0.0, 100.0)


@dataclass(frozen=True, kw_only=True)
class ViewPolicyConfig:
    """Options of the policy over viewpoints."""

    plan: ViewPlanConfig = field(default_factory=ViewPlanConfig)
    """The belief, its refreshes and the replanning (the view planner's options)."""
    weights: str | None = None
    """Stem of the scorer's weights (None: the shipped ``weights/viewpolicy``)."""
    num_score: int = 12
    """Candidates by the planner's worth (the best view of the best footprint tiles)."""
    num_far: int = 4
    """Further candidates by gain / (travel + 1) ** far_exponent (far, rich ground)."""
    far_exponent: float = 0.5
    """Travel exponent of the far group."""
    ring_half: int = 9
    """Half side of the window around a candidate whose belief and detections are features."""
    margin: float = DEFAULT_MARGIN
    """Added to the planner's candidate's score: the learned choice must beat the planner's by
    this much (in the scorer's units; large: the planner's choice always)."""

    def __post_init__(self) -> None:
        owner = "ViewPolicyConfig"
        if isinstance(self.plan, dict):
            object.__setattr__(self, "plan", from_mapping(ViewPlanConfig, self.plan))
        check_int(owner, "num_score", self.num_score, 1, 256)
        check_int(owner, "num_far", self.num_far, 0, 256)
        check_range(owner, "far_exponent", self.far_exponent, 0.0, 4.0)
        check_int(owner, "ring_half", self.ring_half, 0, 1000)
        check_range(owner, "margin", self.margin, 0.0, 1e9)

    @property
    def num_candidates(self) -> int:
        """Candidates per decision."""
        return self.num_score + self.num_far


@dataclass(frozen=True)
class Candidates:
    """The candidates of the listed missions of one decision."""

    missions: IntArray  # (K,) the deciding missions
    cells: np.ndarray  # (K, C, 2) int64 candidate views (-1 where unused)
    valid: np.ndarray  # (K, C) bool used slots
    travel: np.ndarray  # (K, C) int64 steps from the drone by the world's shortest paths
    features: np.ndarray  # (K, C, NUM_FEATURES) float32


Recorder = Callable[[World, Candidates, np.ndarray], IntArray | None]
"""Training hook: sees each decision and the scorer's (K, C) scores, may return other choices."""


def candidate_features(
    world: World, missions: IntArray, belief: np.ndarray, values: np.ndarray,
    row_max: np.ndarray, previous: IntArray, config: ViewPolicyConfig,
    planner: IntArray | None = None, planner_gain: np.ndarray | None = None,
) -> Candidates:  # fmt: skip
    """The candidate views of the listed missions and their truth-blind features.

    Where given, the planner's choice (``planner``, for the missions whose ``planner_gain`` > 0)
    is candidate 0: moved there when it is a candidate already, else put in front of the others
    (the last one dropped when all slots are used).

    Args:
        world: the world (``seen``, ``known``, ``pos``, ``steps``, the flyable cells and paths).
        missions: (K,) the deciding missions.
        belief: (B, H, W) the planner's belief.
        values, row_max: (B, H, W) every view's worth G and (B, H) each row's largest, as the
            planner keeps them (:func:`~aoisearch.policies.viewplan_kernels.view_values`).
        previous: (B, 2) each mission's previous target view.
        config: the candidate counts and windows.
        planner, planner_gain: (B, 2) the view planner's choice and (B,) its worth.
    """
    plan = config.plan
    s = world.config.camera_half_size
    side = 2 * s + 1
    B = world.num_missions
    C = config.num_candidates
    T = world.config.budget_steps
    remaining = T - world.steps
    slot, fields = world.travel_fields(missions)
    cells = np.full((B, C, 2), -1, dtype=np.int64)
    kind = np.full((B, C), -1, dtype=np.int64)
    count = np.zeros(B, dtype=np.int64)
    viewpolicy_kernels.candidate_views(
        missions, world.pos, values, row_max, remaining, s, plan.travel_exponent,
        config.far_exponent, world.map_index, slot, fields, config.num_score, config.num_far,
        cells, kind, count,
    )  # fmt: skip
    is_planner = np.zeros((B, C), dtype=bool)
    if planner is not None and planner_gain is not None:
        put_first(missions, cells, kind, count, is_planner, planner, planner_gain > 0)
    own = np.arange(B)
    foot = np.zeros((B, C, 4))
    ring = np.zeros((B, C, 4))
    for half, out in ((s, foot), (config.ring_half, ring)):
        viewpolicy_kernels.window_stats(
            missions, cells, count, belief, own, world.seen, world.known, half,
            plan.unseen_bonus, out,
        )  # fmt: skip
    cells, kind, foot, ring = cells[missions], kind[missions], foot[missions], ring[missions]
    is_planner = is_planner[missions]
    valid = kind >= 0
    pos = world.pos[missions]
    travel = flight.lookup_travel(
        slot, fields, pos, np.where(valid[..., None], cells, pos[:, None])
    )
    rem = np.maximum(remaining[missions], 1).astype(np.float64)[:, None]
    worth = foot[..., 0] / (travel + 1.0) ** plan.travel_exponent
    best = np.max(np.where(valid, worth, 0.0), axis=1, keepdims=True)
    ratio = np.log(np.maximum(worth, 1e-30) / np.maximum(best, 1e-30))
    ring_cells = np.maximum(ring[..., 1] + ring[..., 3], 1.0)
    prev = previous[missions]
    near_prev = np.abs(cells - prev[:, None]).max(axis=-1) <= s
    area = world.height * world.width
    f = np.zeros((len(missions), C, NUM_FEATURES), dtype=np.float32)
    f[..., 0] = np.clip(ratio, -2.0 * WORTH_SCALE, 0.0) / WORTH_SCALE
    f[..., 1] = foot[..., 0] / side**2
    f[..., 2] = foot[..., 1] / side**2
    f[..., 3] = np.log1p(travel) / 5.0
    f[..., 4] = np.minimum(travel / rem, 1.0)
    f[..., 5] = rem / T
    f[..., 6] = ring[..., 0] / ring_cells
    f[..., 7] = ring[..., 1] / ring_cells
    f[..., 8] = ring[..., 2] / np.maximum(ring[..., 3], 1.0)
    f[..., 9] = (world.imaged_count[missions] / area)[:, None]
    f[..., 10] = near_prev
    f[..., 11] = np.arange(C)[None] / C
    f[..., 12] = kind == 1
    f[..., PLANNER] = is_planner
    f[~valid] = 0.0
    return Candidates(missions, cells, valid, travel, f)


def put_first(
    missions: IntArray, cells: np.ndarray, kind: np.ndarray, count: np.ndarray,
    is_planner: np.ndarray, planner: IntArray, has: np.ndarray,
) -> None:  # fmt: skip
    """Make ``planner[b]`` candidate 0 of each listed mission b with ``has[b]`` (in place)."""
    rows = missions[has[missions]]
    if not rows.size:
        return
    C = cells.shape[1]
    p = planner[rows]
    same = (cells[rows] == p[:, None]).all(axis=-1) & (kind[rows] >= 0)
    j = np.where(same.any(axis=1), same.argmax(axis=1), C)  # slot of the planner's (C: none)
    k = np.arange(C)[None]
    order = np.where(k == 0, j[:, None], np.where(k - 1 < j[:, None], k - 1, k))  # (R, C)
    ext_cells = np.concatenate([cells[rows], p[:, None]], axis=1)
    ext_kind = np.concatenate([kind[rows], np.zeros((len(rows), 1), kind.dtype)], axis=1)
    cells[rows] = np.take_along_axis(ext_cells, order[..., None], axis=1)
    kind[rows] = np.take_along_axis(ext_kind, order, axis=1)
    count[rows] = np.minimum(count[rows] + (j == C), C)
    is_planner[rows, 0] = True


def scores(params: dict[str, np.ndarray], features: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(K, C) scores of the candidates (-inf where unused): the fused NumPy forward.

    h = relu(x W1 + b1) per candidate; c = the mean of h over the used candidates;
    score = relu([h, c] W2 + b2) w3 + b3 + skip * x[0] (x[0]: the planner's log worth ratio).
    """
    x = features.astype(np.float32, copy=False)
    h = np.maximum(x @ params["w1"] + params["b1"], 0.0)
    m = valid[..., None].astype(np.float32)
    ctx = (h * m).sum(axis=1, keepdims=True) / np.maximum(m.sum(axis=1, keepdims=True), 1.0)
    hc = np.concatenate([h, np.broadcast_to(ctx, h.shape)], axis=-1)
    z = np.maximum(hc @ params["w2"] + params["b2"], 0.0)
    out = z @ params["w3"] + params["b3"] + params["skip"] * x[..., 0]
    return np.where(valid, out, -np.inf)


def load_scorer(stem: str | Path | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The scorer's tensors (NumPy) and JSON record from ``STEM.safetensors`` + ``STEM.json``.

    Raises:
        CheckpointError: missing, corrupt or mismatched files (the message names them).
    """
    from safetensors import SafetensorError
    from safetensors.numpy import load_file

    stem = Path(stem) if stem is not None else weights_dir() / WEIGHTS_STEM
    w_path, j_path = stem.with_suffix(".safetensors"), stem.with_suffix(".json")
    try:
        doc = json.loads(j_path.read_text())
        tensors = load_file(str(w_path))
    except (OSError, ValueError, SafetensorError) as exc:
        raise CheckpointError(
            f"cannot load the viewpoint scorer {str(stem)!r} ({exc}); train one with "
            "`aoisearch train viewpolicy` or set $AOISEARCH_WEIGHTS to the shipped weights/"
        ) from exc
    if doc.get("format") != FORMAT or doc.get("features") != list(FEATURES):
        raise CheckpointError(
            f"{str(j_path)!r} is not a viewpoint scorer of this version (format "
            f"{doc.get('format')!r}, features {doc.get('features')!r}; expected {FORMAT!r})"
        )
    missing = sorted(set(PARAMS) - set(tensors))
    if missing:
        raise CheckpointError(f"{str(w_path)!r} lacks the tensors {', '.join(missing)}")
    return {k: tensors[k].astype(np.float32) for k in PARAMS}, doc


def scorer_record(config: ScorerConfig, candidates: ViewPolicyConfig) -> dict[str, Any]:
    """What the scorer's JSON must hold besides the training record."""
    own = ("plan", "weights", "margin")
    return {
        "format": FORMAT, "features": list(FEATURES), "scorer": asdict(config),
        "candidates": {k: v for k, v in asdict(candidates).items() if k not in own},
        "rollout_margin": candidates.margin,
    }  # fmt: skip


class ViewPolicy(ViewPlanPolicy):
    """The view planner's belief and flight, with the view chosen by the learned scorer.

    Args:
        config: the options.
        params: the scorer's tensors (None: load ``config.weights``).
        model: the belief model (None: the shipped one, as the planner).
        recorder: training only — sees every decision and may override the choice.
    """

    uses_ground_truth = False

    def __init__(
        self,
        config: ViewPolicyConfig | None = None,
        params: dict[str, np.ndarray] | None = None,
        model: Any = None,
        recorder: Recorder | None = None,
    ) -> None:
        self.vconfig = config if config is not None else ViewPolicyConfig()
        super().__init__(self.vconfig.plan, model)
        self.name = "viewpolicy" if self.vconfig.plan.belief == "cnn" else "viewpolicy-local"
        if params is None:
            params, doc = load_scorer(self.vconfig.weights)
            trained = scorer_record(ScorerConfig(), self.vconfig)["candidates"]
            if doc.get("candidates") != trained:
                warnings.warn(
                    f"the viewpoint scorer was trained on candidates {doc.get('candidates')}, "
                    f"this policy makes {trained}: its scores may not mean what they did",
                    stacklevel=2,
                )
        self.margin = self.vconfig.margin
        self.params = params
        self.recorder = recorder

    def _plan(self, world: World, missions: IntArray) -> None:
        super()._plan(world, missions)  # the planner's choice (look-ahead included): candidate 0
        cand = candidate_features(
            world, missions, self.belief, self.values, self.row_max, self.previous, self.vconfig,
            self.targets, self.gains,
        )  # fmt: skip
        score = scores(self.params, cand.features, cand.valid)
        score = score + self.margin * cand.features[..., PLANNER]
        choice = np.argmax(score, axis=1)
        if self.recorder is not None:
            override = self.recorder(world, cand, score)
            choice = choice if override is None else override
        rows = np.arange(len(missions))
        has = np.asarray(cand.valid.any(axis=1), dtype=bool)
        picked = cand.cells[rows, choice]
        gain = cand.features[rows, choice, 1] * world.config.footprint_side**2
        self.targets[missions] = np.where(has[:, None], picked, world.pos[missions])
        self.gains[missions] = np.where(has, gain, 0.0)
        self.previous[missions] = self.targets[missions]
        self.since_plan[missions] = 0

    def reset(self, world: World) -> None:
        """Compute every mission's belief and choose the first views.

        Raises:
            ConfigError: a world with several drones per mission (the scorer chooses one
                drone's views; it has no fleet form).
        """
        drones = drones_of(world)
        if drones > 1:
            raise ConfigError(
                f"{self.name} flies one drone per mission; this world has {drones} drones per "
                f"mission. Methods with a fleet form: {', '.join(FLEET_METHODS)} "
                "(viewplan is the planner on the same belief)"
            )
        self.previous = world.pos.copy()  # (B, 2) last chosen view of each mission
        super().reset(world)


def _split_options(options: dict[str, object]) -> ViewPolicyConfig:
    own = {f for f in ViewPolicyConfig.__dataclass_fields__ if f != "plan"}
    plan_opts = {k: v for k, v in options.items() if k not in own}
    mine = {k: v for k, v in options.items() if k in own}
    try:
        plan = from_mapping(ViewPlanConfig, plan_opts)
    except ConfigError as exc:
        raise ConfigError(f"{exc} (or one of the policy's own: {', '.join(sorted(own))})") from exc
    return from_mapping(ViewPolicyConfig, {**mine, "plan": asdict(plan)})


def make_viewpolicy(**options: object) -> Policy:
    """The learned policy over viewpoints on the learned belief; options: the fields of
    :class:`ViewPolicyConfig` and of :class:`~aoisearch.policies.viewplan.ViewPlanConfig`."""
    return ViewPolicy(_split_options({"belief": "cnn", **options}))
