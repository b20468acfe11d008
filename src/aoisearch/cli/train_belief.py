"""``aoisearch train belief``: the supervised belief network of the ``viewplan`` method."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from aoisearch.cli.train_options import OVERWRITE, PROGRESS, RESUME


def belief(
    out: Annotated[Path, typer.Option("--out", help="Run folder: data, checkpoints, weights.")],
    epochs: Annotated[int, typer.Option("--epochs", help="Passes over the training states.")] = 10,
    maps_per_preset: Annotated[
        int, typer.Option("--maps-per-preset", help="Training maps of every generator preset.")
    ] = 6,
    mining_windows: Annotated[
        int,
        typer.Option(
            "--mining-windows", help="Real mining training windows (never a test window; 0-32)."
        ),
    ] = 32,
    expert_epochs: Annotated[
        int,
        typer.Option(
            "--expert-epochs",
            help="Epochs of a mining expert (0: none; needs --mining-windows): a second U-Net, "
            "fine-tuned from the first, for the maps whose imaged cells read exact zeros.",
        ),
    ] = 5,
    init_trunk: Annotated[
        str | None,
        typer.Option(
            "--init-trunk",
            help="Belief weights (stem) whose U-Net to keep: train only the mining expert on it.",
        ),
    ] = None,
    mining_seeds: Annotated[
        int, typer.Option("--mining-seeds", help="Missions per mining window and method.")
    ] = 1,
    mining_methods: Annotated[
        str | None,
        typer.Option(
            "--mining-methods",
            help="Comma-separated truth-blind methods flown over the mining windows (default: "
            "the generated maps' methods; viewplan flies the shipped belief).",
        ),
    ] = None,
    expert_lr: Annotated[
        float, typer.Option("--expert-lr", help="Adam's learning rate of the mining expert.")
    ] = 1e-3,
    snapshots: Annotated[
        int, typer.Option("--snapshots", help="States photographed per mission.")
    ] = 8,
    max_steps: Annotated[int, typer.Option("--max-steps", help="Latest snapshot step.")] = 5000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of init, data and batch order.")] = 0,
    threads: Annotated[int, typer.Option("--threads", help="Torch CPU threads.")] = 1,
    resume: bool = RESUME,
    overwrite: bool = OVERWRITE,
    progress: bool = PROGRESS,
) -> None:
    """Train the belief U-Net of `viewplan` on generated maps of every preset (and, with
    --mining-windows, real mining training windows: none of the `mining` test windows).

    Flies truth-blind methods over the maps, photographs the missions at random budgets and fits
    P(AoI) of the unimaged cells to the ground truth. Writes OUT/belief.safetensors and
    OUT/belief.json (copy both to weights/ to ship them), the checkpoints OUT/checkpoints/,
    OUT/scalars.csv and TensorBoard logs in OUT/tb.
    """
    from aoisearch.agents.belief import BeliefNetConfig
    from aoisearch.training.belief_train import BeliefTrainConfig, train_belief

    config = BeliefTrainConfig(
        epochs=epochs, maps_per_preset=maps_per_preset, mining_windows=mining_windows,
        snapshots=snapshots, max_steps=max_steps, seed=seed, threads=threads,
        expert_epochs=expert_epochs, init_trunk=init_trunk, expert_lr=expert_lr,
        mining_seeds=mining_seeds,
        mining_methods=tuple(mining_methods.split(",")) if mining_methods else None,
        network=BeliefNetConfig(mining_expert=expert_epochs > 0),
    )  # fmt: skip
    record = train_belief(config, out, resume=resume, overwrite=overwrite, progress=progress)
    typer.echo(json.dumps({"out": str(out), **{k: record[k] for k in ("epoch", "val")}}, indent=2))
