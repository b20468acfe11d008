"""The map file format: one ``.npz`` per map holding ``truth``, ``detector`` and ``meta``.

``truth`` and ``detector`` are float32 (H, W) grids in [0, 1]; ``meta`` is a JSON string (a 0-d
unicode array) describing where the map came from; an optional bool ``nofly`` (H, W) marks the
cells a drone may not enter (older files have none: everything is flyable). Files are written
atomically and read with ``allow_pickle=False``, so loading a map never executes code.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.fileio import atomic_write
from aoisearch.scenario.types import AoiMap, map_georef

MAP_KEYS: tuple[str, ...] = ("truth", "detector", "meta")
NOFLY_KEY = "nofly"
"""Optional bool (H, W) layer of no-fly cells; files without it load with every cell flyable."""


def save_map(path: str | Path, aoi_map: AoiMap) -> None:
    """Write ``aoi_map`` to ``path`` (a ``.npz``; parent folders are created).

    The file is written to a temporary name beside it and moved into place with ``os.replace``,
    so a reader never sees a half-written map.

    Raises:
        MapFormatError: ``path`` does not end in ``.npz`` or ``aoi_map`` is not an ``AoiMap``.
    """
    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise MapFormatError(f"map files must end in .npz, got {str(path)!r}")
    if not isinstance(aoi_map, AoiMap):
        raise MapFormatError(f"save_map needs an AoiMap, got {type(aoi_map).__name__}")
    layers = {} if aoi_map.nofly is None else {NOFLY_KEY: aoi_map.nofly}
    atomic_savez(
        path,
        truth=aoi_map.truth,
        detector=aoi_map.detector,
        meta=np.array(json.dumps(aoi_map.meta, sort_keys=True)),
        **layers,
    )


def atomic_savez(path: Path, **arrays: Any) -> None:
    """``np.savez_compressed`` to a temporary file beside ``path``, then ``os.replace`` it."""
    atomic_write(path, lambda handle: np.savez_compressed(handle, **arrays))


def load_map(path: str | Path) -> AoiMap:
    """Read and validate a map file written by :func:`save_map`.

    Raises:
        MapFormatError: the file is missing or not an ``.npz`` archive, a key is missing, an array
            has the wrong dtype or shape, holds NaN or values outside [0, 1], or ``meta`` is not
            a JSON object. The message names the file and the problem.
    """
    path = Path(path)
    if not path.exists():
        raise MapFormatError(f"map file {str(path)!r} does not exist")
    if not path.is_file():
        raise MapFormatError(f"map file {str(path)!r} is not a file")
    _check_container(path)
    try:
        archive = np.load(path, allow_pickle=False)
    except Exception as exc:  # any parse failure of untrusted bytes: a corrupt archive
        raise MapFormatError(
            f"{str(path)!r} is a damaged .npz (zip) archive: {_reason(exc)}"
        ) from exc
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise MapFormatError(
            f"{str(path)!r} holds a single array, not an .npz archive with keys {MAP_KEYS}"
        )
    try:
        return _read_archive(path, archive)
    except MapFormatError:
        raise
    except Exception as exc:  # a damaged member (bad CRC, truncated deflate stream, ...)
        raise MapFormatError(
            f"{str(path)!r} is a damaged .npz (zip) archive: {_reason(exc)}"
        ) from exc


_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")


def _reason(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    if "pickle" in text.lower():  # numpy's own text suggests allow_pickle=True: never do that
        return "it holds pickled (object) data, which aoisearch never loads"
    return text


def _check_container(path: Path) -> None:
    """Tell apart what a file is before numpy guesses (numpy calls any unknown bytes a pickle)."""
    try:
        with path.open("rb") as fh:
            head = fh.read(64)
    except OSError as exc:
        raise MapFormatError(f"map file {str(path)!r} cannot be read: {exc.strerror}") from exc
    if head.startswith(_ZIP_MAGIC):
        return
    if not head:
        raise MapFormatError(f"map file {str(path)!r} is empty (0 bytes); write it again")
    if head.startswith(b"\x93NUMPY"):
        raise MapFormatError(
            f"{str(path)!r} is a single .npy array, not an .npz map archive with keys "
            f"{', '.join(MAP_KEYS)}; write maps with aoisearch.scenario.save_map"
        )
    if head[:1] == b"\x80":  # the PROTO opcode every pickle since protocol 2 starts with
        raise MapFormatError(
            f"{str(path)!r} is a Python pickle, not an .npz map; aoisearch never loads pickles "
            "(they can run code): save the arrays with aoisearch.scenario.save_map"
        )
    kind = "a text file" if _is_text(head) else "not a zip archive"
    raise MapFormatError(
        f"{str(path)!r} is {kind} (it starts with {head[:16]!r}), not an .npz map; an .npz map "
        "is a zip archive written by aoisearch.scenario.save_map or `aoisearch scenario generate`"
    )


def _is_text(head: bytes) -> bool:
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return all(c.isprintable() or c in "\r\n\t" for c in text)


def _read_archive(path: Path, archive: Any) -> AoiMap:
    with archive:
        missing = [key for key in MAP_KEYS if key not in archive.files]
        if missing:
            raise MapFormatError(
                f"{str(path)!r} lacks key(s) {', '.join(missing)}; a map file holds "
                f"{', '.join(MAP_KEYS)} (found: {', '.join(archive.files) or 'nothing'})"
            )
        arrays = []
        for key in MAP_KEYS:
            try:
                arrays.append(archive[key])
            except Exception as exc:  # an object array, a damaged member, a bad header
                raise MapFormatError(
                    f"{str(path)!r}: array {key!r} cannot be read: {_reason(exc)}"
                ) from exc
            if not isinstance(arrays[-1], np.ndarray):  # numpy hands back a non-.npy member raw
                raise MapFormatError(
                    f"{str(path)!r}: member {key}.npy is not a NumPy array file; write maps "
                    "with aoisearch.scenario.save_map"
                )
        truth, detector, meta_raw = arrays
        try:
            nofly = archive[NOFLY_KEY] if NOFLY_KEY in archive.files else None
        except Exception as exc:
            raise MapFormatError(
                f"{str(path)!r}: array {NOFLY_KEY!r} cannot be read: {_reason(exc)}"
            ) from exc
    meta = _parse_meta(path, meta_raw)
    try:
        map_georef(meta)  # older files without the keys load as maps that know no place
        return AoiMap(truth=truth, detector=detector, meta=meta, nofly=nofly)
    except MapFormatError as exc:
        raise MapFormatError(f"{str(path)!r}: {exc}") from exc


def _parse_meta(path: Path, raw: np.ndarray) -> dict:
    if raw.ndim != 0 or raw.dtype.kind not in "US":
        raise MapFormatError(
            f"{str(path)!r}: meta must be a JSON string, got an array of dtype {raw.dtype} "
            f"and shape {raw.shape}"
        )
    text = raw.item()
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapFormatError(f"{str(path)!r}: meta is not valid JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise MapFormatError(
            f"{str(path)!r}: meta must be a JSON object, got {type(meta).__name__}"
        )
    return meta


def load_maps(source: str | Path, *, count: int | None = None, seed: int = 0) -> list[AoiMap]:
    """Load a set of maps from a folder, a file or a preset name.

    Args:
        source: a folder of ``.npz`` maps (read in name order), one ``.npz`` file, or a preset name
            (``aoisearch.scenario.preset_names()``): generator presets are generated from
            ``seed``, ``mining`` is read from the packaged windows.
        count: how many maps; ``None`` means every map of a folder, or the preset's default count
            (20, the paper's test set, for generator presets; 5 for ``mining``). For a folder a
            ``count`` larger than the folder holds is an error.
        seed: base seed of generated presets (ignored for files and ``mining``).

    Raises:
        ConfigError: an unknown preset name (the message lists the presets), or a bad count.
        MapFormatError: a map file is invalid, or a folder holds no ``.npz`` file.
    """
    from aoisearch.scenario.presets import preset_maps, preset_names

    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 0):
        raise ConfigError(f"load_maps count must be a non-negative integer or None, got {count!r}")
    path = Path(source)
    if path.is_dir():
        files = sorted(path.glob("*.npz"))
        if not files:
            raise MapFormatError(f"folder {str(path)!r} holds no .npz map files")
        if count is not None and count > len(files):
            raise ConfigError(
                f"asked for {count} maps but folder {str(path)!r} holds only {len(files)}"
            )
        return [load_map(f) for f in files[: len(files) if count is None else count]]
    if path.is_file() or path.suffix.lower() == ".npz":
        return [load_map(path)]  # a missing .npz gets load_map's "does not exist"
    name = str(source)
    if name in preset_names():
        return preset_maps(name, count=count, seed=seed)
    raise ConfigError(
        f"map source {name!r} is neither an existing folder or .npz file nor a preset; "
        f"presets: {', '.join(preset_names())}"
    )
