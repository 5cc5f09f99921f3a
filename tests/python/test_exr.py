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
