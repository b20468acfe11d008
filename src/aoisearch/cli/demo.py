"""``aoisearch demo``: the main job on the embedded default scenarios, in a few minutes.

Flies the adaptive method (when its weights are available) and the main baselines over generated
``paper`` maps, writes the evaluation report (tables, curves, sample paths) and an animated GIF of
one mission, and prints where the report is.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

DEMO_METHODS = ("adaptive", "lawnmower", "sweep", "random", "greedy", "viewplan")


def demo(
    out: Annotated[Path, typer.Option("--out", help="Folder for the report and the GIF.")] = Path(
        "runs/demo"
    ),
    maps: Annotated[
        str, typer.Option("--maps", help="A preset or a folder of .npz maps.")
    ] = "paper",
    count: Annotated[int, typer.Option("--count", help="Number of maps.")] = 4,
    seeds: Annotated[int, typer.Option("--seeds", help="Missions (seeds) per map.")] = 2,
    steps: Annotated[int, typer.Option("--steps", help="Budget T of every mission.")] = 18_000,
    methods: Annotated[
        str, typer.Option("--methods", help="Comma-separated methods (default: the demo's).")
    ] = ",".join(DEMO_METHODS),
    gif: Annotated[bool, typer.Option("--gif/--no-gif", help="Animate one mission.")] = True,
) -> None:
    """Fly the adaptive method and the main baselines; write report.md, PNGs and a GIF."""
    from aoisearch.experiments import EvalConfig, build_report, evaluate, save_results
    from aoisearch.experiments.animation import animate_mission
    from aoisearch.fileio import check_out_dir
    from aoisearch.policies import make_policy, policy_names
    from aoisearch.scenario import load_maps

    check_out_dir(out)
    t0 = time.perf_counter()
    wanted = [m.strip() for m in methods.split(",") if m.strip()]
    available = set(policy_names())
    missing = [m for m in wanted if m not in available]
    if missing:
        typer.echo(f"note: {', '.join(missing)} not available in this install; skipped", err=True)
    chosen = tuple(m for m in wanted if m in available)
    aoi_maps = load_maps(maps, count=count)
    config = EvalConfig(
        methods=chosen, maps=maps, num_maps=count, num_seeds=seeds, budget_steps=steps
    )
    result = evaluate(config, aoi_maps)
    save_results(result, out)
    report = build_report(out)
    if gif:
        animated = animate_mission(
            make_policy(chosen[0]),
            aoi_maps[0],
            out / f"mission_{chosen[0]}.gif",
            seed=int(result.mission_seeds[0]),
            config=config.world_config,
        )
        typer.echo(f"animation: {animated}")
    typer.echo(f"report: {report}  ({time.perf_counter() - t0:.0f} s)")


def register(app: typer.Typer) -> None:
    """Add the ``demo`` command to the root app."""
    app.command("demo")(demo)
