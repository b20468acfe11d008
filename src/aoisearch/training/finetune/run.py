"""Held-out evaluation and the driver of the joint fine-tuning inside full missions.

:func:`evaluate_adaptive` flies the ``adaptive`` method with a weights folder on maps x seeds
held-out missions (the evaluation harness's missions and seeds, so its numbers equal
``aoisearch evaluate --methods adaptive``). :func:`finetune_missions` is ``aoisearch train
mission``: held-out evaluation of the starting weights, training with a
:class:`~aoisearch.training.finetune.trainer.MissionTrainer` under
:func:`~aoisearch.training.driver.run_training`, ``OUT/navigate.*`` and ``OUT/exploit.*`` (loadable
by ``make_policy("adaptive", weights=OUT)``), evaluation of those, ``OUT/mission_report.json``.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from aoisearch.agents.checkpoint import paths, prepare_run, save_checkpoint
from aoisearch.config import check_int
from aoisearch.experiments.runner import mission_seeds
from aoisearch.fileio import atomic_write_text
from aoisearch.policies.adaptive import AdaptiveConfig
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.world import MapLike
from aoisearch.training.driver import RunConfig, run_training
from aoisearch.training.finetune.config import TASKS, ControllerFactory, MissionTrainConfig
from aoisearch.training.finetune.trainer import MissionTrainer


def evaluate_adaptive(
    weights: str | Path,
    adaptive: AdaptiveConfig,
    maps: Sequence[MapLike],
    *,
    num_seeds: int = 5,
    budget_steps: int = 18_000,
    seed: int = 0,
    progress: bool = False,
) -> dict[str, Any]:
    """Fly ``make_policy("adaptive", weights=..., **adaptive)`` on maps x seeds missions.

    The missions are the harness's (map i, seed j) with its seeds, so the numbers equal
    ``aoisearch evaluate --methods adaptive`` on the same maps. Returns the mean and standard
    deviation of AoI coverage, flown coverage and imaged area at the end of the missions.
    """
    from aoisearch.policies import make_policy

    options = {f.name: getattr(adaptive, f.name) for f in dataclasses.fields(adaptive)}
    policy = make_policy("adaptive", **{**options, "weights": str(weights)})
    n = len(maps) * num_seeds
    map_of, seed_of = np.divmod(np.arange(n, dtype=np.int64), num_seeds)
    world = World(list(maps), n, WorldConfig(budget_steps=budget_steps, record_history=False))
    world.reset(mission_seeds(seed, map_of, seed_of), map_of)
    policy.reset(world)
    with tqdm(total=budget_steps, desc=f"evaluate {Path(weights).name}", disable=not progress,
              unit="step", mininterval=1.0, dynamic_ncols=True) as bar:  # fmt: skip
        while not world.done.all():
            world.step(policy.act(world))
            bar.update(1)
    out: dict[str, Any] = {"missions": n, "maps": len(maps), "seeds": num_seeds,
                           "budget_steps": budget_steps, "weights": str(weights)}  # fmt: skip
    for name in ("aoi_coverage", "flown_coverage", "imaged_area"):
        values = getattr(world, name)
        out[name] = {"mean": float(values.mean()), "std": float(values.std())}
    return out


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=True) + "\n")


def finetune_missions(
    config: MissionTrainConfig,
    maps: Sequence[MapLike],
    eval_maps: Sequence[MapLike],
    out: str | Path,
    *,
    episodes: int = 100,
    seed: int = 0,
    resume: bool = False,
    overwrite: bool = False,
    eval_seeds: int = 5,
    progress: bool = True,
    on_round_end: Callable[[int], None] | None = None,
    controller_factory: ControllerFactory | None = None,
) -> dict[str, Any]:
    """Evaluate, fine-tune in ``episodes`` full missions, write both policies, evaluate again.

    Writes ``OUT/navigate.*`` and ``OUT/exploit.*`` (the starting checkpoints' JSON plus a
    ``finetune`` entry: config, history, counts), ``OUT/checkpoints/step-N/`` (resume),
    ``OUT/mission.*`` (both networks in one file), the logs of :func:`run_training` and
    ``OUT/mission_report.json`` (held-out AoI / flown coverage before and after). Returns the
    report.
    """
    out = Path(out)
    check_int("finetune_missions", "eval_seeds", eval_seeds, 1, 100_000)
    # before the held-out evaluation: refuse (or clear) a run held in OUT at once
    outputs = (*TASKS, "mission", "mission_report.json", "eval_before.json")
    prepare_run(out, resume=resume, overwrite=overwrite, outputs=outputs)
    out.mkdir(parents=True, exist_ok=True)
    trainer = MissionTrainer(
        config, maps, episodes=episodes, seed=seed, controller_factory=controller_factory
    )
    evaluate = dict(adaptive=config.adaptive, maps=eval_maps, num_seeds=eval_seeds,
                    budget_steps=config.budget_steps, progress=progress)  # fmt: skip
    cached, source = out / "eval_before.json", str(config.source_weights)
    B, T = config.num_missions, config.budget_steps
    before = json.loads(cached.read_text()) if resume and cached.is_file() else None
    expect = {"weights": source, "missions": len(eval_maps) * eval_seeds, "budget_steps": T}
    if before is None or any(before.get(k) != v for k, v in expect.items()):
        before = evaluate_adaptive(source, **evaluate)  # type: ignore[arg-type]
        _write_json(cached, before)
    run = RunConfig(
        steps=episodes * T, seed=seed, round_steps=B * T, log_every=B * min(T, 1_000),
        num_maps=len(maps), num_eval_maps=len(eval_maps), eval_episodes=eval_seeds,
        progress=progress,
    )  # fmt: skip
    with warnings.catch_warnings():  # run_training's own curve has no panel for this task
        warnings.filterwarnings("ignore", "No artists with labels", UserWarning)
        summary = run_training(
            trainer, run, out, resume=resume, overwrite=overwrite, on_round_end=on_round_end
        )
    history = json.loads((out / f"{trainer.task}.json").read_text())["history"]
    counts = {"navigate": (trainer.nav_transitions, trainer.ddqn.num_updates),
              "exploit": (trainer.exp_transitions, trainer.a2c.num_updates)}  # fmt: skip
    nets = {"navigate": trainer.ddqn.online, "exploit": trainer.a2c.model}
    for task, net in nets.items():
        meta = {k: v for k, v in trainer.sources[task].items()
                if k not in ("format", "version", "has_state")}  # fmt: skip
        meta["step"] = int(meta["step"]) + counts[task][0]
        meta["finetune"] = {
            "source": source, "episodes": episodes, "transitions": counts[task][0],
            "updates": counts[task][1], "config": trainer.meta()["config"], "history": history,
            "train_seconds": summary["seconds"],
        }  # fmt: skip
        save_checkpoint(out / task, dict(net.state_dict()), meta)
    try:
        from aoisearch.training.plots import plot_training_curves

        tags = ("eval/aoi_coverage", "eval/flown_coverage")
        plot_training_curves({"mission": out}, out / "training_curve.png", "mission", tags)
    except Exception as exc:  # a plot must never lose a finished training
        print(f"warning: training curve not drawn: {exc}")
    after = evaluate_adaptive(out, **evaluate)  # type: ignore[arg-type]
    report = {
        "episodes": episodes, "budget_steps": T, "num_missions": B, "seed": seed,
        "train_seconds": summary["seconds"], "resumed": summary["resumed"],
        "transitions": {t: c[0] for t, c in counts.items()},
        "updates": {t: c[1] for t, c in counts.items()},
        "held_out": {"before": before, "after": after}, "history": history,
        "weights": {t: str(paths(out / t)[0]) for t in TASKS},
    }  # fmt: skip
    _write_json(out / "mission_report.json", report)
    return report
