"""Train the viewpoint scorer of ``viewpolicy``: a privileged critic on DAgger states, then RL.

Splits (never the test maps of the reports):

- training maps: ``maps_per_preset`` maps of every generator preset from ``train_map_seed``
  (the belief's training maps);
- validation (every choice: iterations, budgets, temperature, the checkpoint shipped): the
  ``paper`` maps of seed 500 x 2 seeds, the view planner's validation set
  (``scripts/viewpolicy_val.py``);
- test maps (reports only): the ``paper`` maps of seed 0 and the ``mining`` windows.

Objective ``q`` (the default; reinforcement learning on macro-actions): every iteration flies
the current policy on the training maps (the first: the planner, the network's output being
constant at first and the planner's candidate winning by ``margin``), taking a uniformly drawn
candidate at a share ``explore`` of the decisions; a decision's return is the AoI AUC gained
from it to the end of the mission (each gain times the share of the budget left, discounted by
``gamma`` per step; the reward reads the truth: training only), and the network is fitted to
the returns of the chosen views over all iterations' decisions (Monte-Carlo evaluation, then
the greedy improvement: the policy flies to the best value). The other objectives use a
privileged teacher's per-candidate labels:

The teacher sees the truth (training only): a candidate's true worth is the unimaged true AoI
mass (+ the planner's bonus per cell) of its footprint per step of travel, the oracle's own
greedy rule. Two objectives (``objective``):

- ``critic`` (the default): the network corrects the belief's footprint mass g of each candidate
  to g * exp(r), fitted to the true mass by a Poisson loss (so g * exp(r) estimates the expected
  true mass given what the drone knows), and the policy flies to the best corrected worth
  g * exp(r) / (travel + 1) ** e — the planner's rule on a learned, privileged-trained value;
- ``imitate``: the label is the teacher's soft choice (a softmax of the log true worth at
  ``temperature``), fitted by cross-entropy.

Data (DAgger): the first iteration flies the view planner (candidate 0: the warm start from the
planner); every later one flies the learner on the training maps and adds its decisions,
labelled by the teacher, to the data set, and the scorer is refit on all of it.

Reinforcement (optional, ``rl_iterations``): the learner samples its choices from the softmax
of its scores; the return of a decision is the true AoI coverage gained until the end of the
mission minus ``time_cost`` per step, discounted by ``gamma`` per step (the learner draws from
the softmax of its scores at ``rl_temperature``); the gradient is
REINFORCE with the batch's mean return as baseline, plus the imitation loss on the data set
(weight ``rl_imitation``) so the scorer stays near the teacher.

A run is resumable: after every iteration the weights, Adam's moments and the record are
committed atomically (:func:`aoisearch.agents.checkpoint.save_resumable`) after that
iteration's decisions (``OUT/data-<i>.npz``); every rollout and batch order is a pure function of
(seed, iteration) and the weights, so a killed run resumed with ``resume=True`` ends with the
same weights as an uninterrupted one.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F  # noqa: N812
from tqdm.auto import tqdm

from aoisearch.agents.checkpoint import (
    check_resume_settings,
    jsonable,
    load_optimizer_tensors,
    load_resumable,
    optimizer_tensors,
    prepare_run,
    save_resumable,
)
from aoisearch.config import check_choice, check_int, check_range
from aoisearch.errors import ConfigError
from aoisearch.policies import viewpolicy_kernels
from aoisearch.policies.viewplan import BELIEFS, ViewPlanConfig
from aoisearch.policies.viewpolicy import (
    NUM_FEATURES,
    WORTH_SCALE,
    Candidates,
    ScorerConfig,
    ViewPolicy,
    ViewPolicyConfig,
)
from aoisearch.scenario.io import atomic_savez
from aoisearch.sim import World, WorldConfig
from aoisearch.training.belief_train import (
    GENERATOR_PRESETS,
    check_generator_presets,
    generated_maps,
)
from aoisearch.training.logger import RunLogger
from aoisearch.training.viewpolicy_net import ViewScorer, save_scorer

TASK = "viewpolicy"
RETURN_SCALE = 10.0
"""q: the scores fit the returns (shares of the map's AoI AUC) times this (the margin is in
score units too)."""
OBJECTIVES = ("q", "critic", "imitate")
OUTPUTS = ("viewpolicy", "scalars.csv", "tb")
"""What a run writes besides its checkpoints and data files (``prepare_run`` clears them)."""


@dataclass(frozen=True, kw_only=True)
class ViewPolicyTrainConfig:
    """Everything one training run of the viewpoint scorer uses."""

    presets: tuple[str, ...] = GENERATOR_PRESETS
    """Generator presets of the training maps."""
    maps_per_preset: int = 4
    """Training maps per preset."""
    train_map_seed: int = 1000
    """Base seed of the training maps (the test maps are seed 0, validation 500)."""
    num_seeds: int = 2
    """Missions per map in every rollout."""
    budgets: tuple[int, ...] = (2000, 6000)
    """Mission budgets of the rollouts, one per iteration in turn (the policy knows T)."""
    belief: str = "cnn"
    """The planner's belief during the rollouts ('cnn': the shipped one; 'local')."""
    objective: str = "q"
    """'q' (fit each macro-action's return: RL), 'critic' (fit the true footprint mass) or
    'imitate' (the teacher's soft choice)."""
    explore: float = 0.1
    """q: share of the decisions that take a uniformly drawn candidate instead of the best."""
    margin: float = 0.1
    """q: the planner's candidate's score bonus (score units: RETURN_SCALE x the return), in the
    rollouts and in the shipped JSON."""
    auc_weight: bool = True
    """q: a gain at step t counts (T - t) / T (the mission's AoI AUC to go; else 1)."""
    iterations: int = 6
    """Iterations of rollouts and fits (the first flies the planner)."""
    rl_iterations: int = 0
    """REINFORCE iterations after DAgger."""
    epochs: int = 4
    """Passes over the aggregated decisions per DAgger iteration."""
    batch_size: int = 256
    """Decisions per gradient step."""
    lr: float = 3e-3
    """Adam's learning rate."""
    temperature: float = 0.25
    """Of the teacher's soft choice: softmax(log worth / temperature)."""
    time_cost: float = 0.0
    """RL: coverage charged per step of a decision's return."""
    rl_temperature: float = 0.3
    """RL: the learner samples from softmax(scores / rl_temperature)."""
    gamma: float = 0.99
    """RL and q: discount per step."""
    rl_imitation: float = 0.5
    """RL: weight of the imitation loss beside REINFORCE."""
    scorer: ScorerConfig = field(default_factory=ScorerConfig)
    """The scorer's shape."""
    candidates: ViewPolicyConfig = field(default_factory=ViewPolicyConfig)
    """Candidate counts and windows (its ``plan.belief`` is set from ``belief``)."""
    seed: int = 0
    """Seeds the initialisation, the mission seeds, the batch order and RL's draws."""
    threads: int = 1
    """Torch CPU threads (1 keeps the run reproducible and the shared machine usable)."""

    def __post_init__(self) -> None:
        owner = "ViewPolicyTrainConfig"
        object.__setattr__(self, "presets", tuple(self.presets))
        object.__setattr__(self, "budgets", tuple(self.budgets))
        check_generator_presets(owner, self.presets)
        if not self.budgets:
            raise ConfigError(f"{owner}.budgets must list at least one budget; got ()")
        for budget in self.budgets:
            check_int(owner, "budgets", budget, 10)
        check_choice(owner, "belief", self.belief, BELIEFS)
        check_choice(owner, "objective", self.objective, OBJECTIVES)
        check_int(owner, "maps_per_preset", self.maps_per_preset, 1)
        check_int(owner, "num_seeds", self.num_seeds, 1)
        check_int(owner, "iterations", self.iterations, 1)
        check_int(owner, "rl_iterations", self.rl_iterations, 0)
        check_int(owner, "epochs", self.epochs, 1)
        check_int(owner, "batch_size", self.batch_size, 1)
        check_range(owner, "lr", self.lr, 0.0, 1.0, low_open=True)
        check_range(owner, "temperature", self.temperature, 0.0, 100.0, low_open=True)
        check_range(owner, "time_cost", self.time_cost, 0.0, 1.0)
        check_range(owner, "rl_temperature", self.rl_temperature, 0.0, 100.0, low_open=True)
        check_range(owner, "gamma", self.gamma, 0.0, 1.0)
        check_range(owner, "rl_imitation", self.rl_imitation, 0.0, 100.0)
        check_range(owner, "explore", self.explore, 0.0, 1.0)
        check_range(owner, "margin", self.margin, 0.0, 1e9)
        if self.objective == "q" and self.rl_iterations:
            raise ConfigError(
                f"{owner}.rl_iterations (REINFORCE after DAgger) is for the objectives 'critic' "
                f"and 'imitate'; objective 'q' is reinforcement learning already; got "
                f"rl_iterations={self.rl_iterations}"
            )
        check_int(owner, "seed", self.seed, 0)
        check_int(owner, "threads", self.threads, 1, 256)
        if isinstance(self.scorer, dict):
            object.__setattr__(self, "scorer", ScorerConfig(**self.scorer))
        if isinstance(self.candidates, dict):  # (margin: act time only; the rollouts' is margin)
            cand = {k: v for k, v in self.candidates.items() if k != "margin" or v is not None}
            object.__setattr__(self, "candidates", ViewPolicyConfig(**cand))

    @property
    def policy_config(self) -> ViewPolicyConfig:
        """The candidates' options with the rollouts' belief."""
        plan = ViewPlanConfig(**{**asdict(self.candidates.plan), "belief": self.belief})
        margin = self.margin if self.objective == "q" else 0.0
        return ViewPolicyConfig(**{**asdict(self.candidates), "plan": plan, "margin": margin})


def teacher_worth(
    world: World, cand: Candidates, bonus: float, exponent: float
) -> tuple[np.ndarray, np.ndarray]:
    """(K, C) the privileged teacher's view of each candidate: the unimaged true AoI mass (+ the
    planner's bonus per cell) of its footprint, and that mass per step of travel (0 where
    unused). Reads the truth: training only."""
    B, C = world.num_missions, cand.cells.shape[1]
    cells = np.full((B, C, 2), -1, dtype=np.int64)
    count = np.zeros(B, dtype=np.int64)
    cells[cand.missions] = cand.cells
    count[cand.missions] = cand.valid.sum(axis=1)
    out = np.zeros((B, C, 4))
    viewpolicy_kernels.window_stats(
        cand.missions, cells, count, world.truth, world.map_index, world.seen, world.known,
        world.config.camera_half_size, bonus, out,
    )  # fmt: skip
    gain = np.where(cand.valid, out[cand.missions, :, 0], 0.0)
    return gain, gain / (cand.travel + 1.0) ** exponent


def soft_labels(worth: np.ndarray, valid: np.ndarray, temperature: float) -> np.ndarray:
    """(K, C) the teacher's soft choice: softmax of log(worth) / temperature over the used slots."""
    z = np.where(valid, np.log(np.maximum(worth, 1e-30)) / temperature, -np.inf)
    z = z - z.max(axis=1, keepdims=True)
    p = np.where(valid, np.exp(z), 0.0)
    return (p / p.sum(axis=1, keepdims=True)).astype(np.float32)


class _Recorder:
    """Keeps every decision's features and the teacher's worth; chooses for the behaviour."""

    def __init__(self, config: ViewPolicyTrainConfig, mode: str, rng: np.random.Generator):
        self.config = config
        self.mode = mode  # "planner", "learner", "sample" or "explore"
        self.rng = rng
        self.plan = config.policy_config.plan
        self.rows: list[dict[str, np.ndarray]] = []

    def __call__(self, world: World, cand: Candidates, score: np.ndarray) -> np.ndarray:
        plan = self.plan
        keep = cand.valid.any(axis=1)
        gain, worth = teacher_worth(world, cand, plan.unseen_bonus, plan.travel_exponent)
        side = world.config.footprint_side
        if self.mode == "planner":
            choice = np.zeros(len(score), dtype=np.int64)
        elif self.mode == "sample":
            choice = self._sample(cand, score)
        elif self.mode == "explore":
            choice = self._explore(cand, score)
        else:
            choice = np.argmax(score, axis=1)
        self.rows.append({
            "features": cand.features[keep], "valid": cand.valid[keep], "worth": worth[keep],
            "truth_gain": (gain[keep] / side**2).astype(np.float32),
            "choice": choice[keep], "mission": cand.missions[keep],
            "step": world.steps[cand.missions[keep]],
            "mass": world.aoi_coverage[cand.missions[keep]],
        })  # fmt: skip
        return choice

    def _sample(self, cand: Candidates, score: np.ndarray) -> np.ndarray:
        z = np.where(cand.valid, score / self.config.rl_temperature, -np.inf)
        top = np.max(z, axis=1, keepdims=True)
        top = np.where(np.isfinite(top), top, 0.0)  # a mission with no candidate hovers
        p = np.where(cand.valid, np.exp(z - top), 0.0)
        p /= np.maximum(p.sum(axis=1, keepdims=True), 1e-30)
        u = self.rng.random((len(p), 1))
        return np.minimum((np.cumsum(p, axis=1) < u).sum(axis=1), cand.valid.sum(1) - 1).clip(0)

    def _explore(self, cand: Candidates, score: np.ndarray) -> np.ndarray:
        """The best candidate, or with probability ``explore`` a uniformly drawn one."""
        n = cand.valid.sum(axis=1)
        draw = np.minimum((self.rng.random(len(n)) * n).astype(np.int64), np.maximum(n - 1, 0))
        roll = self.rng.random(len(n)) < self.config.explore
        return np.where(roll, draw, np.argmax(score, axis=1))

    def data(self) -> dict[str, np.ndarray]:
        C = self.config.candidates.num_candidates
        if not self.rows:
            empty = {"features": np.zeros((0, C, NUM_FEATURES), np.float32)}
            return {
                **empty, "valid": np.zeros((0, C), bool), "worth": np.zeros((0, C)),
                "truth_gain": np.zeros((0, C), np.float32),
            }  # fmt: skip
        return {k: np.concatenate([r[k] for r in self.rows]) for k in self.rows[0]}


def training_maps(config: ViewPolicyTrainConfig) -> list[Any]:
    """The training maps of every preset."""
    return generated_maps(config.presets, config.maps_per_preset, config.train_map_seed)


def rollout(
    config: ViewPolicyTrainConfig, maps: list[Any], params: dict[str, np.ndarray], iteration: int,
    mode: str, model: Any,
) -> tuple[dict[str, np.ndarray], float]:  # fmt: skip
    """Fly one iteration's missions; returns its decisions and the mean AoI coverage reached."""
    budget = config.budgets[iteration % len(config.budgets)]
    B = len(maps) * config.num_seeds
    world = World(maps, B, WorldConfig(budget_steps=budget))
    base = 10_000 * (config.seed + 1) + 100 * iteration
    world.reset(base + np.arange(B), np.arange(B) % len(maps))
    rng = np.random.default_rng([config.seed, iteration, 7])
    recorder = _Recorder(config, mode, rng)
    policy = ViewPolicy(config.policy_config, params=params, model=model, recorder=recorder)
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    data = recorder.data()
    if mode in ("sample", "explore"):
        data["ret"] = returns(
            data, world.aoi_coverage, config.gamma, config.time_cost, budget,
            auc_weight=config.auc_weight and mode == "explore",
        )  # fmt: skip
    return data, float(world.aoi_coverage.mean())


def returns(
    data: dict[str, np.ndarray],
    final: np.ndarray,
    gamma: float,
    time_cost: float,
    budget: int,
    auc_weight: bool = False,
) -> np.ndarray:
    """Each decision's return: the coverage gained until the next decision of its mission
    (times (T - t) / T at the middle step t of the two decisions where ``auc_weight``: the
    mission's AoI AUC to go), minus ``time_cost`` per step, discounted by ``gamma`` per step,
    summed to the end of the mission."""
    mission, step, mass = data["mission"], data["step"], data["mass"]
    out = np.zeros(len(mission))
    for b in np.unique(mission):
        idx = np.flatnonzero(mission == b)  # in decision order
        nxt_mass = np.append(mass[idx][1:], final[b])
        nxt_step = np.append(step[idx][1:], budget)
        reward = nxt_mass - mass[idx]
        if auc_weight:
            reward = reward * (budget - 0.5 * (nxt_step + step[idx])) / budget
        reward = reward - time_cost * (nxt_step - step[idx])
        g = 0.0
        for j in range(len(idx) - 1, -1, -1):
            g = reward[j] + gamma ** float(nxt_step[j] - step[idx][j]) * g
            out[idx[j]] = g
    return out


def _params(net: ViewScorer) -> dict[str, np.ndarray]:
    return {k: v.detach().numpy().copy() for k, v in net.state_dict().items()}


def _imitation_loss(net: ViewScorer, d: dict[str, torch.Tensor], idx: np.ndarray) -> torch.Tensor:
    logits = net(d["features"][idx], d["valid"][idx])
    logp = F.log_softmax(logits, dim=1).masked_fill(~d["valid"][idx], 0.0)
    return -(d["label"][idx] * logp).sum(dim=1).mean()


def _critic_loss(net: ViewScorer, d: dict[str, torch.Tensor], idx: np.ndarray) -> torch.Tensor:
    """Poisson loss of the corrected belief mass g * exp(r) against the true mass (the minimiser
    is the expected true mass given the features)."""
    x, valid = d["features"][idx], d["valid"][idx]
    r = net.residual(x, valid).clamp(-10.0, 10.0)
    g = x[..., 1].clamp_min(1e-6)
    pred = g * torch.exp(r)
    loss = pred - d["truth_gain"][idx] * (torch.log(g) + r)
    return (loss * valid).sum() / valid.sum().clamp_min(1)


def _q_loss(net: ViewScorer, d: dict[str, torch.Tensor], idx: np.ndarray) -> torch.Tensor:
    """Squared error of the chosen view's value Q(s, view) against the decision's return (in
    units of RETURN_SCALE): Monte-Carlo evaluation of the behaviour (planner, then learner)."""
    q = net.residual(d["features"][idx], d["valid"][idx])
    got = q.gather(1, d["choice"][idx, None])[:, 0]
    return F.mse_loss(got, d["ret"][idx] * RETURN_SCALE)


def _tensors(data: dict[str, np.ndarray], temperature: float) -> dict[str, torch.Tensor]:
    extra = {}
    if "ret" in data:
        extra = {
            "choice": torch.from_numpy(data["choice"].astype(np.int64)),
            "ret": torch.from_numpy(data["ret"].astype(np.float32)),
        }
    return {
        **extra,
        "features": torch.from_numpy(data["features"].astype(np.float32)),
        "valid": torch.from_numpy(data["valid"].astype(bool)),
        "label": torch.from_numpy(soft_labels(data["worth"], data["valid"], temperature)),
        "truth_gain": torch.from_numpy(data["truth_gain"].astype(np.float32)),
    }


def agreement(net: ViewScorer, data: dict[str, np.ndarray]) -> tuple[float, float]:
    """Fraction of decisions where the scorer's best candidate is the teacher's, and the mean
    share of the teacher's best true worth that the scorer's choice loses (its regret)."""
    if len(data["valid"]) == 0:
        return float("nan"), float("nan")
    with torch.inference_mode():
        x = torch.from_numpy(data["features"].astype(np.float32))
        pick = net(x, torch.from_numpy(data["valid"])).argmax(dim=1).numpy()
    worth = data["worth"]
    best = worth.max(axis=1)
    got = worth[np.arange(len(pick)), pick]
    regret = np.mean(1.0 - got / np.maximum(best, 1e-30))
    return float(np.mean(pick == np.argmax(worth, axis=1))), float(regret)


def _load_data(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def train_viewpolicy(
    config: ViewPolicyTrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    stop_after_iterations: int | None = None,
    model: Any = None,
) -> dict[str, Any]:
    """Train (or resume) the viewpoint scorer into ``out``; returns the final record.

    Args:
        config: the run.
        out: the run's folder (``data-<i>.npz``, ``checkpoints/``, ``viewpolicy.*``,
            ``scalars.csv``, ``tb/``).
        resume: continue from the newest complete checkpoint (same settings required).
        overwrite: delete a run in ``out`` and start afresh (else a run there is refused).
        progress: show a progress bar.
        stop_after_iterations: stop after this many iterations of this call (tests of resume).
        model: the belief model of the rollouts (None: the shipped one where ``belief='cnn'``).
    """
    out = Path(out)
    exists = prepare_run(out, resume=resume, overwrite=overwrite, outputs=OUTPUTS)
    if not exists:
        for old in out.glob("data-*.npz"):
            old.unlink()
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    net = ViewScorer(config.scorer)
    if config.objective == "critic":  # score = log(g e^r) - e log(d + 1) + const: skip fixed
        with torch.no_grad():
            net.skip.fill_(WORTH_SCALE)
        net.skip.requires_grad_(False)
    elif config.objective == "q":  # score = Q(s, view): constant at first, so the margin
        with torch.no_grad():  # picks the planner's view (the warm start from the planner)
            net.skip.fill_(0.0)
            net.w3.fill_(0.0)
        net.skip.requires_grad_(False)
    opt = torch.optim.Adam([p for p in net.parameters() if p.requires_grad], lr=config.lr)
    start, elapsed = 0, 0.0
    checkpoint = load_resumable(out, task=TASK) if exists else None
    if checkpoint is not None:
        check_resume_settings(out, checkpoint.meta["config"], asdict(config))
        net.load_state_dict(checkpoint.weights)
        load_optimizer_tensors(opt, checkpoint.state or {}, "opt")
        start = int(checkpoint.meta["iteration"])
        elapsed = float(checkpoint.meta["train_s"])
    if model is None and config.belief == "cnn":
        from aoisearch.policies.viewplan import load_belief_model

        model = load_belief_model(None)
    maps = training_maps(config)
    total = config.iterations + config.rl_iterations
    logger = RunLogger(out, resume_step=start if resume else None)
    record: dict[str, Any] = {}
    if checkpoint is not None:  # killed after its last checkpoint: the final weights are due
        record = {k: checkpoint.meta[k] for k in ("config", "iteration", "train_s", "last")}
    stop = total if stop_after_iterations is None else min(total, start + stop_after_iterations)
    for it in tqdm(range(start, stop), desc="viewpolicy", unit="iter", disable=not progress):
        t0 = time.perf_counter()
        rl = it >= config.iterations
        mode = "sample" if rl else ("planner" if it == 0 else "learner")
        if config.objective == "q":
            mode, rl = "explore", False
        new, coverage = rollout(config, maps, _params(net), it, mode, model)
        atomic_savez(out / f"data-{it}.npz", **new)
        saved = [_load_data(out / f"data-{j}.npz") for j in range(it + 1)]
        imitation = [d for j, d in enumerate(saved) if j < config.iterations]
        agree_new, regret_new = agreement(net, new)
        keys: tuple[str, ...] = ("features", "valid", "worth", "truth_gain")
        if config.objective == "q":
            keys = (*keys, "choice", "ret")
        merged = {k: np.concatenate([d[k] for d in imitation]) for k in keys}
        loss = _fit(net, opt, config, merged, new if rl else None, it)
        agree_after, regret_after = agreement(net, new)
        elapsed += time.perf_counter() - t0
        scalars = {
            "train/loss": loss, "train/agree_before": agree_new, "train/agree_after": agree_after,
            "train/regret_before": regret_new, "train/regret_after": regret_after,
            "rollout/aoi": coverage,
            "rollout/budget": config.budgets[it % len(config.budgets)],
            "train/decisions": len(merged["valid"]),
        }  # fmt: skip
        logger.log(it + 1, scalars)
        record = {
            "config": jsonable(asdict(config)), "iteration": it + 1, "train_s": round(elapsed, 1),
            "last": scalars,
        }  # fmt: skip
        meta = {
            "task": TASK, "step": it + 1, "network": asdict(config.scorer),
            "state_size": NUM_FEATURES, "map_side": 0,
            "num_actions": config.candidates.num_candidates, **record,
        }  # fmt: skip
        save_resumable(out, net.state_dict(), meta, optimizer_tensors(opt, "opt"))
    logger.close()
    if record and record["iteration"] == total:
        save_scorer(out / "viewpolicy", net, config.policy_config, record)
    return record


def _fit(
    net: ViewScorer, opt: torch.optim.Optimizer, config: ViewPolicyTrainConfig,
    merged: dict[str, np.ndarray], rl_data: dict[str, np.ndarray] | None, it: int,
) -> float:  # fmt: skip
    """Refit on the aggregated decisions (imitation), or one REINFORCE pass on ``rl_data``."""
    d = _tensors(merged, config.temperature)
    n = len(merged["valid"])
    rng = np.random.default_rng([config.seed, it])
    net.train()
    losses: list[float] = []
    losses_of = {"critic": _critic_loss, "imitate": _imitation_loss, "q": _q_loss}
    supervised = losses_of[config.objective]
    if rl_data is None:
        for _ in range(config.epochs):
            order = rng.permutation(n)
            for lo in range(0, n, config.batch_size):
                loss = supervised(net, d, order[lo : lo + config.batch_size])
                opt.zero_grad()
                loss.backward()
                opt.step()
                losses.append(float(loss.detach()))
        return float(np.mean(losses)) if losses else float("nan")
    ret = rl_data["ret"]
    adv = torch.from_numpy(((ret - ret.mean()) / (ret.std() + 1e-8)).astype(np.float32))
    x = torch.from_numpy(rl_data["features"].astype(np.float32))
    valid = torch.from_numpy(rl_data["valid"].astype(bool))
    act = torch.from_numpy(rl_data["choice"].astype(np.int64))
    order = rng.permutation(len(ret))
    for lo in range(0, len(ret), config.batch_size):
        idx = order[lo : lo + config.batch_size]
        logp = F.log_softmax(net(x[idx], valid[idx]) / config.rl_temperature, dim=1)
        pg = -(adv[idx] * logp.gather(1, act[idx, None])[:, 0]).mean()
        imit = supervised(net, d, rng.integers(0, n, size=len(idx))) if n else 0.0
        loss = pg + config.rl_imitation * imit
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return float(np.mean(losses)) if losses else float("nan")
