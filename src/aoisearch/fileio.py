"""Writing results safely: one atomic-write helper, and ``--out`` checked before any work.

Every result file of aoisearch (maps, summary.json, curves.npz, reports, plots, flight plans,
checkpoints) goes through :func:`atomic_write`: the bytes go to a temporary file beside the target,
are flushed and ``fsync``-ed, get the permissions an ordinary ``open()`` would give (0666 minus the
umask, so 0644 under the usual umask 022; ``mkstemp`` alone makes them 0600), and replace the target
with one ``os.replace`` — a reader never sees half a file, and a kill leaves the old file or the new
one, never a mix.

:func:`check_out_dir` and :func:`check_out_file` are called by every command before it flies a
mission, so that an ``--out`` that cannot be written is refused at once, not after the work.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path
from typing import IO

from aoisearch.errors import ConfigError


def umask() -> int:
    """The process's umask (read by setting and restoring it: POSIX offers no plain getter)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a new file gets from ``open()``: 0o666 without the process's umask bits."""
    return 0o666 & ~umask()


def fsync_dir(path: str | Path) -> None:
    """Flush a folder's entries (a rename inside it) to disk; a no-op where unsupported."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], object]) -> Path:
    """Write ``path`` through a temporary sibling, ``fsync`` and ``os.replace``; returns the path.

    Args:
        path: the file to (re)place; its folder is created if missing.
        write: called with the open binary temporary file.
    """

    def write_file(tmp: str) -> None:
        with open(tmp, "wb") as handle:
            write(handle)

    return atomic_write_via(path, write_file)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write` of UTF-8 text."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda f: f.write(data))


def atomic_write_via(path: str | Path, write: Callable[[str], object]) -> Path:
    """:func:`atomic_write` for writers that want a file *name* (safetensors, matplotlib).

    ``write`` gets the temporary file's path (it keeps ``path``'s suffix, so that writers that
    choose a format by suffix, as ``savefig`` does, choose the right one).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        with suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def _first_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def _check_writable_folder(folder: Path, what: str, option: str) -> None:
    probe = _first_existing(folder)
    if not probe.is_dir():
        raise ConfigError(
            f"{option} {str(folder)!r}: {str(probe)!r} is an existing file, not a folder; "
            f"give {what} under a folder"
        )
    try:  # a real probe: os.access says yes to root on a read-only file system
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise ConfigError(
            f"{option} {str(folder)!r}: the folder {str(probe)!r} is not writable "
            f"({exc.strerror}); choose another place or fix its permissions"
        ) from exc


def check_out_dir(path: str | Path, option: str = "--out") -> Path:
    """Refuse an output folder that cannot be created or written, before any work is done.

    Raises:
        ConfigError: ``path`` is an existing file, or it (or the nearest existing folder above
            it) is not writable.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(
            f"{option} {str(path)!r} is an existing file; give a folder (it is created if missing)"
        )
    _check_writable_folder(path, "a folder", option)
    return path


def check_out_file(path: str | Path, option: str = "--out") -> Path:
    """Refuse an output file that cannot be written, before any work is done.

    Raises:
        ConfigError: ``path`` is a folder, or its folder cannot be created or written.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {str(path)!r} is a folder; give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        # os.replace could still swap it in a writable folder, but the user said read-only
        raise ConfigError(f"{option} {str(path)!r} exists and is read-only; remove it first")
    _check_writable_folder(path.parent, "the file", option)
    return path
