# SPDX-License-Identifier: MIT
"""Where a reconstruction reads head rows from and writes light-field rows to (docs/reconstruction.md §3).

Two small protocols keep the reconstruction independent of the data-set format: :class:`HeadRows` gives the
images of one head row m (shape (ny, rows, cols)), or of a range of its head columns, on request;
:class:`LightFieldRows` takes one finished output row P, or a range of its output columns (a tile's part of it).
Both must be picklable (they travel to Dask workers) and safe to use from several processes at once on
different rows. :class:`RawHeadRows` / :class:`RawLightFieldRows` implement them on raw little-endian float32
files in C order (nx, ny, rows, cols) — a synthetic store for tests and benchmarks; the scan data set (OpenEXR per
position) plugs in by implementing the same two methods.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError

F32 = np.dtype("<f4")
Columns = tuple[int, int]  # a range [first, end) of head or output columns


class HeadRows(Protocol):
    """A scan's images, readable one head row at a time (nx head rows of ny images of height × width)."""

    @property
    def nx(self) -> int: ...

    @property
    def ny(self) -> int: ...

    @property
    def height(self) -> int: ...

    @property
    def width(self) -> int: ...

    @property
    def has_variance(self) -> bool: ...

    def read(self, m: int, columns: Columns | None = None
             ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32] | None]:
        """Images (ny, rows, cols) of head row m — or only its head columns n in [first, end) = `columns` — and their
        variance (None without)."""
        ...


class LightFieldRows(Protocol):
    """Receives finished light-field rows; writing the same row twice must leave the same result."""

    def write(self, index: int, values: npt.NDArray[np.float32], variance: npt.NDArray[np.float32] | None,
              first_column: int = 0) -> None:
        """Store output row `index` (values and variance of shape (out_ny, rows, cols)), or the part of it from output
        column `first_column` on that `values` holds."""
        ...


def _read_block(path: str, offset: int, count: int) -> npt.NDArray[np.float32]:
    fd = os.open(path, os.O_RDONLY)
    try:
        buf = bytearray(count * 4)
        view, done = memoryview(buf), 0
        while done < len(buf):
            n = os.preadv(fd, [view[done:]], offset + done)
            if n == 0:
                raise InputError(f"{path}: ends before byte {offset + len(buf)} (truncated data set?)")
            done += n
    finally:
        os.close(fd)
    return np.frombuffer(buf, dtype=F32)


def _write_block(path: str, offset: int, data: npt.NDArray[np.float32]) -> None:
    raw = np.ascontiguousarray(data, dtype=F32).data.cast("B")
    fd = os.open(path, os.O_WRONLY)
    try:
        done = 0
        while done < len(raw):
            done += os.pwrite(fd, raw[done:], offset + done)
    finally:
        os.close(fd)


@dataclass(frozen=True)
class RawHeadRows:
    """Head rows from raw float32 files of shape (nx, ny, height, width): `path`, optionally `variance_path`."""

    path: str
    nx: int
    ny: int
    height: int
    width: int
    variance_path: str | None = None

    def __post_init__(self) -> None:
        want = self.nx * self.ny * self.height * self.width * 4
        for p in (self.path, self.variance_path):
            if p is not None and os.path.getsize(p) != want:
                raise InputError(f"{p}: {os.path.getsize(p)} bytes, expected {want} for shape "
                                 f"({self.nx}, {self.ny}, {self.height}, {self.width}) float32")

    @property
    def has_variance(self) -> bool:
        return self.variance_path is not None

    def read(self, m: int, columns: Columns | None = None
             ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32] | None]:
        first, end = columns or (0, self.ny)
        if not 0 <= m < self.nx or not 0 <= first < end <= self.ny:
            raise InputError(f"head row {m}, columns [{first}, {end}) are outside [0, {self.nx}) × [0, {self.ny})")
        image = self.height * self.width
        at, n = (m * self.ny + first) * image * 4, (end - first) * image
        shape = (end - first, self.height, self.width)
        e = _read_block(self.path, at, n).reshape(shape)
        v = None if self.variance_path is None else _read_block(self.variance_path, at, n).reshape(shape)
        return e, v


@dataclass(frozen=True)
class RawLightFieldRows:
    """Light-field rows into raw float32 files of shape (out_nx, out_ny, height, width), written in place."""

    path: str
    out_nx: int
    out_ny: int
    height: int
    width: int
    variance_path: str | None = None

    @classmethod
    def create(cls, path: str, out_nx: int, out_ny: int, height: int, width: int,
               variance_path: str | None = None) -> RawLightFieldRows:
        """Make the files (sparse, full size) and return the store."""
        size = out_nx * out_ny * height * width * 4
        for p in (path, variance_path):
            if p is not None:
                with open(p, "wb") as f:
                    f.truncate(size)
        return cls(path, out_nx, out_ny, height, width, variance_path)

    def write(self, index: int, values: npt.NDArray[np.float32], variance: npt.NDArray[np.float32] | None,
              first_column: int = 0) -> None:
        image = self.height * self.width
        if not 0 <= index < self.out_nx or not 0 <= first_column < self.out_ny or values.size % image \
                or first_column + values.size // image > self.out_ny:
            raise InputError(f"output row {index}, {values.size // image} columns from {first_column}: outside "
                             f"[0, {self.out_nx}) × [0, {self.out_ny})")
        at = (index * self.out_ny + first_column) * image * 4
        _write_block(self.path, at, values)
        if self.variance_path is not None and variance is not None:
            _write_block(self.variance_path, at, variance)

    def sync(self) -> None:
        """fsync the files (the data is on disk when this returns)."""
        for p in (self.path, self.variance_path):
            if p is not None:
                fd = os.open(p, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
