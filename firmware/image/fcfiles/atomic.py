# SPDX-License-Identifier: MIT
"""Atomic file output: write to a temporary file in the target directory, fsync it, rename it over the target,
then fsync the directory. A crash or an error leaves either the old file or the new one, never a torn file."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from fcfiles.errors import InputError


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


SET_MARKER = "filtercam-outputs.txt"


class OutputSet:
    """A folder of output files written as one set: files go to a hidden temporary folder next to `target`, and
    commit() puts the complete set in place. An interrupted or failed run leaves the previous complete set (or
    nothing) and no temporary folder. An existing `target` is replaced only if it is empty or holds exactly a set
    this class wrote (listed in its SET_MARKER file), so a folder of unrelated files is never deleted.

    with OutputSet(out) as s:       # InputError at once if `out` cannot be written
        write(s.path / "a.npz")     # any number of files in s.path
        s.commit()                  # without commit() the temporary folder is removed"""

    def __init__(self, target: str | os.PathLike[str]) -> None:
        self.target = Path(target)
        self.parent = self.target.parent if str(self.target.parent) else Path(".")
        self._check_replaceable()
        try:
            self.parent.mkdir(parents=True, exist_ok=True)
            self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".tmp", dir=self.parent))
        except OSError as e:
            raise InputError(f"cannot write the output folder {self.target}: {e.strerror}") from e
        self._committed = False

    def _check_replaceable(self) -> None:
        if not self.target.exists():
            return
        if not self.target.is_dir():
            raise InputError(f"{self.target} exists and is not a folder: choose another output folder")
        present = {p.name for p in self.target.iterdir()}
        marker = self.target / SET_MARKER
        listed = set(marker.read_text(encoding="utf-8").split("\n")) | {SET_MARKER} if marker.is_file() else set()
        if present and not present <= listed:
            other = sorted(present - listed)[:3]
            raise InputError(f"the output folder {self.target} holds files this command did not write "
                             f"({', '.join(other)}): choose an empty or new folder")

    def __enter__(self) -> "OutputSet":
        return self

    def commit(self) -> Path:
        """Fsync every file, then swap the set into place (signals deferred for the two renames)."""
        import shutil
        import signal

        names = sorted(p.name for p in self.path.iterdir())
        (self.path / SET_MARKER).write_text("\n".join(names), encoding="utf-8")
        for p in self.path.iterdir():
            with open(p, "rb") as f:
                os.fsync(f.fileno())
        _fsync_directory(self.path)
        old = self.parent / f".{self.target.name}.old-{os.getpid()}"
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            had_old = self.target.exists()
            if had_old:
                os.rename(self.target, old)
            try:
                os.rename(self.path, self.target)
            except OSError as e:
                if had_old:
                    os.rename(old, self.target)
                raise InputError(f"cannot put the output folder {self.target} in place: {e.strerror}") from e
            self._committed = True
            _fsync_directory(self.parent)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        shutil.rmtree(old, ignore_errors=True)
        return self.target

    def __exit__(self, *exc: object) -> None:
        if not self._committed:
            import shutil

            shutil.rmtree(self.path, ignore_errors=True)
