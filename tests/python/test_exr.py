# SPDX-License-Identifier: MIT
"""filtercam.exr (the OpenEXR C module through _core): what it writes, the OpenEXR Python package and exrheader
read; damaged files and a full disk are clear errors that leave nothing behind."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from filtercam import exr

RNG = np.random.default_rng(7)
# smooth, so that ZIP compresses it: OpenEXR stores a chunk raw when compression does not shrink it, and raw data
# carries no checksum (the data set's manifest records a SHA-256 of every file for that reason)
E = np.add.outer(np.arange(19), np.arange(33)).astype(np.float32) / 64
VAR = (RNG.random((19, 33), dtype=np.float32) * 1e-3).astype(np.float32)
RAW = RNG.integers(0, 2**32, (19, 33), dtype=np.uint32)
ATTRS: list[exr.Attr] = [
    ("filtercam:position", "v2i", (3, -1)),
    ("filtercam:pass", "string", "positive"),
    ("filtercam:pass_index", "int", 1),
    ("filtercam:exposures_s", "doublevector", [1e-4, 1e-3, 1e-2]),
    ("filtercam:timestamps_ns", "int64vector", [2**62 + 1, 5, -7]),
    ("filtercam:gain", "double", 1.0 / 3.0),
    ("filtercam:head_mm", "floatvector", [1.5, -2.25]),
]


def _write(path: Path) -> None:
    exr.write(path, [("E", "float", E), ("var", "float", VAR), ("raw", "uint", RAW)], ATTRS)


def test_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "p.exr"
    _write(path)
    h = exr.header(path)
    assert (h.width, h.height, h.compression) == (33, 19, "zip")
    assert h.channels == {"E": "float", "raw": "uint", "var": "float"}
    for name, kind, value in ATTRS:
        got = h.attr(name, kind)
        assert (list(got) if isinstance(got, (list, tuple)) else got) == (
            list(value) if isinstance(value, (list, tuple)) else value)  # exact: 1/3 and 2**62 + 1 included
    e, raw, var = exr.read(path, [("E", "float"), ("raw", "uint"), ("var", "float")])
    assert np.array_equal(e, E) and np.array_equal(raw, RAW) and np.array_equal(var, VAR)
    with pytest.raises(exr.ExrFormatError, match="is a int, expected a double"):
        h.attr("filtercam:pass_index", "double")
    with pytest.raises(exr.ExrFormatError, match='"nope" is missing'):
        exr.read(path, [("nope", "float")])


def test_openexr_package_reads_it(tmp_path: Path) -> None:
    path = tmp_path / "p.exr"
    _write(path)
    with OpenEXR.File(str(path)) as f:
        header = f.header()
        channels = f.channels()
        assert np.array_equal(channels["E"].pixels, E)
        assert np.array_equal(channels["var"].pixels, VAR)
        assert np.array_equal(channels["raw"].pixels, RAW)
        assert tuple(header["filtercam:position"]) == (3, -1)
        assert header["filtercam:pass"] == "positive"
        assert header["filtercam:gain"] == 1.0 / 3.0
        assert header["compression"] == OpenEXR.ZIP_COMPRESSION
        # the 64-bit vectors are user-typed: kept and listed as opaque attributes
        assert "filtercam:exposures_s" in header


@pytest.mark.skipif(shutil.which("exrheader") is None, reason="exrheader (Debian package openexr) not installed")
def test_exrheader_reads_it(tmp_path: Path) -> None:
    path = tmp_path / "p.exr"
    _write(path)
    out = subprocess.run(["exrheader", str(path)], check=True, capture_output=True, text=True).stdout
    assert "filtercam:position (type v2i): (3 -1)" in out
    assert "filtercam:timestamps_ns (type int64Vector" in out


@pytest.mark.parametrize("cut", [10, 400, -1])
def test_truncated_file_refused(tmp_path: Path, cut: int) -> None:
    path = tmp_path / "p.exr"
    _write(path)
    data = path.read_bytes()
    bad = tmp_path / "bad.exr"
    bad.write_bytes(data[:cut])
    with pytest.raises(exr.ExrFormatError, match=str(bad)):
        exr.header(bad)
        exr.read(bad, [("E", "float")])


def test_corrupt_pixels_refused(tmp_path: Path) -> None:
    path = tmp_path / "p.exr"
    _write(path)
    data = bytearray(path.read_bytes())
    data[-30] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(exr.ExrFormatError, match="truncated or corrupt"):
        exr.read(path, [("E", "float"), ("raw", "uint"), ("var", "float")])


def test_bad_description_is_input_error(tmp_path: Path) -> None:
    with pytest.raises(exr.InputError, match="needs a uint32 array"):
        exr.write(tmp_path / "x.exr", [("raw", "uint", E)])
    with pytest.raises(exr.InputError, match="unknown attribute type"):
        exr.write(tmp_path / "x.exr", [("E", "float", E)], [("a", "matrix", 1)])  # type: ignore[list-item]
    assert list(tmp_path.iterdir()) == []


def test_row_writer_equals_a_whole_image_write(tmp_path: Path) -> None:
    whole, rows = tmp_path / "whole.exr", tmp_path / "rows.exr"
    exr.write(whole, [("var", "float", VAR), ("E", "float", E), ("raw", "uint", RAW)], ATTRS, compression="none")
    with exr.RowWriter(rows, 33, 19, [("var", "float"), ("E", "float"), ("raw", "uint")], ATTRS) as w:
        for a, b in ((0, 1), (1, 8), (8, 8), (8, 19)):  # batches of any size, an empty one included
            w.write(VAR[a:b], E[a:b], RAW[a:b])
        assert not rows.exists()  # nothing at the destination before the commit
    got = exr.read(rows, [("E", "float"), ("var", "float"), ("raw", "uint")])
    assert all(np.array_equal(g, w) for g, w in zip(got, (E, VAR, RAW)))
    assert exr.header(rows) == exr.header(whole)
    assert OpenEXR.File(str(rows)).header()["compression"] == OpenEXR.NO_COMPRESSION
    if shutil.which("exrcheck"):
        subprocess.run(["exrcheck", str(rows)], check=True, capture_output=True)


def test_row_writer_incomplete_or_failed_leaves_nothing(tmp_path: Path) -> None:
    path = tmp_path / "lf.exr"
    with pytest.raises(exr.ExrError, match="only 18 of 19 rows were written"):
        with exr.RowWriter(path, 33, 19, [("E", "float")]) as w:
            w.write(E[:18])
    with pytest.raises(exr.ExrError, match="2 more rows do not fit"):
        with exr.RowWriter(path, 33, 19, [("E", "float")]) as w:
            w.write(E)
            w.write(E[:2])
    with pytest.raises(exr.InputError, match="needs 3 rows of 33 float32 values"):
        with exr.RowWriter(path, 33, 19, [("E", "float"), ("var", "float")]) as w:
            w.write(E[:3], VAR[:3, :5])
    with pytest.raises(KeyboardInterrupt):
        with exr.RowWriter(path, 33, 19, [("E", "float")]) as w:
            w.write(E[:4])
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []  # no file, no temporary file


def _write_tiles(path: Path, order: list[tuple[int, int]]) -> None:
    """E, VAR, RAW (33 × 19) as tiles of 8 × 5 (cut at the right and bottom edges) in the given order."""
    with exr.TileWriter(path, 33, 19, [("var", "float"), ("E", "float"), ("raw", "uint")], (8, 5), ATTRS) as w:
        for tx, ty in order:
            rows, cols = slice(5 * ty, 5 * ty + 5), slice(8 * tx, 8 * tx + 8)
            w.write(tx, ty, VAR[rows, cols], E[rows, cols], RAW[rows, cols])
        assert not path.exists()  # nothing at the destination before the commit


def test_tile_writer_round_trip_in_any_order(tmp_path: Path) -> None:
    path = tmp_path / "tiles.exr"
    order = [(tx, ty) for ty in range(4) for tx in range(5)]
    _write_tiles(path, order[::-1][3:] + order[::-1][:3])  # neither row-major nor its reverse
    h = exr.header(path)
    assert h.tile == (8, 5) and (h.width, h.height) == (33, 19) and h.compression == "none"
    _write(tmp_path / "lines.exr")
    assert h.attrs == exr.header(tmp_path / "lines.exr").attrs and exr.header(tmp_path / "lines.exr").tile is None
    assert h.attr("filtercam:timestamps_ns", "int64vector") == [2**62 + 1, 5, -7]
    got = exr.read(path, [("E", "float"), ("var", "float"), ("raw", "uint")])
    assert all(np.array_equal(g, w) for g, w in zip(got, (E, VAR, RAW)))
    for x, y, w, hh in ((3, 2, 20, 11), (8, 5, 8, 5), (32, 18, 1, 1)):  # across tiles, one tile, the last pixel
        e, raw = exr.read(path, [("E", "float"), ("raw", "uint")], (x, y, w, hh))
        assert np.array_equal(e, E[y:y + hh, x:x + w]) and np.array_equal(raw, RAW[y:y + hh, x:x + w])
    with pytest.raises(exr.InputError, match="not inside the 33x19 image"):
        exr.read(path, [("E", "float")], (30, 0, 4, 1))
    # the OpenEXR package (the C++ library) reads the pixels; exrheader lists the tile description
    f = OpenEXR.File(str(path))
    assert np.array_equal(f.channels()["E"].pixels, E) and np.array_equal(f.channels()["raw"].pixels, RAW)
    assert f.header()["lineOrder"] == OpenEXR.RANDOM_Y
    if shutil.which("exrheader"):
        out = subprocess.run(["exrheader", str(path)], check=True, capture_output=True, text=True).stdout
        assert "tile size 8 by 5 pixels" in out and "single level" in out
    if shutil.which("exrcheck"):
        subprocess.run(["exrcheck", str(path)], check=True, capture_output=True)


def test_tile_writer_refuses_and_leaves_nothing(tmp_path: Path) -> None:
    path = tmp_path / "tiles.exr"
    with pytest.raises(exr.ExrError, match="1 of 20 tiles are not written"):
        _write_tiles(path, [(tx, ty) for ty in range(4) for tx in range(5)][1:])
    with pytest.raises(exr.ExrError, match=r"tile \(1, 0\) is already written"):
        _write_tiles(path, [(1, 0), (1, 0)])
    with pytest.raises(exr.InputError, match=r"tile \(5, 0\) is outside"):
        _write_tiles(path, [(5, 0)])
    with pytest.raises(exr.InputError, match="needs 5 rows of 1 float32 values"):  # the right edge tile is 1 wide
        with exr.TileWriter(path, 33, 19, [("E", "float")], (8, 5)) as w:
            w.write(4, 0, E[:5, :8])
    with pytest.raises(KeyboardInterrupt):
        with exr.TileWriter(path, 33, 19, [("E", "float")], (8, 5)) as w:
            w.write(0, 0, E[:5, :8])
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []  # no file, no temporary file


@pytest.mark.parametrize("cut", [0.5, 0.99])
def test_truncated_or_damaged_tiled_file_is_format_error(tmp_path: Path, cut: float) -> None:
    path, bad = tmp_path / "tiles.exr", tmp_path / "bad.exr"
    _write_tiles(path, [(tx, ty) for ty in range(4) for tx in range(5)])
    data = path.read_bytes()
    bad.write_bytes(data[:int(len(data) * cut)])
    with pytest.raises(exr.ExrFormatError, match="bad.exr"):
        exr.read(bad, [("E", "float")])
    # the first chunk's tile coordinates (right after the 20 offsets) point outside the image
    start = len(data) - sum(20 + min(8, 33 - 8 * tx) * min(5, 19 - 5 * ty) * 12
                            for ty in range(4) for tx in range(5))
    bad.write_bytes(data[:start] + b"\x7f\x7f\x7f\x7f" + data[start + 4:])
    with pytest.raises(exr.ExrFormatError, match="truncated or corrupt"):
        exr.read(bad, [("E", "float")])
