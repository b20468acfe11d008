"""``aoisearch evaluate`` and ``aoisearch report``: run the harness, (re)build the report.

Bad values raise our own errors (``ConfigError``, ``MapFormatError``); the root ``main()`` prints
them as ``error: ...`` and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def evaluate(
    maps: Annotated[
        str,
        typer.Option(
            "--maps",
            help="A preset (paper, uniform, clustered, sparse, mining, nofly) or a folder of .npz "
            "maps.",
        ),
    ] = "paper",
    methods: Annotated[
        str,
        typer.Option("--methods", help="Comma-separated methods, e.g. sweep,lawnmower,oracle."),
    ] = "sweep,lawnmower,random,frontier,greedy,oracle",
    seeds: Annotated[int, typer.Option("--seeds", help="Missions (seeds) per map.")] = 5,
    steps: Annotated[
        str,
        typer.Option(
            "--steps",
            help="Budget T of every mission; several, comma-separated (1000,3000,18000), run one "
            "evaluation per budget into OUT/T<budget>/ and write OUT/budgets.md.",
        ),
    ] = "18000",
    out: Annotated[
        Path,
        typer.Option("--out", help="Folder for summary.json, curves.npz, report.md and the PNGs."),
    ] = Path("runs/eval"),
    count: Annotated[
        int | None,
        typer.Option("--count", help="Maps to use (default: a whole folder, a preset's count)."),
    ] = None,
    backend: Annotated[
        str, typer.Option("--backend", help="local (processes on this machine) or ray.")
    ] = "local",
    batch: Annotated[int, typer.Option("--batch", help="Missions per batched world.")] = 50,
    workers: Annotated[
        int, typer.Option("--workers", help="Worker processes / Ray CPUs (0: one per core).")
    ] = 0,
    seed: Annotated[int, typer.Option("--seed", help="Base of the mission seeds.")] = 0,
    map_seed: Annotated[
        int, typer.Option("--map-seed", help="Base seed of generated map presets.")
    ] = 0,
    ray_address: Annotated[
        str | None, typer.Option("--ray-address", help="Join this Ray cluster (backend ray).")
    ] = None,
    no_report: Annotated[
        bool, typer.Option("--no-report", help="Write only summary.json and curves.npz.")
    ] = False,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume", help="After an interrupted run of this command: fly only the rest."
        ),
    ] = False,
    return_home: Annotated[
        bool,
        typer.Option(
            "--return-home",
            help="Fly each drone home when its budget comes down to the shortest path home plus "
            "the reserve; a mission ends on landing (AoI measured there), one that does not land "
            "is a failure.",
        ),
    ] = False,
    reserve: Annotated[
        int,
        typer.Option("--reserve", help="Budget steps kept at landing (with --return-home)."),
    ] = 0,
    drones: Annotated[
        str,
        typer.Option(
            "--drones",
            help="Drones per mission, sharing its map (K >= 1); several, comma-separated "
            "(1,2,4,8), run one evaluation per K into OUT/K<k>/ and write OUT/drones.md.",
        ),
    ] = "1",
) -> None:
    """Fly METHODS over MAPS x SEEDS missions of STEPS steps; write results and a report.

    Every finished unit (a method over a batch of missions) is kept in OUT/units until the
    results are written: Ctrl-C or SIGTERM stops the run, and the same command with --resume
    flies only the units that were not finished.
    """
    from aoisearch.errors import ConfigError
    from aoisearch.experiments.budgets import budget_dir, parse_budgets, write_budget_report
    from aoisearch.experiments.fleet_report import drones_dir, parse_drones, write_drones_report

    budgets, fleet = parse_budgets(steps), parse_drones(drones)
    if len(budgets) > 1 and len(fleet) > 1:
        raise ConfigError(
            f"give several budgets (--steps {steps}) or several fleet sizes (--drones {drones}), "
            "not both: run one command per budget"
        )
    for budget in budgets:
        for K in fleet:
            target = out if len(budgets) == 1 else budget_dir(out, budget)
            target = target if len(fleet) == 1 else drones_dir(out, K)
            if len(budgets) > 1 or len(fleet) > 1:
                typer.echo(f"budget T = {budget:,} steps, {K} drones -> {target}")
            _evaluate_one(
                methods, maps, count, map_seed, seeds, seed, budget, batch, backend, workers,
                ray_address, target, no_report, resume, return_home, reserve, K,
            )  # fmt: skip
    if len(budgets) > 1:
        typer.echo(f"wrote {write_budget_report(out, budgets)}")
    if len(fleet) > 1:
        typer.echo(f"wrote {write_drones_report(out, fleet)}")


def _evaluate_one(
    methods, maps, count, map_seed, seeds, seed, steps, batch, backend, workers, ray_address,
    out, no_report, resume, return_home, reserve, drones=1,
) -> None:  # fmt: skip
    from aoisearch.errors import ConfigError
    from aoisearch.experiments import EvalConfig, build_report, evaluate, save_results
    from aoisearch.experiments.store import EvaluationInterruptedError, UnitStore
    from aoisearch.fileio import check_out_dir
    from aoisearch.sim import WorldConfig

    if reserve and not return_home:
        raise ConfigError(f"--reserve {reserve} needs --return-home (the reserve is kept home)")
    world = WorldConfig(budget_steps=steps, return_home=return_home, reserve_steps=reserve)
    check_out_dir(out)
    config = EvalConfig(
        methods=tuple(m.strip() for m in methods.split(",") if m.strip()),
        maps=maps,
        num_maps=count,
        map_seed=map_seed,
        num_seeds=seeds,
        seed=seed,
        budget_steps=steps,
        batch_size=batch,
        backend=backend,
        num_workers=workers,
        ray_address=ray_address,
        world=world,
        drones=drones,
    )
    try:
        result = evaluate(config, out=out, resume=resume)
    except EvaluationInterruptedError as exc:
        typer.echo(f"{exc}", err=True)
        raise typer.Exit(130) from None
    summary_path, curves_path = save_results(result, out)
    UnitStore.discard_folder(out)
    typer.echo(f"wrote {summary_path} and {curves_path}")
    if not no_report:
        typer.echo(f"wrote {build_report(out)}")
    for info in result.summary["methods"].values():
        aoi, flown = info["aoi_coverage"], info["flown_coverage"]
        home = info.get("return_home")
        landing = "" if home is None else f"   landed {home['landed']}, failed {home['failed']}"
        typer.echo(
            f"  {info['label']:<20} AoI {aoi['mean']:.3f} ± {aoi['std']:.3f}   "
            f"flown {flown['mean']:.3f} ± {flown['std']:.3f}   (n = {info['n']}){landing}"
        )
        if "drones" in info:
            s90 = info["steps_to_aoi"]["90"]["mean"]
            typer.echo(
                f"  {'':<20} {info['drones']} drones: steps to 90 % AoI {s90:,.0f}   "
                f"overlap {info['overlap_at_90']['mean']:.3f} then, {info['overlap']['mean']:.3f} "
                "at the end"
            )
    typer.echo(f"wall time {result.summary['wall_time_s']:.1f} s")


def report(
    directory: Annotated[Path, typer.Argument(help="A folder written by `aoisearch evaluate`.")],
) -> None:
    """Rebuild report.md and its PNGs from a results folder's summary.json and curves.npz."""
    from aoisearch.experiments import build_report

    typer.echo(f"wrote {build_report(directory)}")


def register(app: typer.Typer) -> None:
    """Add the ``evaluate`` and ``report`` commands to the root app."""
    app.command("evaluate")(evaluate)
    app.command("report")(report)
