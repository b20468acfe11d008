"""``aoisearch train viewpolicy``: the viewpoint scorer of the ``viewpolicy`` method."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from aoisearch.cli.train_options import OVERWRITE, PROGRESS, RESUME


def viewpolicy(
    out: Annotated[Path, typer.Option("--out", help="Run folder: data, checkpoints, weights.")],
    iterations: Annotated[
        int, typer.Option("--iterations", help="Iterations (the first flies the planner).")
    ] = 6,
    rl_iterations: Annotated[
        int,
        typer.Option("--rl-iterations", help="REINFORCE after DAgger ('critic', 'imitate')."),
    ] = 0,
    objective: Annotated[
        str,
        typer.Option(
            "--objective",
            help="'q': each view's return (RL on macro-actions, from the planner); 'critic': "
            "the true footprint mass; 'imitate': the privileged teacher's choice.",
        ),
    ] = "q",
    num_seeds: Annotated[int, typer.Option("--num-seeds", help="Missions per map.")] = 2,
    maps_per_preset: Annotated[
        int, typer.Option("--maps-per-preset", help="Training maps of every generator preset.")
    ] = 4,
    budgets: Annotated[
        str, typer.Option("--budgets", help="Rollout budgets, one per iteration in turn.")
    ] = "2000,6000",
    belief: Annotated[
        str, typer.Option("--belief", help="Belief of the rollouts: 'cnn' (shipped) or 'local'.")
    ] = "cnn",
    seed: Annotated[int, typer.Option("--seed", help="Seed of init, missions, batches.")] = 0,
    threads: Annotated[int, typer.Option("--threads", help="Torch CPU threads.")] = 1,
    resume: bool = RESUME,
    overwrite: bool = OVERWRITE,
    progress: bool = PROGRESS,
) -> None:
    """Train the viewpoint scorer of `viewpolicy` on generated training maps of every preset.

    Objective 'q' (the default): the first iteration flies the view planner with some
    exploration, later ones the learner; each decision's return (the AoI AUC gained to the end,
    read from the truth: training only) is fitted as the value of the view chosen, and the
    policy flies to the best value (the planner's view unless another beats it by the margin).
    'critic'/'imitate': DAgger on a privileged teacher's per-view labels.
    Writes OUT/viewpolicy.safetensors and OUT/viewpolicy.json (copy both to weights/ to ship
    them), the checkpoints OUT/checkpoints/, OUT/scalars.csv and TensorBoard logs in OUT/tb.
    """
    from aoisearch.errors import ConfigError
    from aoisearch.experiments.budgets import parse_budgets
    from aoisearch.training.viewpolicy_train import ViewPolicyTrainConfig, train_viewpolicy

    try:
        rollout_budgets = parse_budgets(budgets)
    except ConfigError as exc:  # the same rule as `evaluate --steps`, named for this option
        raise ConfigError(f"--budgets: {exc}".replace("--steps ", "")) from exc
    config = ViewPolicyTrainConfig(
        iterations=iterations, rl_iterations=rl_iterations, objective=objective,
        num_seeds=num_seeds, maps_per_preset=maps_per_preset,
        budgets=rollout_budgets, belief=belief, seed=seed, threads=threads,
    )  # fmt: skip
    record = train_viewpolicy(config, out, resume=resume, overwrite=overwrite, progress=progress)
    typer.echo(json.dumps({"out": str(out), **{k: record[k] for k in ("iteration", "last")}}))
