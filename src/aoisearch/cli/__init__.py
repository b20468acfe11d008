"""The ``aoisearch`` command line: one entry point, one sub-command module per concern.

Each module in this package defines a ``typer.Typer`` (or plain commands) and is mounted below;
run ``aoisearch --help`` or ``aoisearch COMMAND --help`` for every option.
"""

from __future__ import annotations

import importlib

import typer

app = typer.Typer(
    name="aoisearch",
    help="Search unknown areas for areas of interest with a drone: simulate, train, evaluate, fly.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# (module, group): a sub-app mounted as a command group, or None to register the
# module's own commands on the root app through its ``register(app)`` function.
_SUBCOMMANDS: tuple[tuple[str, str | None], ...] = (
    ("aoisearch.cli.scenario", "scenario"),
    ("aoisearch.cli.demo", None),
    ("aoisearch.cli.evaluate", None),
    ("aoisearch.cli.field", None),
    ("aoisearch.cli.train", "train"),
    ("aoisearch.cli.reproduce", None),
)


def _mount() -> None:
    for module_name, group in _SUBCOMMANDS:
        module = importlib.import_module(module_name)
        if group is None:
            module.register(app)
        else:
            app.add_typer(module.app, name=group)


_mount()


def main() -> None:
    """Entry point of the ``aoisearch`` console script; turns our errors into clean messages."""
    from aoisearch.errors import AoiSearchError

    try:
        app()
    except AoiSearchError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise SystemExit(2) from exc
