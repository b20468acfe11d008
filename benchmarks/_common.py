"""What every benchmark script shares: the git revision and machine stamp, an atomic JSON result."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

from aoisearch.fileio import atomic_write_text


def revision() -> str:
    """The current git revision, or 'unknown' outside a checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine_stamp(load_before: float) -> dict[str, Any]:
    """Revision, core count and the load average before and after the run (a shared machine)."""
    return {
        "revision": revision(),
        "load_average": [load_before, os.getloadavg()[0]],
        "cpus": os.cpu_count(),
    }


def write_json(path: Path, record: dict[str, Any]) -> None:
    """Write ``record`` to ``path`` atomically (temp file + rename), creating the folder."""
    atomic_write_text(path, json.dumps(record, indent=2, default=str) + "\n")
