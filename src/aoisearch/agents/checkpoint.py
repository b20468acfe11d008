"""Checkpoints: weights as safetensors, everything else as JSON; never a pickle.

A checkpoint ``STEM`` is up to three files, each written atomically (temporary file in the same
folder, ``fsync``, then ``os.replace``: see :mod:`aoisearch.fileio`):

- ``STEM.safetensors`` — the network weights (what a user loads to act);
- ``STEM.state.safetensors`` — optional training state for an exact ``--resume``: optimizer
  moments, target network, replay buffer, RNG states (plain tensors);
- ``STEM.json`` — written last: format version, task, algorithm, observation sizes, actions,
  network shape, the algorithm's config, the step, the metrics, and small training counters.

Loading checks the JSON against what the caller expects (task, observation sizes, actions,
network shape) and refuses a mismatch with :class:`~aoisearch.errors.CheckpointError`.

**Resumable checkpoints are one atomic unit.** :func:`save_resumable` writes the three files into
a fresh hidden folder ``RUN/checkpoints/.step-N.*.tmp``, ``fsync``-s them and the folder, and
commits the whole checkpoint with one ``rename`` to ``RUN/checkpoints/step-N`` (zero-padded
``N``); only then are older checkpoints pruned (the newest ``keep`` stay). A kill at any moment
leaves the previous complete checkpoint untouched, and :func:`latest_resumable` (what
``--resume`` reads) picks the newest complete one. Any trainer can reuse this with
:func:`prepare_run` (refuse to overwrite a run silently; check a resume's settings) and
:func:`save_resumable` / :func:`load_resumable`.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import tempfile
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import Tensor

from aoisearch.agents.networks import NetworkConfig
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.fileio import atomic_write_via, fsync_dir, umask

FORMAT = "aoisearch-checkpoint"
VERSION = 1


@dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint."""

    weights: dict[str, Tensor]
    meta: dict[str, Any]
    state: dict[str, Tensor] | None

    @property
    def network(self) -> NetworkConfig:
        """The network shape the weights belong to."""
        return NetworkConfig.from_dict(self.meta["network"])

    @property
    def step(self) -> int:
        """Environment steps trained when the checkpoint was written."""
        return int(self.meta["step"])


def paths(stem: str | Path) -> tuple[Path, Path, Path]:
    """(weights, training state, json) file paths of a checkpoint stem (suffixes stripped)."""
    stem = Path(stem)
    name = stem.name
    for suffix in (".json", ".state.safetensors", ".safetensors"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    base = stem.with_name(name)
    return (
        base.with_name(name + ".safetensors"),
        base.with_name(name + ".state.safetensors"),
        base.with_name(name + ".json"),
    )


#: Test hook: the process SIGKILLs itself at the K-th file boundary of its checkpoint writes
#: (K counted over the whole process, from 1), so a test can kill a trainer deterministically
#: at every point of a write instead of racing a timer.
KILL_AT_BOUNDARY_ENV = "AOISEARCH_KILL_AT_CHECKPOINT_BOUNDARY"
_boundaries_passed = 0


def _boundary() -> None:
    global _boundaries_passed
    spec = os.environ.get(KILL_AT_BOUNDARY_ENV)
    if not spec:
        return
    _boundaries_passed += 1
    if _boundaries_passed == int(spec):
        os.kill(os.getpid(), signal.SIGKILL)


def _atomic_write(path: Path, write: Any) -> None:
    atomic_write_via(path, write)
    _boundary()


def _contiguous(tensors: dict[str, Tensor]) -> dict[str, Tensor]:
    return {k: v.detach().cpu().contiguous().clone() for k, v in tensors.items()}


def save_checkpoint(
    stem: str | Path,
    weights: dict[str, Tensor],
    meta: dict[str, Any],
    state: dict[str, Tensor] | None = None,
) -> None:
    """Write a checkpoint atomically (see the module docstring).

    Args:
        stem: path without suffix (``runs/nav/navigate`` -> ``navigate.safetensors`` + ``.json``).
        weights: the network's state dict.
        meta: JSON-able description; must hold ``task``, ``step``, ``network``, ``state_size``,
            ``map_side`` and ``num_actions``.
        state: extra tensors for an exact resume, or None.
    """
    missing = {"task", "step", "network", "state_size", "map_side", "num_actions"} - set(meta)
    if missing:
        raise CheckpointError(f"checkpoint meta lacks {', '.join(sorted(missing))}")
    w_path, s_path, j_path = paths(stem)
    step = str(int(meta["step"]))
    if state is not None:
        tensors = _contiguous(state)
        _atomic_write(s_path, lambda p: save_file(tensors, p, metadata={"step": step}))
    w_tensors = _contiguous(weights)
    _atomic_write(w_path, lambda p: save_file(w_tensors, p, metadata={"step": step}))
    doc = {"format": FORMAT, "version": VERSION, **meta, "has_state": state is not None}
    text = json.dumps(doc, indent=2, sort_keys=True, default=_json_default)
    _atomic_write(j_path, lambda p: Path(p).write_text(text + "\n"))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def _read_tensors(path: Path, step: int) -> dict[str, Tensor]:
    try:
        tensors = load_file(str(path))
        with open(path, "rb") as fh:
            header_len = int.from_bytes(fh.read(8), "little")
            header = json.loads(fh.read(header_len))
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"{str(path)!r} is not a readable safetensors file: {exc}") from exc
    saved = header.get("__metadata__", {}).get("step")
    if saved is not None and int(saved) != step:
        raise CheckpointError(
            f"{str(path)!r} was written at step {saved} but its JSON says step {step}; the "
            "checkpoint was interrupted mid-write or mixed with another: use another checkpoint"
        )
    return tensors


def load_checkpoint(
    stem: str | Path,
    *,
    task: str | None = None,
    state_size: int | None = None,
    map_side: int | None = None,
    num_actions: int | None = None,
    network: NetworkConfig | None = None,
    with_state: bool = False,
) -> Checkpoint:
    """Read a checkpoint and refuse it unless it matches what the caller expects.

    Args:
        stem: path of the checkpoint (with or without a suffix).
        task, state_size, map_side, num_actions, network: expected values; None skips a check.
        with_state: also read the training state (required to exist).

    Raises:
        CheckpointError: a file is missing or corrupt, or the checkpoint does not match.
    """
    w_path, s_path, j_path = paths(stem)
    for p in (j_path, w_path):
        if not p.is_file():
            raise CheckpointError(
                f"checkpoint file {str(p)!r} does not exist; train one with "
                "`aoisearch train navigate|exploit --out DIR` or pass the right path"
            )
    try:
        meta = json.loads(j_path.read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{str(j_path)!r} is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{str(j_path)!r} is not an aoisearch checkpoint (format {FORMAT!r})")
    if int(meta.get("version", -1)) > VERSION:
        raise CheckpointError(
            f"{str(j_path)!r} has format version {meta.get('version')}; this aoisearch reads "
            f"up to {VERSION}: upgrade aoisearch"
        )
    expected: dict[str, Any] = {
        "task": task,
        "state_size": state_size,
        "map_side": map_side,
        "num_actions": num_actions,
        "network": None if network is None else network.to_dict(),
    }
    for key, want in expected.items():
        if want is not None and meta.get(key) != want:
            raise CheckpointError(
                f"checkpoint {str(j_path)!r} does not match: {key} is {meta.get(key)!r}, "
                f"expected {want!r}; load a checkpoint trained for this configuration or "
                "retrain with `aoisearch train`"
            )
    step = int(meta["step"])
    weights = _read_tensors(w_path, step)
    state = None
    if with_state:
        if not meta.get("has_state") or not s_path.is_file():
            raise CheckpointError(
                f"checkpoint {str(j_path)!r} holds no training state ({s_path.name}); "
                "it cannot be resumed, only loaded for acting"
            )
        state = _read_tensors(s_path, step)
    return Checkpoint(weights=weights, meta=meta, state=state)


# ---------------------------------------------------------------------- resumable checkpoints
CHECKPOINTS_DIR = "checkpoints"
"""Folder of a run that holds its resumable checkpoints, one complete ``step-N`` folder each."""
LEGACY_LAST = "last"
"""The single-slot ``RUN/last.*`` checkpoint of older versions (still read by ``--resume``)."""
_STEM = "checkpoint"
_STEP_DIR = re.compile(r"^step-(\d+)$")


def checkpoint_dirs(run_dir: str | Path) -> list[Path]:
    """The complete checkpoint folders of a run, oldest first (hidden temporaries excluded)."""
    root = Path(run_dir) / CHECKPOINTS_DIR
    if not root.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in root.iterdir() if (m := _STEP_DIR.match(p.name))]
    return [p for _, p in sorted(found)]


def resumable_stems(run_dir: str | Path) -> list[Path]:
    """Checkpoint stems ``--resume`` may read, newest first (a legacy ``last.*`` comes last)."""
    stems = [d / _STEM for d in reversed(checkpoint_dirs(run_dir))]
    legacy = Path(run_dir) / LEGACY_LAST
    if paths(legacy)[2].is_file():
        stems.append(legacy)
    return stems


def save_resumable(
    run_dir: str | Path,
    weights: dict[str, Tensor],
    meta: dict[str, Any],
    state: dict[str, Tensor],
    *,
    keep: int = 2,
) -> Path:
    """Write a resumable checkpoint as one atomic unit; returns its stem.

    The files go into a hidden temporary folder, are ``fsync``-ed with it, and one ``rename``
    commits them as ``RUN/checkpoints/step-N``; then all but the newest ``keep`` complete
    checkpoints are deleted (so the previous one survives until the new one is complete).

    Args:
        run_dir: the run's folder.
        weights, meta, state: as for :func:`save_checkpoint` (``meta["step"]`` names the folder).
        keep: complete checkpoints to keep (at least 1).
    """
    root = Path(run_dir) / CHECKPOINTS_DIR
    root.mkdir(parents=True, exist_ok=True)
    final = root / f"step-{int(meta['step']):012d}"
    tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".{final.name}.", suffix=".tmp"))
    try:
        os.chmod(tmp, 0o777 & ~umask())  # mkdtemp makes it private
        save_checkpoint(tmp / _STEM, weights, meta, state)
        fsync_dir(tmp)
        if final.exists():  # the same step written again (after a corrupt newer one): replace
            shutil.rmtree(final)
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    fsync_dir(root)
    _boundary()
    for old in checkpoint_dirs(run_dir)[: -max(keep, 1)]:
        shutil.rmtree(old, ignore_errors=True)
    for junk in root.glob(".step-*.tmp"):  # left by a write that was killed
        shutil.rmtree(junk, ignore_errors=True)
    _boundary()
    return final / _STEM


def load_resumable(run_dir: str | Path, **expect: Any) -> Checkpoint | None:
    """The newest complete, readable checkpoint of a run (with its state), or None if none.

    A newer checkpoint that cannot be read is skipped with a warning for the one before it.

    Args:
        run_dir: the run's folder.
        expect: the expected values of :func:`load_checkpoint` (task, state_size, ...).

    Raises:
        CheckpointError: checkpoints exist but none of them can be read or matches.
    """
    first_error: CheckpointError | None = None
    for stem in resumable_stems(run_dir):
        try:
            return load_checkpoint(stem, with_state=True, **expect)
        except CheckpointError as exc:
            first_error = first_error or exc
            warnings.warn(f"skipping checkpoint {str(stem)!r}: {exc}", stacklevel=2)
    if first_error is not None:
        raise first_error
    return None


def prepare_run(
    run_dir: str | Path,
    *,
    resume: bool,
    overwrite: bool,
    outputs: tuple[str, ...] = (),
) -> bool:
    """Refuse to overwrite a run silently; clear it on ``overwrite``. Returns: a run exists.

    Args:
        run_dir: the run's folder.
        resume: the user asked to continue the run.
        overwrite: the user asked to start afresh, deleting the run's checkpoints and outputs.
        outputs: names (files or folders) in ``run_dir`` that the run writes besides its
            checkpoints (final weights' stems get their three suffixes): they mark a run too,
            and ``overwrite`` deletes them.

    Raises:
        ConfigError: both ``resume`` and ``overwrite``; or ``run_dir`` holds a run and neither.
    """
    run_dir = Path(run_dir)
    if resume and overwrite:
        raise ConfigError("--resume and --overwrite exclude each other: choose one")
    found = [p for p in (run_dir / CHECKPOINTS_DIR, *paths(run_dir / LEGACY_LAST)) if p.exists()]
    for name in outputs:
        for p in (run_dir / name, *paths(run_dir / name)):
            if p.exists() and p not in found:
                found.append(p)
    if not found:
        return False
    if not resume and not overwrite:
        stems = resumable_stems(run_dir)
        where = f"a checkpoint at step {_step_of(stems[0])}" if stems else "its outputs"
        raise ConfigError(
            f"--out {str(run_dir)!r} already holds a training run ({where}; "
            f"{', '.join(p.name for p in found[:4])}): pass --resume to continue it, or "
            "--overwrite to delete it and start afresh, or choose another --out"
        )
    if overwrite:
        for p in found:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink(missing_ok=True)
        return False
    return True


def _step_of(stem: Path) -> str:
    try:
        return str(json.loads(paths(stem)[2].read_text())["step"])
    except (OSError, ValueError, KeyError, TypeError):
        return "?"


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for key, sub in value.items():
            out.update(_flat(sub, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: value}


def jsonable(value: Any) -> Any:
    """``value`` as it reads back from a checkpoint's JSON (tuples become lists, ...)."""
    return json.loads(json.dumps(value, sort_keys=True, default=_json_default))


def check_resume_settings(
    run_dir: str | Path, saved: Mapping[str, Any], current: Mapping[str, Any]
) -> None:
    """Refuse a resume whose settings differ from the checkpoint's, naming every difference.

    Args:
        run_dir: the run's folder (for the message).
        saved: the settings recorded in the checkpoint (nested mappings are compared key by key).
        current: the settings of this command, in the same layout.

    Raises:
        ConfigError: a setting differs.
    """
    a, b = _flat(jsonable(saved)), _flat(jsonable(current))
    diffs = [
        f"{key} = {a.get(key, '(unset)')!r} in the checkpoint, {b.get(key, '(unset)')!r} now"
        for key in sorted(set(a) | set(b))
        if a.get(key) != b.get(key)
    ]
    if diffs:
        shown = "; ".join(diffs[:8]) + (f"; and {len(diffs) - 8} more" if len(diffs) > 8 else "")
        raise ConfigError(
            f"cannot resume {str(run_dir)!r}: the run was started with other settings ({shown}); "
            "resume with the original settings, or pass --overwrite (or another --out) to start "
            "afresh"
        )


# ---------------------------------------------------------------------- optimizer / RNG state
def optimizer_tensors(optimizer: torch.optim.Optimizer, prefix: str) -> dict[str, Tensor]:
    """The per-parameter state of an optimizer (Adam moments and step) as named tensors."""
    out: dict[str, Tensor] = {}
    for idx, entry in optimizer.state_dict()["state"].items():
        for key, value in entry.items():
            tensor = value if isinstance(value, Tensor) else torch.tensor(value)
            out[f"{prefix}.{idx}.{key}"] = tensor
    return out


def load_optimizer_tensors(
    optimizer: torch.optim.Optimizer, tensors: dict[str, Tensor], prefix: str
) -> None:
    """Restore :func:`optimizer_tensors` into an optimizer built with the same parameters."""
    sd = optimizer.state_dict()
    state: dict[int, dict[str, Tensor]] = {}
    head = prefix + "."
    for name, value in tensors.items():
        if not name.startswith(head):
            continue
        idx, key = name[len(head) :].split(".", 1)
        state.setdefault(int(idx), {})[key] = value.clone()
    sd["state"] = state
    optimizer.load_state_dict(sd)


def rng_tensors(generator: np.random.Generator, prefix: str) -> dict[str, Tensor]:
    """Torch's global CPU RNG and a NumPy PCG64 generator as uint8 / int64 tensors."""
    bits = generator.bit_generator.state
    st = bits["state"]
    words = [st["state"], st["inc"], bits["has_uint32"], bits["uinteger"]]
    raw = b"".join(int(w).to_bytes(16, "little") for w in words)
    return {
        f"{prefix}.torch": torch.get_rng_state(),
        f"{prefix}.numpy": torch.frombuffer(bytearray(raw), dtype=torch.uint8).clone(),
    }


def load_rng_tensors(
    generator: np.random.Generator, tensors: dict[str, Tensor], prefix: str
) -> None:
    """Restore :func:`rng_tensors` into torch's global RNG and ``generator`` (PCG64)."""
    torch.set_rng_state(tensors[f"{prefix}.torch"])
    raw = bytes(tensors[f"{prefix}.numpy"].numpy().tobytes())
    words = [int.from_bytes(raw[i : i + 16], "little") for i in range(0, 64, 16)]
    generator.bit_generator.state = {
        "bit_generator": "PCG64",
        "state": {"state": words[0], "inc": words[1]},
        "has_uint32": words[2],
        "uinteger": words[3],
    }
