"""Train the belief network supervised: P(AoI) of the unimaged cells, the ground truth as label.

Splits (never the test maps of the reports):

- training maps: ``maps_per_preset`` maps of every generator preset from ``train_map_seed``, and
  the first ``mining_windows`` real training windows (:func:`mining_split`: the mining windows
  of ``selection="train"``, which overlap no test window, outside ``MINING_VAL_ROUNDS``);
- validation maps: ``val_maps_per_preset`` maps of every preset from ``val_map_seed`` and the
  training windows of ``MINING_VAL_ROUNDS`` (20 windows, four per stratum of 3-30 %): the
  epoch count and the planner's options are chosen on these;
- test maps (reports only): the ``paper`` maps of seed 0 and the ``mining`` windows — the test
  windows (and the ``mining-dense`` ones) are never trained or validated on.

The data are states of missions flown by truth-blind methods
(:mod:`aoisearch.training.belief_data`); the loss is the binary cross-entropy of the cell logits
against the truth in [0, 1], over the unimaged cells, each mining state's cells weighted by
``mining_weight``. Validation reports log-loss and AUROC per family (generated / mining) beside
greedy's local mean; the scored cells and the local mean are computed once per run
(:class:`EvalSet`), so an epoch's validation is one forward pass. A run is resumable: after
every epoch a checkpoint (weights, Adam's moments, the record) is committed atomically with
:func:`aoisearch.agents.checkpoint.save_resumable`, the data are cached in ``OUT/data.npz``, and
the batch order of epoch e is a pure function of (seed, e), so a killed run resumed with
``resume=True`` ends with the same weights as an uninterrupted one.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F  # noqa: N812
from tqdm.auto import tqdm

from aoisearch.agents.belief import (
    BeliefNet,
    BeliefNetConfig,
    cell_logits,
    load_belief,
    mining_gate,
    net_features,
    save_belief,
)
from aoisearch.agents.checkpoint import (
    check_resume_settings,
    jsonable,
    load_optimizer_tensors,
    load_resumable,
    optimizer_tensors,
    prepare_run,
    save_resumable,
)
from aoisearch.config import check_int, check_range
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.policies import viewplan_kernels
from aoisearch.scenario.io import atomic_savez
from aoisearch.training.belief_data import FAMILIES, QUANT, BeliefSamples, collect
from aoisearch.training.logger import RunLogger

GENERATOR_PRESETS = ("paper", "uniform", "clustered", "sparse", "clean")
MINING_VAL_ROUNDS = (4, 5, 6, 7)
"""Rounds of the real training windows (``meta["round"]``) that are the mining validation maps:
20 windows, four per stratum, stratified like the test windows. The other 32 (rounds 1-3 and
the partial rounds 8-12) are training maps."""
NEAR_CELLS = 15
"""Evaluation: unimaged cells within this many cells (3 footprints) of the imaged area."""


@dataclass(frozen=True, kw_only=True)
class BeliefTrainConfig:
    """Everything one belief training run uses."""

    presets: tuple[str, ...] = GENERATOR_PRESETS
    """Generator presets of the training and validation maps."""
    maps_per_preset: int = 6
    """Training maps per preset."""
    val_maps_per_preset: int = 2
    """Validation maps per preset."""
    train_map_seed: int = 1000
    """Base seed of the training maps (the test maps are seed 0)."""
    val_map_seed: int = 2000
    """Base seed of the validation maps."""
    mining_windows: int = 32
    """Real mining training windows (the first of :func:`mining_split` ``("train")``; 0: none)."""
    mining_seeds: int = 1
    """Missions per mining window and method."""
    mining_val_windows: int = 20
    """Mining validation windows (the first of :func:`mining_split` ``("val")``) flown for the
    validation states when ``mining_windows`` > 0."""
    mining_weight: float = 1.0
    """Loss weight of a mining state's cells relative to a generated state's."""
    methods: tuple[str, ...] = ("greedy", "viewplan-local", "lawnmower")
    """Truth-blind methods whose missions give the states."""
    mining_methods: tuple[str, ...] | None = None
    """Truth-blind methods flown over the mining windows (None: ``methods``). ``viewplan``
    here flies the belief of the weights shipped at the time (the states the planner asks the
    belief about)."""
    num_seeds: int = 1
    """Missions per map and method."""
    snapshots: int = 8
    """States per mission, at log-uniform random steps."""
    max_steps: int = 5000
    """The latest snapshot step."""
    min_step: int = 20
    """The earliest snapshot step."""
    network: BeliefNetConfig = field(default_factory=lambda: BeliefNetConfig(mining_expert=True))
    """The network's shape."""
    epochs: int = 10
    """Passes over the training states (with a mining expert: over those it does not predict)."""
    expert_epochs: int = 5
    """With ``network.mining_expert``: passes of the expert, initialised from the first U-Net
    after ``epochs``, over the training states the family cue gates to it (the first U-Net is
    then frozen); 0 without an expert. 5 was chosen on the validation missions (10 and 15 gave
    the planner less on the mining validation windows)."""
    expert_lr: float = 1e-3
    """Adam's learning rate for the mining expert."""
    init_trunk: str | None = None
    """Stem of saved belief weights whose (first) U-Net this run takes instead of training it:
    the run starts at the mining expert's epochs (e.g. an expert for the shipped weights)."""
    batch_size: int = 16
    """States per gradient step."""
    lr: float = 2e-3
    """Adam's learning rate."""
    seed: int = 0
    """Seeds the network's initialisation, the data and the batch order."""
    threads: int = 1
    """Torch CPU threads (1 keeps the run reproducible and the shared machine usable)."""

    def __post_init__(self) -> None:
        owner = "BeliefTrainConfig"
        object.__setattr__(self, "presets", tuple(self.presets))
        object.__setattr__(self, "methods", tuple(self.methods))
        if self.mining_methods is not None:
            object.__setattr__(self, "mining_methods", tuple(self.mining_methods))
            if not self.mining_methods:
                raise ConfigError(f"{owner}.mining_methods must name a method or be None; got ()")
        check_generator_presets(owner, self.presets)
        check_int(owner, "maps_per_preset", self.maps_per_preset, 1)
        check_int(owner, "val_maps_per_preset", self.val_maps_per_preset, 1)
        check_int(owner, "num_seeds", self.num_seeds, 1)
        check_int(owner, "mining_windows", self.mining_windows, 0)
        if self.mining_windows:
            check_int(owner, "mining_windows", self.mining_windows, 0, len(mining_split("train")))
        check_int(owner, "mining_seeds", self.mining_seeds, 1)
        check_int(owner, "mining_val_windows", self.mining_val_windows, 1, 20)
        check_range(owner, "mining_weight", self.mining_weight, 0.0, 100.0, low_open=True)
        check_int(owner, "snapshots", self.snapshots, 1)
        check_int(owner, "min_step", self.min_step, 1)
        check_int(owner, "max_steps", self.max_steps, self.min_step + 1)
        check_int(owner, "epochs", self.epochs, 1)
        check_int(owner, "expert_epochs", self.expert_epochs, 0)
        check_range(owner, "expert_lr", self.expert_lr, 0.0, 1.0, low_open=True)
        check_int(owner, "batch_size", self.batch_size, 1)
        check_range(owner, "lr", self.lr, 0.0, 1.0, low_open=True)
        check_int(owner, "seed", self.seed, 0)
        check_int(owner, "threads", self.threads, 1, 256)
        if isinstance(self.network, dict):
            object.__setattr__(self, "network", BeliefNetConfig(**self.network))
        if self.network.mining_expert != (self.expert_epochs > 0):
            raise ConfigError(
                f"{owner}: a mining expert (network.mining_expert="
                f"{self.network.mining_expert}) needs expert_epochs >= 1 and expert_epochs "
                f"needs one; got expert_epochs={self.expert_epochs}"
            )
        if self.init_trunk is not None and not self.expert_epochs:
            raise ConfigError(f"{owner}: init_trunk only starts a mining expert; set expert_epochs")
        if self.expert_epochs and not self.mining_windows:
            raise ConfigError(
                f"{owner}: the mining expert learns from mining windows; set mining_windows >= 1 "
                f"(got 0) or expert_epochs=0"
            )

    @property
    def total_epochs(self) -> int:
        """Epochs of the whole run (the first U-Net's, then the expert's)."""
        return self.epochs + self.expert_epochs


def mining_split(split: str, count: int | None = None) -> list[Any]:
    """The real mining windows of a split, never a test window.

    Args:
        split: ``"train"`` (the windows outside ``MINING_VAL_ROUNDS``, by rounds: 1-3, then the
            partial rounds 8-12) or ``"val"`` (the 20 windows of ``MINING_VAL_ROUNDS``, round
            by round, densest stratum first within each: validate planners and beliefs on these).
        count: the first this many windows of the split (default: all).
    """
    from aoisearch.scenario.mining import load_mining_maps

    if split not in ("train", "val"):
        raise ConfigError(f"mining_split: split must be 'train' or 'val'; got {split!r}")
    windows = load_mining_maps(selection="train")
    chosen = [m for m in windows if (m.meta["round"] in MINING_VAL_ROUNDS) == (split == "val")]
    return chosen[:count]


def check_generator_presets(owner: str, presets: tuple[str, ...]) -> None:
    """Training maps come from the generator presets only (the mining windows are test maps)."""
    unknown = sorted(set(presets) - set(GENERATOR_PRESETS))
    if unknown or not presets:
        raise ConfigError(
            f"{owner}.presets must be generator presets ({', '.join(GENERATOR_PRESETS)}; the "
            f"mining windows are test maps); got {presets}"
        )


def generated_maps(presets: tuple[str, ...], count: int, seed: int) -> list[Any]:
    """``count`` maps of every preset, generated from ``seed``."""
    from aoisearch.scenario import load_maps

    return [m for p in presets for m in load_maps(p, count=count, seed=seed)]


def split_maps(config: BeliefTrainConfig, split: str) -> list[Any]:
    """The generated training or validation maps of every preset."""
    count = config.maps_per_preset if split == "train" else config.val_maps_per_preset
    base = config.train_map_seed if split == "train" else config.val_map_seed
    return generated_maps(config.presets, count, base)


def make_samples(config: BeliefTrainConfig, split: str) -> BeliefSamples:
    """Fly the methods over the split's maps and photograph the missions."""
    seed = config.seed * 2 + (0 if split == "train" else 1)
    parts = [
        collect(
            split_maps(config, split), config.methods, num_seeds=config.num_seeds,
            snapshots=config.snapshots, max_steps=config.max_steps, min_step=config.min_step,
            seed=seed,
        )
    ]  # fmt: skip
    if config.mining_windows:
        count = config.mining_windows if split == "train" else config.mining_val_windows
        parts.append(
            collect(
                mining_split(split, count), config.mining_methods or config.methods,
                num_seeds=config.mining_seeds, snapshots=config.snapshots,
                max_steps=config.max_steps, min_step=config.min_step, seed=seed + 7919,
                family=FAMILIES.index("mining"),
            )
        )  # fmt: skip
    return BeliefSamples.concat(parts)


def _load_samples(path: Path) -> BeliefSamples:
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.setdefault("family", np.zeros(len(arrays["seen"]), dtype=np.int64))  # older caches
    return BeliefSamples(**arrays)


def _batch(samples: BeliefSamples, idx: np.ndarray, flips: np.ndarray) -> tuple:
    seen, known, truth = samples.seen[idx], samples.known[idx], samples.truth[idx]
    if flips[0]:
        seen, known, truth = seen[:, ::-1], known[:, ::-1], truth[:, ::-1]
    if flips[1]:
        seen, known, truth = seen[:, :, ::-1], known[:, :, ::-1], truth[:, :, ::-1]
    if flips[2]:
        seen, known, truth = (a.transpose(0, 2, 1) for a in (seen, known, truth))
    known_f = known.astype(np.float32) / QUANT
    label = torch.from_numpy(np.ascontiguousarray(truth, dtype=np.float32) / QUANT)
    mask = torch.from_numpy(~np.ascontiguousarray(seen)).float()
    return np.ascontiguousarray(seen), known_f, label, mask


def masked_bce(
    logits: torch.Tensor,
    label: torch.Tensor,
    mask: torch.Tensor,
    weight: torch.Tensor | None = None,
) -> torch.Tensor:
    """Weighted mean binary cross-entropy over the masked (unimaged) cells.

    Args:
        logits, label, mask: (N, H, W).
        weight: (N,) weight of each sample's cells (default: all 1).
    """
    loss = F.binary_cross_entropy_with_logits(logits, label, reduction="none")
    if weight is not None:
        mask = mask * weight[:, None, None]
    return (loss * mask).sum() / mask.sum().clamp_min(1e-6)


def auroc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney U, ties counted half)."""
    labels = labels.astype(bool)
    pos, neg = int(labels.sum()), int((~labels).sum())
    if pos == 0 or neg == 0:
        return float("nan")
    _, inverse, counts = np.unique(scores, return_inverse=True, return_counts=True)
    ends = np.cumsum(counts)
    ranks = (ends - (counts - 1) / 2.0)[inverse]  # average 1-based rank of each tie group
    return float((ranks[labels].sum() - pos * (pos + 1) / 2.0) / (pos * neg))


def local_estimate(
    samples: BeliefSamples, idx: np.ndarray, radius: int = 4, prior_count: float = 4.0
) -> np.ndarray:
    """Greedy's local-mean estimate of every cell of the listed samples (the baseline)."""
    seen = np.ascontiguousarray(samples.seen[idx])
    known = samples.known[idx].astype(np.float32) / QUANT
    n = len(idx)
    prior = np.zeros(n)
    from aoisearch.policies import greedy_kernels

    all_idx = np.arange(n)
    greedy_kernels.seen_means(all_idx, seen, known, prior)
    shape = seen.shape
    out = np.zeros(shape, np.float32)
    viewplan_kernels.refresh_local(
        all_idx, seen, known, radius, prior_count, prior, np.zeros(shape, np.float32), False,
        np.zeros(shape, bool), np.zeros(shape, np.float32), np.zeros(shape, np.float32),
        np.zeros(shape, np.float32), out,
    )  # fmt: skip
    return out


def gated_states(samples: BeliefSamples, net: BeliefNet, chunk: int = 64) -> np.ndarray:
    """(N,) bool: the samples the family cue sends to the mining expert (:func:`mining_gate`)."""
    out = np.zeros(len(samples), dtype=bool)
    for lo in range(0, len(samples), chunk):
        idx = np.arange(lo, min(lo + chunk, len(samples)))
        known = samples.known[idx].astype(np.float32) / QUANT
        out[idx] = mining_gate(net_features(net, samples.seen[idx], known)).numpy()
    return out


def near_mask(seen: np.ndarray) -> np.ndarray:
    """(N, H, W) the unimaged cells within NEAR_CELLS (Chebyshev) of an imaged cell."""
    s = torch.from_numpy(np.ascontiguousarray(seen, dtype=np.float32))[:, None]
    k = 2 * NEAR_CELLS + 1  # a box maximum is separable: rows, then columns
    rows = F.max_pool2d(s, (k, 1), stride=1, padding=(NEAR_CELLS, 0))
    near = F.max_pool2d(rows, (1, k), stride=1, padding=(0, NEAR_CELLS))[:, 0].numpy()
    return (near > 0) & ~seen


@dataclass
class EvalSet:
    """Validation states with what does not depend on the network computed once."""

    samples: BeliefSamples
    masks: list[np.ndarray]  # per chunk: (n, H, W) bool scored cells
    local: np.ndarray  # (cells,) float32 greedy's local mean on the scored cells
    soft: np.ndarray  # (cells,) float32 truth in [0, 1]
    family: np.ndarray  # (cells,) int64 family of each scored cell's sample
    chunk: int

    @classmethod
    def prepare(cls, samples: BeliefSamples, chunk: int = 16) -> EvalSet:
        """Score mask, labels and local mean of every chunk of ``samples``."""
        masks, local, soft, family = [], [], [], []
        for lo in range(0, len(samples), chunk):
            idx = np.arange(lo, min(lo + chunk, len(samples)))
            mask = near_mask(samples.seen[idx])
            masks.append(mask)
            local.append(local_estimate(samples, idx)[mask])
            soft.append((samples.truth[idx].astype(np.float32) / QUANT)[mask])
            family.append(np.broadcast_to(samples.family[idx, None, None], mask.shape)[mask])
        return cls(
            samples, masks, np.concatenate(local), np.concatenate(soft),
            np.concatenate(family).astype(np.int64), chunk,
        )  # fmt: skip


def _logloss(p: np.ndarray, t: np.ndarray) -> float:
    p = np.clip(p.astype(np.float64), 1e-4, 1 - 1e-4)
    return float(-np.mean(t * np.log(p) + (1 - t) * np.log(1 - p)))


def _scores(prefix: str, pb: np.ndarray, pl: np.ndarray, t: np.ndarray) -> dict[str, float]:
    y = t > 0.5
    return {
        f"{prefix}cells": float(y.size),
        f"{prefix}belief_logloss": _logloss(pb, t),
        f"{prefix}local_logloss": _logloss(pl, t),
        f"{prefix}belief_auroc": auroc(pb, y),
        f"{prefix}local_auroc": auroc(pl, y),
    }


def evaluate_belief(
    net: BeliefNet, samples: BeliefSamples | EvalSet, *, chunk: int = 16
) -> dict[str, float]:
    """Log-loss and AUROC (label: truth > 0.5) of the belief and of greedy's local mean, on the
    unimaged cells within NEAR_CELLS of the imaged area: over all states, and per family
    (``generated_*``, ``mining_*``) when the states hold both."""
    prepared = samples if isinstance(samples, EvalSet) else EvalSet.prepare(samples, chunk)
    states = prepared.samples
    net.eval()
    scores = []
    with torch.inference_mode():
        for k, lo in enumerate(range(0, len(states), prepared.chunk)):
            idx = np.arange(lo, min(lo + prepared.chunk, len(states)))
            seen = states.seen[idx]
            known = states.known[idx].astype(np.float32) / QUANT
            x = net_features(net, seen, known)
            prob = torch.sigmoid(cell_logits(net, x, seen.shape[1], seen.shape[2])).numpy()
            scores.append(prob[prepared.masks[k]])
    pb = np.concatenate(scores)
    out = _scores("", pb, prepared.local, prepared.soft)
    present = np.unique(prepared.family)
    if present.size > 1:
        for f in present:
            sel = prepared.family == f
            out.update(_scores(f"{FAMILIES[f]}_", pb[sel], prepared.local[sel], prepared.soft[sel]))
    return out


TASK = "belief"
OUTPUTS = ("belief", "data.npz", "val.npz", "scalars.csv", "tb")
"""What a run writes besides its checkpoints (``prepare_run`` guards and clears them)."""


RECORD_KEYS = ("config", "epoch", "train_s", "data_s", "val", "train_states", "val_states")
TRUNK_KEYS = ("config", "epoch", "train_s", "data_s", "val", "train_states", "val_states")
"""What a run on given weights (``init_trunk``) keeps of their record, as ``record["trunk"]``."""
"""What :func:`train_belief` returns; every checkpoint's meta carries them too."""


def train_belief(
    config: BeliefTrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    stop_after_epochs: int | None = None,
) -> dict[str, Any]:
    """Train (or resume) a belief network into ``out``; returns the final record.

    Args:
        config: the run.
        out: the run's folder (``data.npz``, ``checkpoints/``, ``belief.*``, ``scalars.csv``,
            ``tb/``).
        resume: continue from the newest complete checkpoint (same settings required).
        overwrite: delete a run in ``out`` and start afresh (else a run there is refused).
        progress: show progress bars.
        stop_after_epochs: stop after this many epochs of this call (for tests of resume).
    """
    out = Path(out)
    exists = prepare_run(out, resume=resume, overwrite=overwrite, outputs=OUTPUTS)
    torch.set_num_threads(config.threads)
    t0 = time.perf_counter()
    data_path = out / "data.npz"
    out.mkdir(parents=True, exist_ok=True)
    if exists and data_path.exists() and (out / "val.npz").exists():
        train = _load_samples(data_path)
        val = _load_samples(out / "val.npz")
    else:
        train = make_samples(config, "train")
        val = make_samples(config, "val")
        atomic_savez(out / "val.npz", **val.arrays())
        atomic_savez(data_path, **train.arrays())
    data_s = time.perf_counter() - t0
    val_set = EvalSet.prepare(val)
    weights = np.where(train.family == FAMILIES.index("mining"), config.mining_weight, 1.0)
    torch.manual_seed(config.seed)
    net = BeliefNet(config.network)
    trunk = [p for name, p in net.named_parameters() if not name.startswith("expert.")]
    opt = torch.optim.Adam(trunk, lr=config.lr)
    opt_expert = (
        torch.optim.Adam(net.expert.parameters(), lr=config.expert_lr)
        if net.expert is not None
        else None
    )
    # each U-Net learns from the states it will predict
    gated = gated_states(train, net) if net.expert is not None else np.zeros(len(train), bool)
    stages = (np.flatnonzero(~gated), np.flatnonzero(gated))
    steps = [-(-len(s) // config.batch_size) for s in stages]

    def step_after(epochs_done: int) -> int:
        first = min(epochs_done, config.epochs)
        return first * steps[0] + (epochs_done - first) * steps[1]

    start = 0
    trunk_record: dict[str, Any] = {}
    if config.init_trunk is not None:  # the first U-Net comes trained
        given, given_doc = load_belief(config.init_trunk)
        trunk_record = {"trunk": {k: given_doc[k] for k in TRUNK_KEYS if k in given_doc}}
        trunk_state = {k: v for k, v in given.state_dict().items() if not k.startswith("expert.")}
        try:
            net.load_state_dict({**net.state_dict(), **trunk_state})
        except RuntimeError as exc:
            raise CheckpointError(
                f"init_trunk {config.init_trunk!r} does not fit the network {config.network}: {exc}"
            ) from exc
        start = config.epochs
    elapsed = 0.0
    checkpoint = load_resumable(out, task=TASK) if exists else None
    if checkpoint is not None:
        check_resume_settings(out, checkpoint.meta["config"], asdict(config))
        net.load_state_dict(checkpoint.weights)
        load_optimizer_tensors(opt, checkpoint.state or {}, "opt")
        if opt_expert is not None:
            load_optimizer_tensors(opt_expert, checkpoint.state or {}, "opt_expert")
        start = int(checkpoint.meta["epoch"])
        elapsed = float(checkpoint.meta["train_s"])
    n = len(train)
    logger = RunLogger(out, resume_step=step_after(start) if resume else None)
    # killed after its last checkpoint: the record (and so the final weights) come from it
    keys = (*RECORD_KEYS, *trunk_record)
    record = {k: checkpoint.meta[k] for k in keys} if checkpoint is not None else {}
    total_epochs = config.total_epochs
    epochs = range(start, total_epochs)
    if stop_after_epochs is not None:
        epochs = range(start, min(total_epochs, start + stop_after_epochs))
    for epoch in tqdm(epochs, desc="belief", unit="epoch", disable=not progress):
        t_epoch = time.perf_counter()
        stage = 0 if epoch < config.epochs else 1
        if stage == 1 and epoch == config.epochs and net.expert is not None:
            net.expert.load_state_dict(
                {k: v for k, v in net.state_dict().items() if not k.startswith("expert.")}
            )
        optimizer = opt if stage == 0 else opt_expert
        assert optimizer is not None
        states = stages[stage]
        rng = np.random.default_rng([config.seed, epoch])
        order = states[rng.permutation(len(states))]
        net.train()
        total = 0.0
        steps_per_epoch = steps[stage]
        for k in range(steps_per_epoch):
            idx = np.sort(order[k * config.batch_size : (k + 1) * config.batch_size])
            seen, known, label, mask = _batch(train, idx, rng.integers(0, 2, size=3))
            logits = cell_logits(net, net_features(net, seen, known), *seen.shape[1:])
            loss = masked_bce(logits, label, mask, torch.from_numpy(weights[idx]).float())
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += float(loss.detach())
        metrics = evaluate_belief(net, val_set)
        elapsed += time.perf_counter() - t_epoch
        step = step_after(epoch + 1)
        logger.log(
            step,
            {
                "train/loss": total / max(steps_per_epoch, 1),
                **{f"val/{k}": v for k, v in metrics.items()},
            },
        )
        finite = {k: v if math.isfinite(v) else None for k, v in metrics.items()}
        record = {
            "config": jsonable(asdict(config)), "epoch": epoch + 1,
            "train_s": round(elapsed, 1), "data_s": round(data_s, 1), "val": finite,
            "train_states": n, "val_states": len(val), **trunk_record,
        }  # fmt: skip
        meta = {
            "task": TASK, "step": step, "network": asdict(config.network),
            "state_size": config.network.num_inputs, "map_side": config.network.pool,
            "num_actions": 1,
            **record,
        }  # fmt: skip
        state = optimizer_tensors(opt, "opt")
        if opt_expert is not None:
            state.update(optimizer_tensors(opt_expert, "opt_expert"))
        save_resumable(out, net.state_dict(), meta, state)
    logger.close()
    if record and record["epoch"] == total_epochs:
        save_belief(out / "belief", net, record)
    return record
