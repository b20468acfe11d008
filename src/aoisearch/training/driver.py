"""The training driver shared by both sub-policies: rounds, logs, evaluation, checkpoints, resume.

Training runs in *rounds* of ``RunConfig.round_steps`` environment steps. A round starts every
mission afresh from a seed derived from the run's seed and the round's index, and ends with an
evaluation on held-out maps and a checkpoint (``OUT/checkpoints/step-N/``, with the full training
state, committed as one unit: :func:`~aoisearch.agents.checkpoint.save_resumable`). Because a
round boundary holds no environment state, a run killed at any point (even inside a checkpoint
write) and resumed with ``--resume`` restarts from its newest complete checkpoint and gives the
same final weights, bit for bit, as an uninterrupted run with the same seed (on the same machine
and thread count: float results of CPU kernels may differ across CPUs). An ``OUT`` that holds a
run is never overwritten silently: it needs ``resume`` or ``overwrite``, and a resume refuses
settings that differ from the checkpoint's (seed, maps, periods, configuration) or ``steps``
below the checkpoint's step. A run that made no update refuses to write final weights (its
``learning_starts`` was not reached). The final weights (no training state) go to
``OUT/<task>.safetensors`` + ``OUT/<task>.json``; the scalars to ``OUT/tb`` and
``OUT/scalars.csv``; the training curve to ``OUT/training_curve.png``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from torch import Tensor
from tqdm.auto import tqdm

from aoisearch.agents.checkpoint import (
    Checkpoint,
    check_resume_settings,
    load_resumable,
    paths,
    prepare_run,
    save_checkpoint,
    save_resumable,
)
from aoisearch.config import check_int
from aoisearch.errors import ConfigError
from aoisearch.sim.world import MapLike
from aoisearch.training.collectors import VectorCollector
from aoisearch.training.logger import RunLogger

#: RunConfig fields that do not change a run's result (a resume may change them).
FREE_RUN_FIELDS = ("steps", "progress")


@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """What to train on, for how long, and how often to evaluate and checkpoint."""

    steps: int = 1_000_000
    """Environment steps (summed over all missions) to train for."""
    seed: int = 0
    """Seed of the network initialisation, exploration and the missions."""
    maps: str = "paper"
    """Training maps: a scenario preset name or a folder of .npz maps."""
    num_maps: int = 35
    """Maps to generate from a preset (the paper trains on 35); folders: at most this many."""
    maps_seed: int = 1000
    """Seed of the generated training maps (the 20 test maps of 'paper' use seed 0)."""
    eval_maps: str = "paper"
    """Held-out maps for the periodic evaluation (preset or folder)."""
    num_eval_maps: int = 5
    """Held-out maps to generate or load."""
    eval_maps_seed: int = 2000
    """Seed of the generated held-out maps (distinct from training and test maps)."""
    round_steps: int = 100_000
    """Environment steps per round: evaluation and checkpoint period."""
    eval_episodes: int = 64
    """Episodes per periodic evaluation."""
    log_every: int = 10_000
    """Environment steps between two logged points of the training scalars."""
    progress: bool = True
    """Show a progress bar."""

    def __post_init__(self) -> None:
        owner = "RunConfig"
        check_int(owner, "steps", self.steps, 1)
        check_int(owner, "seed", self.seed, 0, 2**31 - 1)
        check_int(owner, "num_maps", self.num_maps, 1)
        check_int(owner, "maps_seed", self.maps_seed, 0)
        check_int(owner, "num_eval_maps", self.num_eval_maps, 1)
        check_int(owner, "eval_maps_seed", self.eval_maps_seed, 0)
        check_int(owner, "round_steps", self.round_steps, 1)
        check_int(owner, "eval_episodes", self.eval_episodes, 1)
        check_int(owner, "log_every", self.log_every, 1)


class Trainer(Protocol):
    """What the driver needs from an algorithm's trainer."""

    task: str
    algorithm: str
    env_steps: int

    @property
    def num_envs(self) -> int: ...
    def begin_round(self, seed: int) -> None: ...
    def step(self) -> dict[str, float]: ...
    def evaluate(self) -> dict[str, float]: ...
    def weights(self) -> dict[str, Tensor]: ...
    def meta(self) -> dict[str, Any]: ...
    def train_state(self) -> dict[str, Tensor]: ...
    def load(self, checkpoint: Checkpoint) -> None: ...

    # optional: ``num_updates`` (int; 0 at the end refuses to write final weights) and
    # ``first_update_step`` (env steps before the first update, e.g. ``learning_starts``)

    @property
    def collector(self) -> VectorCollector: ...


def load_run_maps(run: RunConfig) -> tuple[list[MapLike], list[MapLike]]:
    """(training maps, held-out maps) of a run."""
    from aoisearch.scenario import load_maps

    def get(source: str, count: int, seed: int) -> list[MapLike]:
        maps: list[MapLike]  # AoiMap satisfies MapLike; the annotation lets list() say so
        if Path(source).is_dir():
            maps = list(load_maps(source))
            return maps[:count]
        maps = list(load_maps(source, count=count, seed=seed))
        return maps

    train = get(run.maps, run.num_maps, run.maps_seed)
    held_out = get(run.eval_maps, run.num_eval_maps, run.eval_maps_seed)
    return train, held_out


def round_seed(seed: int, index: int) -> int:
    """The missions' seed of round ``index``."""
    return int(np.random.SeedSequence([seed, index, 0x51A7]).generate_state(1)[0])


class _Running:
    """Running means of the per-step diagnostics between two log points."""

    def __init__(self) -> None:
        self.sums: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def add(self, values: dict[str, float]) -> None:
        for k, v in values.items():
            self.sums[k] = self.sums.get(k, 0.0) + v
            self.counts[k] = self.counts.get(k, 0) + 1

    def drain(self) -> dict[str, float]:
        out = {k: self.sums[k] / self.counts[k] for k in self.sums}
        self.__init__()  # type: ignore[misc]
        return out


def run_training(
    trainer: Trainer,
    run: RunConfig,
    out: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    on_round_end: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Train ``trainer`` for ``run.steps`` environment steps (see the module docstring).

    Args:
        trainer: the algorithm's trainer.
        run: steps, seeds, maps, periods.
        out: the run's folder.
        resume: continue from the newest complete checkpoint of ``OUT`` if any (else start
            afresh).
        overwrite: delete the run held in ``OUT`` (checkpoints, final weights, logs) first.
        on_round_end: called with the number of env steps after each checkpoint (tests use it
            to simulate a kill).

    Returns:
        A summary: steps, wall time, steps/s, final evaluation, checkpoint paths.

    Raises:
        ConfigError: ``OUT`` holds a run and neither ``resume`` nor ``overwrite`` is given; a
            resume with other settings or fewer steps than its checkpoint; steps too few for
            the trainer to make one update.
    """
    out = Path(out)
    if resume and overwrite:
        raise ConfigError("--resume and --overwrite exclude each other: choose one")
    _check_learning_starts(trainer, run)
    outputs = (trainer.task, "scalars.csv", "tb", "training_curve.png")
    prepare_run(out, resume=resume, overwrite=overwrite, outputs=outputs)
    out.mkdir(parents=True, exist_ok=True)
    meta = trainer.meta()
    start_round, history = 0, []
    evaluation: dict[str, float] = {}
    ckpt = None
    if resume:
        ckpt = load_resumable(
            out, task=trainer.task, state_size=meta["state_size"],
            map_side=meta["map_side"], num_actions=meta["num_actions"],
        )  # fmt: skip
    resumed = ckpt is not None
    if ckpt is not None:
        saved_run = {k: v for k, v in ckpt.meta.get("run", {}).items() if k not in FREE_RUN_FIELDS}
        current_run = {k: v for k, v in run.__dict__.items() if k not in FREE_RUN_FIELDS}
        check_resume_settings(
            out,
            {"run": saved_run, "network": ckpt.meta["network"], "config": ckpt.meta["config"]},
            {"run": current_run, "network": meta["network"], "config": meta["config"]},
        )
        if run.steps < ckpt.step:
            raise ConfigError(
                f"cannot resume {str(out)!r} with --steps {run.steps}: its checkpoint is at step "
                f"{ckpt.step}; pass --steps {ckpt.step} or more (or --overwrite to start afresh)"
            )
        trainer.load(ckpt)
        start_round, history = int(ckpt.meta["round"]) + 1, list(ckpt.meta["history"])
        evaluation = dict(ckpt.meta.get("metrics", {}))
    logger = RunLogger(out, resume_step=trainer.env_steps if resumed else None)
    running = _Running()
    bar = tqdm(
        total=run.steps, initial=trainer.env_steps, unit="step", unit_scale=True,
        desc=f"train {trainer.task}", disable=not run.progress, dynamic_ncols=True,
        mininterval=1.0,
    )  # fmt: skip
    t0, steps0 = time.perf_counter(), trainer.env_steps
    next_log = (trainer.env_steps // run.log_every + 1) * run.log_every
    index = start_round
    while trainer.env_steps < run.steps:
        trainer.begin_round(round_seed(run.seed, index))
        # absolute boundaries (a resumed run meets the same ones); always at least one step
        round_end = max(min((index + 1) * run.round_steps, run.steps), trainer.env_steps + 1)
        while trainer.env_steps < round_end:
            running.add(trainer.step())
            bar.update(trainer.num_envs)
            if trainer.env_steps >= next_log or trainer.env_steps >= round_end:
                next_log = (trainer.env_steps // run.log_every + 1) * run.log_every
                scalars = _train_scalars(running, trainer)
                logger.log(trainer.env_steps, scalars)
                elapsed = max(time.perf_counter() - t0, 1e-9)
                bar.set_postfix(
                    {k.split("/")[-1]: f"{v:.3g}" for k, v in scalars.items() if "time" not in k}
                    | {"steps/s": f"{(trainer.env_steps - steps0) / elapsed:.0f}"},
                    refresh=False,
                )
        evaluation = trainer.evaluate()
        logger.log(trainer.env_steps, {f"eval/{k}": v for k, v in evaluation.items()})
        history.append({"step": trainer.env_steps, **evaluation})
        save_resumable(
            out, trainer.weights(),
            {**meta, "step": trainer.env_steps, "round": index, "metrics": evaluation,
             "history": history, "run": run.__dict__},
            trainer.train_state(),
        )  # fmt: skip
        logger.flush()
        index += 1
        if on_round_end is not None:
            on_round_end(trainer.env_steps)
    bar.close()
    logger.close()
    wall = time.perf_counter() - t0
    updates = getattr(trainer, "num_updates", None)
    if updates == 0:
        raise ConfigError(
            f"the run in {str(out)!r} made no update in {trainer.env_steps} steps, so it has no "
            "trained weights to write (its checkpoints are kept): raise --steps above the "
            f"trainer's learning_starts{_learning_starts_text(trainer)}, or lower learning_starts "
            "in the preset"
        )
    final = out / trainer.task
    save_checkpoint(
        final, trainer.weights(),
        {**meta, "step": trainer.env_steps, "metrics": evaluation, "history": history,
         "run": run.__dict__, "train_seconds": wall},
    )  # fmt: skip
    try:
        from aoisearch.training.plots import plot_training_curves

        plot_training_curves({trainer.algorithm: out}, out / "training_curve.png", trainer.task)
    except Exception as exc:  # a plot must never lose a finished training
        print(f"warning: training curve not drawn: {exc}")
    return {
        "steps": trainer.env_steps,
        "seconds": wall,
        "steps_per_second": (trainer.env_steps - steps0) / max(wall, 1e-9),
        "evaluation": evaluation,
        "weights": str(paths(final)[0]),
        "resumed": resumed,
    }


def _learning_starts_text(trainer: Trainer) -> str:
    starts = getattr(trainer, "first_update_step", None)
    return "" if starts is None else f" ({starts} steps)"


def _check_learning_starts(trainer: Trainer, run: RunConfig) -> None:
    """Refuse at once a run whose steps cannot reach the trainer's first update."""
    starts = getattr(trainer, "first_update_step", None)
    if starts is not None and run.steps <= starts:
        raise ConfigError(
            f"--steps {run.steps} is not above learning_starts = {starts}: the run would make no "
            f"update and write untrained weights; pass --steps above {starts} or lower "
            "learning_starts in the preset"
        )


def _train_scalars(running: _Running, trainer: Trainer) -> dict[str, float]:
    scalars = {f"train/{k}": v for k, v in running.drain().items()}
    scalars.update({f"train/{k}": v for k, v in trainer.collector.stats.drain().items()})
    return scalars
