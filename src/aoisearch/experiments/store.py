"""Finished work units kept on disk, so an interrupted evaluation resumes where it stopped.

``aoisearch evaluate --out OUT`` writes every finished unit to ``OUT/units/METHOD__FIRST.npz`` (one
atomic file each) next to ``OUT/units/manifest.json``, which holds a fingerprint of everything
that decides the numbers (the config without its backend and worker count, and the maps' grids).
Ctrl-C or SIGTERM stops the run with :class:`EvaluationInterruptedError` ("interrupted after N of M
units"); the same command with ``--resume`` loads the finished units (only when the fingerprint
matches) and flies only the rest. Once the results are saved, the folder is deleted.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.config import to_dict
from aoisearch.errors import AoiSearchError, ConfigError
from aoisearch.experiments.metrics import CURVE_NAMES
from aoisearch.experiments.units import FLEET_NAMES, UnitResult, WorkUnit
from aoisearch.fileio import atomic_write, atomic_write_text

UNITS_DIR = "units"
#: EvalConfig fields that change where the work runs, never its numbers.
PLACEMENT_FIELDS = ("backend", "num_workers", "ray_address")


class EvaluationInterruptedError(AoiSearchError):
    """Ctrl-C / SIGTERM stopped an evaluation; the finished units are kept for ``--resume``."""

    def __init__(self, done: int, total: int, out: Path | None) -> None:
        self.done, self.total, self.out = done, total, out
        kept = (
            f"the finished units are kept in {str(out / UNITS_DIR)!r}: rerun the same command "
            "with --resume to fly only the rest"
            if out is not None
            else "nothing was kept (no output folder)"
        )
        super().__init__(f"interrupted after {done} of {total} units; {kept}")


def fingerprint(config: Any, maps: Sequence[Any]) -> str:
    """A hash of what decides an evaluation's numbers: its config and its maps' grids."""
    doc = {k: v for k, v in to_dict(config).items() if k not in PLACEMENT_FIELDS}
    digest = hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode())
    for m in maps:
        for grid in (m.truth, m.detector):
            digest.update(np.ascontiguousarray(grid, dtype=np.float32).tobytes())
    return digest.hexdigest()


class UnitStore:
    """The ``OUT/units`` folder of one evaluation.

    Args:
        out: the evaluation's output folder.
        stamp: :func:`fingerprint` of the evaluation.
        resume: keep the finished units of an earlier run of the same evaluation; otherwise any
            earlier units are deleted.

    Raises:
        ConfigError: ``resume`` but the folder was written by another evaluation.
    """

    def __init__(self, out: str | Path, stamp: str, *, resume: bool) -> None:
        self.out = Path(out)
        self.folder = self.out / UNITS_DIR
        manifest = self.folder / "manifest.json"
        if resume and manifest.is_file():
            try:
                saved = json.loads(manifest.read_text()).get("fingerprint")
            except (OSError, ValueError, AttributeError):
                saved = None
            if saved != stamp:
                raise ConfigError(
                    f"cannot --resume: {str(self.folder)!r} holds units of another evaluation "
                    "(other methods, maps, seeds, steps or batch size); rerun the original "
                    "command with --resume, or this one without --resume to start afresh"
                )
        elif self.folder.exists():
            shutil.rmtree(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(manifest, json.dumps({"fingerprint": stamp}) + "\n")

    def _path(self, method: str, first_mission: int) -> Path:
        return self.folder / f"{method}__{first_mission:07d}.npz"

    def load(self, unit: WorkUnit) -> UnitResult | None:
        """The unit's saved result, or None (also for an unreadable file, which is refilled)."""
        path = self._path(unit.method, int(unit.mission_ids[0]))
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                curves = {c: data[c] for c in CURVE_NAMES}
                visits = data["visits"] if "visits" in data.files else None
                ends = [data[k] if k in data.files else None for k in ("landed", "steps_flown")]
                fleet = {k: data[f"fleet_{k}"] for k in FLEET_NAMES if f"fleet_{k}" in data.files}
                result = UnitResult(
                    str(data["method"]), bool(data["uses_ground_truth"]),
                    data["mission_ids"], curves, visits, float(data["wall_s"]), landed=ends[0],
                    steps_flown=ends[1], fleet=fleet,
                )  # fmt: skip
        except Exception:  # a damaged unit is flown again
            return None
        if not np.array_equal(result.mission_ids, unit.mission_ids):
            return None
        return result

    def save(self, result: UnitResult) -> None:
        """Keep a finished unit (atomically)."""
        arrays: dict[str, Any] = {
            "method": np.array(result.method),
            "uses_ground_truth": np.array(result.uses_ground_truth),
            "mission_ids": result.mission_ids,
            "wall_s": np.array(result.wall_s),
            **result.curves,
        }
        for key in ("visits", "landed", "steps_flown"):
            if getattr(result, key) is not None:
                arrays[key] = getattr(result, key)
        arrays.update({f"fleet_{k}": v for k, v in result.fleet.items()})

        def write(handle: io.BufferedIOBase) -> None:
            np.savez_compressed(handle, **arrays)

        atomic_write(self._path(result.method, int(result.mission_ids[0])), write)  # type: ignore[arg-type]

    @staticmethod
    def discard_folder(out: str | Path) -> None:
        """Delete ``OUT/units`` (call once the results are saved)."""
        shutil.rmtree(Path(out) / UNITS_DIR, ignore_errors=True)
