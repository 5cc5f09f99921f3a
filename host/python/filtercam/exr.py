# SPDX-License-Identifier: MIT
"""OpenEXR images through libfiltercam's OpenEXR module (host/include/filtercam/exr.h, the OpenEXR C library):
atomic writes of named float / half / uint channels with typed attributes, validated reads.

Attribute types: "string", "int", "double", "v2i", "floatvector" (standard OpenEXR types) and "int64vector",
"doublevector" (user types "int64Vector" / "doubleVector", little-endian, that every OpenEXR reader keeps)."""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, NoReturn

import numpy as np
import numpy.typing as npt

from filtercam.errors import FiltercamError, InputError

ChannelType = Literal["uint", "half", "float"]
Compression = Literal["zip", "none", "rle", "zips", "piz"]
AttrType = Literal["string", "int", "double", "v2i", "floatvector", "int64vector", "doublevector"]
Attr = tuple[str, AttrType, Any]


class ExrError(FiltercamError):
    """An OpenEXR file could not be written or read (the message names the file and the reason)."""


class ExrFormatError(ExrError, InputError):
    """The file is not a complete OpenEXR image of the expected layout (truncated, corrupt, wrong channels)."""


class DiskFullError(ExrError):
    """No space left on the device; nothing was written (the previous file, if any, is unchanged)."""


@dataclass(frozen=True)
class ExrHeader:
    width: int
    height: int
    compression: str
    channels: dict[str, str]        # name → "uint" | "half" | "float", in the file's order
    attrs: dict[str, tuple[str, Any]]  # name → (type, value)
    tile: tuple[int, int] | None = None  # (width, height) of a tiled file's tiles; None for a scanline file

    def attr(self, name: str, kind: AttrType) -> Any:
        """The value of attribute `name`, which must be of type `kind`; ExrFormatError otherwise."""
        if name not in self.attrs:
            raise ExrFormatError(f"attribute {name!r} ({kind}) is missing")
        got, value = self.attrs[name]
        if got != kind:
            raise ExrFormatError(f"attribute {name!r} is a {got}, expected a {kind}")
        return value


def _raise(e: RuntimeError) -> NoReturn:
    from filtercam import _core

    code_text, _, message = str(e).partition("\t")
    codes: dict[str, int] = _core.exr_result_codes
    code = int(code_text) if code_text.lstrip("-").isdigit() else None
    if code == codes["FC_ERR_NO_SPACE"]:
        raise DiskFullError(message) from None
    if code == codes["FC_ERR_FORMAT"]:
        raise ExrFormatError(message) from None
    if code in (codes["FC_ERR_INVALID_ARGUMENT"], codes["FC_ERR_NULL_ARGUMENT"]):
        raise InputError(message) from None
    raise ExrError(message or str(e)) from None


def write(path: str | os.PathLike[str], channels: Sequence[tuple[str, ChannelType, npt.ArrayLike]],
          attrs: Sequence[Attr] = (), compression: Compression = "zip") -> None:
    """Write an image atomically; every channel is a 2-D array [height, width] (float32 for half/float,
    uint32 for uint)."""
    from filtercam import _core

    planes = []
    for name, kind, data in channels:
        a = np.asarray(data)
        want_int = kind == "uint"
        if want_int != bool(np.issubdtype(a.dtype, np.integer)) or (want_int and a.size and a.min() < 0):
            raise InputError(f"{os.fspath(path)}: channel {name!r} ({kind}) needs a "
                             f"{'uint32' if want_int else 'float32'} array, not {a.dtype}")
        planes.append((name, kind, np.ascontiguousarray(a, dtype=np.uint32 if want_int else np.float32)))
    try:
        _core.exr_write(os.fspath(path), planes, list(attrs), compression)
    except RuntimeError as e:
        _raise(e)


def header(path: str | os.PathLike[str]) -> ExrHeader:
    """Size, compression, channels and the free attributes of an image."""
    from filtercam import _core

    try:
        w, h, comp, chans, attrs, (tw, th) = _core.exr_header(os.fspath(path))
    except RuntimeError as e:
        _raise(e)
    return ExrHeader(w, h, comp, dict(chans), {n: (t, v) for n, t, v in attrs}, (tw, th) if tw else None)


def read(path: str | os.PathLike[str], channels: Sequence[tuple[str, ChannelType]],
         region: tuple[int, int, int, int] | None = None) -> list[npt.NDArray[Any]]:
    """The named channels (their types must match the file's) as arrays [height, width] — or only the region
    (x, y, width, height), decoding only the tiles or scanline blocks it overlaps; decodes every pixel it returns,
    so a truncated or corrupt file raises ExrFormatError. Scanline and tiled files alike."""
    from filtercam import _core

    try:
        return list(_core.exr_read(os.fspath(path), list(channels), region))
    except RuntimeError as e:
        _raise(e)


class _PieceWriter:
    """What RowWriter and TileWriter share: the C writer, and its commit when the `with` block ends without an
    exception (an exception discards the file)."""

    def __init__(self, path: str | os.PathLike[str], width: int, height: int,
                 channels: Sequence[tuple[str, ChannelType]], attrs: Sequence[Attr], tile: tuple[int, int]) -> None:
        from filtercam import _core

        self._kinds = [kind for _, kind in channels]
        try:
            self._w = _core.ExrPieceWriter(os.fspath(path), int(width), int(height), list(channels), list(attrs),
                                           int(tile[0]), int(tile[1]))
        except RuntimeError as e:
            _raise(e)

    def _planes(self, planes: Sequence[npt.ArrayLike]) -> list[npt.NDArray[Any]]:
        return [np.ascontiguousarray(p, dtype=np.uint32 if kind == "uint" else np.float32)
                for p, kind in zip(planes, self._kinds)]

    def __enter__(self) -> "_PieceWriter":
        return self

    def __exit__(self, kind: object, *exc: object) -> None:
        if kind is not None:
            self._w.discard()
            return
        try:
            self._w.commit()
        except RuntimeError as e:
            _raise(e)


class RowWriter(_PieceWriter):
    """An uncompressed image written row by row (exr.h fc_exr_rows_*: for images too large to hold): nothing
    appears at `path` until the `with` block ends without an exception (then the file is committed atomically);
    an exception discards it."""

    def __init__(self, path: str | os.PathLike[str], width: int, height: int,
                 channels: Sequence[tuple[str, ChannelType]], attrs: Sequence[Attr] = ()) -> None:
        super().__init__(path, width, height, channels, attrs, (0, 0))

    def write(self, *planes: npt.ArrayLike) -> None:
        """The next rows, one 2-D array [rows, width] per channel (in the order given to the constructor)."""
        try:
            self._w.write(self._planes(planes))
        except RuntimeError as e:
            _raise(e)

    def __enter__(self) -> "RowWriter":
        return self


class TileWriter(_PieceWriter):
    """An uncompressed tiled image (exr.h fc_exr_tiles_*: one level, tiles of tile = (width, height) pixels, cut at
    the right and bottom edges; line order RANDOM_Y) written tile by tile in any order, each tile once: for images
    of which not even one row of tiles can be held. Atomic like RowWriter."""

    def __init__(self, path: str | os.PathLike[str], width: int, height: int,
                 channels: Sequence[tuple[str, ChannelType]], tile: tuple[int, int], attrs: Sequence[Attr] = ()
                 ) -> None:
        if tile[0] < 1 or tile[1] < 1:
            raise InputError(f"{os.fspath(path)}: tile size {tile} is not positive")
        super().__init__(path, width, height, channels, attrs, tile)

    def write(self, tx: int, ty: int, *planes: npt.ArrayLike) -> None:
        """Tile (tx, ty) — pixels [ty·tile_h, …) × [tx·tile_w, …) — one 2-D array [rows, columns] per channel."""
        try:
            self._w.write_tile(int(tx), int(ty), self._planes(planes))
        except RuntimeError as e:
            _raise(e)

    def __enter__(self) -> "TileWriter":
        return self
