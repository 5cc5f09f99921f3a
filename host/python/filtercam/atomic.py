# SPDX-License-Identifier: MIT
"""Atomic file output: write to a temporary file in the target directory, fsync it, rename it over the target,
then fsync the directory. A crash or an error leaves either the old file or the new one, never a torn file."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from filtercam.errors import InputError


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Atomically replace `path` with `data`; returns the final path. Raises InputError if the directory is unusable."""
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"output directory does not exist: {directory}")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as e:
        raise InputError(f"cannot create a file in {directory}: {e.strerror}") from e
    try:
        os.fchmod(fd, 0o666 & ~_current_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        raise
    _fsync_directory(directory)
    return target


def atomic_write_files(files: list[tuple[Path, bytes]]) -> None:
    """Write several files all or nothing as far as a rename allows: every temporary file is written and synced
    first, then all are renamed; a failure before the renames leaves no file behind."""
    staged: list[tuple[str, Path]] = []
    current: Path | None = None
    try:
        for target, data in files:
            current = target
            directory = target.parent if str(target.parent) else Path(".")
            fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
            staged.append((tmp_name, target))
            os.fchmod(fd, 0o666 & ~_current_umask())
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
    except OSError as e:
        for tmp_name, _ in staged:
            os.unlink(tmp_name)
        raise InputError(f"cannot write {current}: {e.strerror}") from e
    for tmp_name, target in staged:
        os.replace(tmp_name, target)
    for directory in {target.parent for _, target in staged}:
        _fsync_directory(directory)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Atomically replace `path` with UTF-8 `text`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _current_umask() -> int:
    """The process umask (mkstemp creates 0600 files; the result should get the usual permissions)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_directory(directory: Path) -> None:
    """Make the rename durable (best effort on filesystems that refuse directory fsync)."""
    try:
        dfd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)
