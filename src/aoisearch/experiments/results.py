"""Saving and loading evaluation results: ``summary.json`` and ``curves.npz``, written atomically.

``curves.npz`` holds, for every method NAME: ``aoi_coverage__NAME``, ``flown_coverage__NAME``,
``imaged_area__NAME`` ((n, T+1) float32 per-step curves of every mission) and
``sample_visits__NAME`` ((H, W) visit counts of mission 0); and ``methods`` (names),
``map_index``, ``seed_index``, ``mission_seeds`` ((n,) each) and ``sample_truth`` ((H, W) truth of
mission 0's map).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

import numpy as np

from aoisearch.errors import ConfigError
from aoisearch.experiments.metrics import CURVE_NAMES
from aoisearch.experiments.runner import EvalResult
from aoisearch.fileio import atomic_write

SUMMARY_FILE = "summary.json"
CURVES_FILE = "curves.npz"


def save_results(result: EvalResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``summary.json`` and ``curves.npz`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    summary_path, curves_path = out / SUMMARY_FILE, out / CURVES_FILE
    arrays: dict[str, np.ndarray] = {
        "methods": np.asarray(list(result.curves), dtype=np.str_),
        "map_index": result.map_index,
        "seed_index": result.seed_index,
        "mission_seeds": result.mission_seeds,
        "sample_truth": result.sample_truth,
    }
    for method, curves in result.curves.items():
        for name in CURVE_NAMES:
            arrays[f"{name}__{method}"] = curves[name]
        if method in result.sample_visits:
            arrays[f"sample_visits__{method}"] = result.sample_visits[method]

    def write_npz(handle: IO[bytes]) -> None:
        np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]  # numpy's stub

    atomic_write(curves_path, write_npz)
    text = json.dumps(result.summary, indent=2) + "\n"
    atomic_write(summary_path, lambda f: f.write(text.encode("utf-8")))
    return summary_path, curves_path


def load_summary(out_dir: str | Path) -> dict[str, Any]:
    """Read ``summary.json`` of a results folder."""
    path = Path(out_dir) / SUMMARY_FILE
    if not path.is_file():
        raise ConfigError(
            f"{str(path)!r} does not exist; run 'aoisearch evaluate --out {out_dir}' first"
        )
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{str(path)!r} is not valid JSON ({exc})") from exc


def load_curves(out_dir: str | Path) -> dict[str, np.ndarray]:
    """Read every array of ``curves.npz`` of a results folder."""
    path = Path(out_dir) / CURVES_FILE
    if not path.is_file():
        raise ConfigError(
            f"{str(path)!r} does not exist; run 'aoisearch evaluate --out {out_dir}' first"
        )
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}
