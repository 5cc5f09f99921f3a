# SPDX-License-Identifier: MIT
"""IES TM-25-13 ray files (.TM25RAY), little-endian binary: writer, reader, and rays sampled from a light field.

Layout (TM-25-13 Table 4-2): offset 0 the fixed header — "TM25", version 2013, creation method, luminous flux
(lm, f32), radiant flux (W, f32), ray count (u64), date/time (28 bytes), start-position flag, spectral id,
single/min/max wavelength (f32, NaN = none), spectral-table count, additional-item count, additional-text size —
padded to 256 bytes; at 256 eight i32 known-data flags (position, direction, radiant flux, wavelength, luminous
flux, Stokes, tristimulus, spectrum index); at 288 nine UTF-32LE text fields of 1000 code points; at 36 288 the
(here empty) spectral tables, column names and additional text; then one record of float32 columns per ray:
x y z (mm), kx ky kz (unit direction), then the flagged flux column.
"""
from __future__ import annotations

import datetime as _dt
import math
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from filtercam.atomic import atomic_write_bytes
from filtercam.errors import InputError
from filtercam.photometry import _core
from filtercam.photometry.lightfield import SampledLightField

MAGIC = b"TM25"
VERSION = 2013
FLAGS_OFFSET = 256
TEXT_OFFSET = 288
TEXT_FIELDS = 9
TEXT_CHARS = 1000
RAYS_OFFSET = TEXT_OFFSET + TEXT_FIELDS * TEXT_CHARS * 4  # 36 288: no spectral tables, names or extra text
_FIXED = struct.Struct("<4siiffQ28siifffiii")  # the fields of the first 88 bytes
CREATION_SIMULATION, CREATION_MEASUREMENT = 0, 1
TEXT_NAMES = ("name", "manufacturer", "model creator", "ray file creator", "equipment", "camera",
              "operating condition", "additional information", "data reference")


@dataclass(frozen=True)
class RayFile:
    """A TM-25 ray set: rays (n, 7) float32 = x y z kx ky kz flux, the flux kind and the header's metadata."""

    rays: npt.NDArray[np.float32]
    photometric: bool
    total_flux: float
    creation_method: int
    date_time: str
    texts: tuple[str, ...]


def _text_block(texts: tuple[str, ...]) -> bytes:
    out = bytearray()
    for t in texts:
        if len(t) > TEXT_CHARS:
            raise InputError(f"a TM-25 text field holds at most {TEXT_CHARS} characters, not {len(t)}")
        out += t.encode("utf-32-le").ljust(TEXT_CHARS * 4, b"\0")
    return bytes(out)


def header_bytes(n_rays: int, total_flux: float, photometric: bool, creation_method: int, texts: tuple[str, ...],
                 date_time: str | None = None) -> bytes:
    """The 36 288 header bytes of a file with position, direction and one flux column, no spectral data."""
    if len(texts) != TEXT_FIELDS:
        raise InputError(f"TM-25 has {TEXT_FIELDS} text fields, not {len(texts)}")
    stamp = (date_time or _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")).encode("ascii")
    nan = math.nan
    fixed = _FIXED.pack(MAGIC, VERSION, creation_method, total_flux if photometric else nan,
                        nan if photometric else total_flux, n_rays, stamp[:28].ljust(28, b"\0"), 0, 0, nan, nan,
                        nan, 0, 0, 0)
    flags = struct.pack("<8i", 1, 1, 0 if photometric else 1, 0, 1 if photometric else 0, 0, 0, 0)
    return fixed.ljust(FLAGS_OFFSET, b"\0") + flags + _text_block(texts)


def write(path: str | Path, rays: npt.NDArray[np.float32], total_flux: float, photometric: bool,
          creation_method: int = CREATION_MEASUREMENT, texts: tuple[str, ...] | None = None) -> Path:
    """Write rays (n, 7) as a TM-25 file (atomically: nothing is left behind on failure)."""
    r = np.ascontiguousarray(rays, dtype="<f4")
    if r.ndim != 2 or r.shape[1] != 7 or r.shape[0] < 1:
        raise InputError(f"rays must have shape (n >= 1, 7), not {r.shape}")
    head = header_bytes(r.shape[0], total_flux, photometric, creation_method, texts or ("",) * TEXT_FIELDS)
    return atomic_write_bytes(path, b"".join((head, r.data)))  # one copy of the rays


def read(path: str | Path) -> RayFile:
    """Read a TM-25 file with position, direction and one flux column (radiant or luminous), no spectral data."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read {p}: {e.strerror}") from e
    if len(data) < RAYS_OFFSET or data[:4] != MAGIC:
        raise InputError(f"{p}: not a TM-25 ray file (no 'TM25' header)")
    (_, version, creation, lum, rad, n, stamp, _start, spectral, _w1, _w2, _w3, n_spectra, n_items,
     text_size) = _FIXED.unpack_from(data, 0)
    flags = struct.unpack_from("<8i", data, FLAGS_OFFSET)
    if version != VERSION:
        raise InputError(f"{p}: TM-25 version {version}, this reader knows {VERSION}")
    if not (flags[0] and flags[1]) or flags[3] or flags[5] or flags[6] or flags[7] or (flags[2] and flags[4]):
        raise InputError(f"{p}: ray columns {flags} are not position + direction + one flux column")
    if spectral != 0 or n_spectra or n_items or text_size:
        raise InputError(f"{p}: spectral tables, extra columns or extra text are not supported by this reader")
    size = RAYS_OFFSET + 28 * n
    if len(data) != size:
        raise InputError(f"{p}: {len(data)} bytes, but the header's {n} rays need {size}")
    texts = tuple(data[TEXT_OFFSET + k * 4000:TEXT_OFFSET + (k + 1) * 4000].decode("utf-32-le").rstrip("\0")
                  for k in range(TEXT_FIELDS))
    rays = np.frombuffer(data, dtype="<f4", offset=RAYS_OFFSET).reshape(n, 7).astype(np.float32)
    photometric = bool(flags[4])
    return RayFile(rays, photometric, float(lum if photometric else rad), int(creation),
                   stamp.rstrip(b"\0").decode("ascii", "replace"), texts)


def sample(lf: SampledLightField, count: int, seed: int = 0, origin_z: float = 0.0, threads: int | None = None
           ) -> tuple[npt.NDArray[np.float32], float, float]:
    """`count` rays importance-sampled from the light field (position on the plane z = origin_z ≥ 0 that bounds
    the emitter's half-space from below, direction, equal fluxes summing to the light field's flux); returns
    (rays, flux, flux of the negative samples left out)."""
    if count < 1:
        raise InputError(f"the number of rays must be at least 1, not {count}")
    if not (math.isfinite(origin_z) and origin_z >= 0):
        raise InputError(f"the rays start on a plane z = origin_z >= 0 (at or above S), not {origin_z}")
    return _core.sample_rays(lf, count, seed, origin_z, threads)


def export(path: str | Path, lf: SampledLightField, count: int, seed: int = 0, origin_z: float = 0.0,
           measured: bool = True, threads: int | None = None, description: str = "") -> tuple[Path, float]:
    """Sample and write a ray file; returns (path, flux written)."""
    rays, flux, _ = sample(lf, count, seed, origin_z, threads)
    texts = ("filtercam light field", "", "filtercam", "filtercam", "filtercam Setup-3 light-field scanner", "",
             "", description or f"{count} rays importance-sampled from the light field",
             f"world frame of filtercam (docs/theory.md): light travels toward -z; rays start on z = {origin_z} mm")
    return write(path, rays, flux, lf.quantity == "luminance",
                 CREATION_MEASUREMENT if measured else CREATION_SIMULATION, texts), flux
