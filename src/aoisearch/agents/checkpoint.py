"""Checkpoints: weights as safetensors, everything else as JSON; never a pickle.

A checkpoint ``STEM`` is up to three files, each written atomically (temporary file in the same
folder, then ``os.replace``):

- ``STEM.safetensors`` — the network weights (what a user loads to act);
- ``STEM.state.safetensors`` — optional training state for an exact ``--resume``: optimizer
  moments, target network, replay buffer, RNG states (plain tensors);
- ``STEM.json`` — written last, so it commits the checkpoint: format version, task, algorithm,
  observation sizes, actions, network shape, the algorithm's config, the step, the metrics, and
  small training counters.

Loading checks the JSON against what the caller expects (task, observation sizes, actions,
network shape) and refuses a mismatch with :class:`~aoisearch.errors.CheckpointError`.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import Tensor

from aoisearch.agents.networks import NetworkConfig
from aoisearch.errors import CheckpointError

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


def _atomic_write(path: Path, write: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes the file private; a checkpoint is shared data
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
        stem: path without suffix (``runs/nav/last`` -> ``last.safetensors`` + ``last.json``).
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
