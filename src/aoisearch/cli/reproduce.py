"""``aoisearch reproduce``: regenerate the paper's tables and figures into one report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def reproduce(
    out: Annotated[Path, typer.Option("--out", help="Folder of the whole reproduction.")] = Path(
        "runs/reproduce"
    ),
    steps: Annotated[int, typer.Option("--steps", help="Budget T of every mission.")] = 18_000,
    scale: Annotated[
        float, typer.Option("--scale", help="Multiply the seeds per map (0.2: a quick look).")
    ] = 1.0,
    backend: Annotated[str, typer.Option("--backend", help="local or ray.")] = "local",
    only: Annotated[
        str | None,
        typer.Option(
            "--only", help="Comma-separated parts: table1_paper,table1_mining,table2_ablations."
        ),
    ] = None,
    fresh: Annotated[
        bool,
        typer.Option(
            "--fresh", help="Redo every part (default: reuse parts already finished in --out)."
        ),
    ] = False,
) -> None:
    """Run Table I (paper and mining maps) and Table II; one report beside the paper's numbers."""
    from aoisearch.errors import ConfigError
    from aoisearch.experiments.reproduce import PARTS, reproduce
    from aoisearch.fileio import check_out_dir

    check_out_dir(out)
    parts = PARTS
    if only is not None:
        wanted = [p.strip() for p in only.split(",") if p.strip()]
        names = [p.folder for p in PARTS]
        unknown = [w for w in wanted if w not in names]
        if unknown:
            raise ConfigError(
                f"unknown part(s) {', '.join(unknown)}; choose from {', '.join(names)}"
            )
        parts = tuple(p for p in PARTS if p.folder in wanted)
    if not 0 < scale <= 100:
        raise ConfigError(f"--scale must be in (0, 100]; got {scale}")
    path = reproduce(
        out, steps=steps, parts=parts, scale=scale, backend=backend, resume=not fresh,
        log=typer.echo,
    )  # fmt: skip
    typer.echo(f"report: {path}")


def register(app: typer.Typer) -> None:
    """Add the ``reproduce`` command to the root app."""
    app.command("reproduce")(reproduce)
