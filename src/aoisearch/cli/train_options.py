"""The options every ``aoisearch train`` command shares (one help text, one set of flags)."""

from __future__ import annotations

import typer

RESUME = typer.Option(
    False, "--resume", help="Continue the run in OUT from its newest complete checkpoint."
)
OVERWRITE = typer.Option(
    False, "--overwrite", "--force", help="Delete the run held in OUT and start afresh."
)
PROGRESS = typer.Option(True, "--progress/--no-progress", help="Show a progress bar.")
