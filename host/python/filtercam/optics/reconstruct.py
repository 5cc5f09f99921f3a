# SPDX-License-Identifier: MIT
"""Light-field reconstruction over a whole Setup-3 scan: exact (paper Eq. 7) or approximate (Eq. 11–12).

Input: ``images[m, n, row, col]`` — one sensor image per head position (float32; pixel value = the pixel-area
average of the irradiance, in the normalisation of docs/theory.md §3), optionally a per-pixel variance of the same
shape. Output: a :class:`LightField` whose ``values[P, Q, j, i]`` is L̃ at output position (x_P, y_Q) in the
direction (a_i, b_j) = (s_i, t_j)/d of pixel (i, j) — values, not basis coefficients (docs/bases.md §6).

The work is done by the C library (multithreaded, GIL released, input zero-copy when it already is float32);
:func:`reconstruct_numpy` is a straightforward numpy transcription of the same formulas (box sensor basis), kept as
an independent cross-check and as the baseline of bench/optics.
"""
from __future__ import annotations

import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Literal, Union, cast

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics import aligned
from filtercam.optics.bases import BASES, BasisName

Mode = Literal["exact", "approx"]
Edge = Literal["nan", "zero"]


@dataclass(frozen=True)
class ScanGeometry:
    """Scan geometry (mm): grid spacing h, filter–sensor distance d, pixel pitch, filter centre of head (0, 0)."""

    h: float
    d: float
    pitch_x: float
    pitch_y: float
    x0: float = 0.0
    y0: float = 0.0


@dataclass(frozen=True)
class OutputGrid:
    """Output positions x_P = x0 + P·step_x (P < nx), y_Q = y0 + Q·step_y (Q < ny), in mm."""

    x0: float
    y0: float
    step_x: float
    step_y: float
    nx: int
    ny: int

    @classmethod
    def heads(cls, geometry: ScanGeometry, nx: int, ny: int, refine: int = 1) -> OutputGrid:
        """The head grid (refine = 1) or a grid `refine` times finer spanning the same positions."""
        if refine < 1:
            raise InputError(f"refine must be ≥ 1, not {refine}")
        step = geometry.h / refine
        return cls(geometry.x0, geometry.y0, step, step, (nx - 1) * refine + 1, (ny - 1) * refine + 1)


@dataclass(frozen=True)
class LightField:
    """A reconstructed light field on (positions × directions) with its metadata.

    values[P, Q, j, i] = L̃(x_P, y_Q, a_i, b_j) in W·m⁻²·sr⁻¹ (NaN where undetermined, edge="nan");
    variance: the propagated variance (same shape) or None; positions_x[P], positions_y[Q] in mm;
    directions_a[i] = s_i/d, directions_b[j] = t_j/d (slopes).
    """

    values: npt.NDArray[np.float32]
    variance: npt.NDArray[np.float32] | None
    positions_x: npt.NDArray[np.float64]
    positions_y: npt.NDArray[np.float64]
    directions_a: npt.NDArray[np.float64]
    directions_b: npt.NDArray[np.float64]
    mode: Mode
    basis: BasisName
    sensor_basis: BasisName
    d: float


def _as_images(a: Any, name: str) -> npt.NDArray[np.float32]:
    arr = np.asarray(a)
    if arr.ndim != 4:
        raise InputError(f"{name} must have 4 dimensions (m, n, rows, cols), not shape {arr.shape}")
    if arr.dtype != np.float32:
        if not np.issubdtype(arr.dtype, np.floating) and not np.issubdtype(arr.dtype, np.integer):
            raise InputError(f"{name} must be numeric, not {arr.dtype}")
        arr = arr.astype(np.float32)
    return arr


def _directions(n: int, pitch: float, d: float) -> npt.NDArray[np.float64]:
    return (np.arange(n) + 0.5 - 0.5 * n) * pitch / d


def inverse_g(geometry: ScanGeometry, rows: int, cols: int) -> npt.NDArray[np.float64]:
    """1/G = d²(1 + a² + b²)² at the pixel centres [row, col]: the exact reconstruction's factor (Eq. 7)."""
    a = _directions(cols, geometry.pitch_x, geometry.d)
    b = _directions(rows, geometry.pitch_y, geometry.d)
    return np.asarray(geometry.d**2 * (1.0 + a[None, :] ** 2 + b[:, None] ** 2) ** 2)


def reconstruct(
    images: npt.ArrayLike,
    geometry: ScanGeometry,
    *,
    basis: BasisName = "hat",
    mode: Mode = "exact",
    variance: npt.ArrayLike | None = None,
    sensor_basis: BasisName = "box",
    edge: Edge = "nan",
    output: OutputGrid | None = None,
    threads: int | None = None,
    out: npt.NDArray[np.float32] | None = None,
    out_variance: npt.NDArray[np.float32] | None = None,
) -> LightField:
    """Reconstruct the light field of a scan (docs/bases.md §5).

    basis: Φ on S (the filters were its duals); mode: "exact" (Eq. 7) or "approx" (Eq. 11–12); variance:
    per-pixel variance of `images` (pixels independent) → propagated variance; sensor_basis: the basis on the pixel
    grid ("box": pixel values are the coefficients; others are deconvolved from the pixel averages, no variance);
    edge: "nan" marks samples needing unmeasured data, "zero" treats missing data as 0; output: the positions
    (default: the head grid); threads: worker threads (default: all CPUs; the result does not depend on it);
    out, out_variance: optional float32 arrays of shape (P, Q, rows, cols) (any strides) to write into instead of
    allocating — saves the page faults of a fresh array on repeated calls; with rows that start on a cache line
    (:func:`filtercam.optics.aligned.empty`, as the arrays this call allocates) the sum streams its stores.
    """
    e = _as_images(images, "images")
    var = None if variance is None else _as_images(variance, "variance")
    if var is not None and var.shape != e.shape:
        raise InputError(f"variance shape {var.shape} differs from images shape {e.shape}")
    if basis not in BASES or sensor_basis not in BASES:
        raise InputError(f"unknown basis {basis!r} / {sensor_basis!r}; choose from {', '.join(BASES)}")
    nx, ny, height, width = e.shape
    grid = output or OutputGrid.heads(geometry, nx, ny)
    nthreads = threads if threads is not None else (os.cpu_count() or 1)
    for name, arr in (("out", out), ("out_variance", out_variance)):
        if arr is not None and (not isinstance(arr, np.ndarray) or arr.dtype != np.float32 or not arr.flags.writeable):
            raise InputError(f"{name} must be a writable float32 numpy array")
    shape = (grid.nx, grid.ny, height, width)
    if out is None:
        out = aligned.empty(shape, np.float32)
    if out_variance is None and var is not None:
        out_variance = aligned.empty(shape, np.float32)
    from filtercam import _core

    values, out_var = _core.reconstruct(
        e, var, geometry.h, geometry.d, geometry.x0, geometry.y0, geometry.pitch_x, geometry.pitch_y, mode, basis,
        sensor_basis, int(nthreads), edge, grid.x0, grid.y0, grid.step_x, grid.step_y, int(grid.nx), int(grid.ny),
        out, out_variance)
    return LightField(
        values=cast(npt.NDArray[np.float32], values),
        variance=cast("npt.NDArray[np.float32] | None", out_var),
        positions_x=grid.x0 + np.arange(grid.nx) * grid.step_x,
        positions_y=grid.y0 + np.arange(grid.ny) * grid.step_y,
        directions_a=_directions(width, geometry.pitch_x, geometry.d),
        directions_b=_directions(height, geometry.pitch_y, geometry.d),
        mode=mode,
        basis=basis,
        sensor_basis=sensor_basis,
        d=geometry.d,
    )


HeadRow = Union[npt.ArrayLike, tuple[npt.ArrayLike, npt.ArrayLike]]


@dataclass(frozen=True)
class LightFieldRow:
    """One finished output row of a streaming reconstruction: values[Q, j, i] = L̃(x_P, y_Q, a_i, b_j).

    values / variance are views of buffers the stream reuses for the next row: copy them to keep them.
    """

    index: int
    position_x: float
    values: npt.NDArray[np.float32]
    variance: npt.NDArray[np.float32] | None


def _block_buffer(given: npt.NDArray[np.float32] | None, name: str,
                  shape: tuple[int, ...]) -> npt.NDArray[np.float32]:
    """The caller's output block buffer after checking it, or a new one (rows on cache lines: aligned.empty)."""
    if given is None:
        return aligned.empty(shape, np.float32)
    if not isinstance(given, np.ndarray) or given.dtype != np.float32 or not given.flags.writeable \
            or given.shape != shape:
        raise InputError(f"{name} must be a writable float32 array of shape {shape}")
    return given


def _as_row(a: Any, name: str) -> npt.NDArray[np.float32]:
    arr = np.asarray(a)
    if arr.ndim != 3:
        raise InputError(f"{name} must have 3 dimensions (n, rows, cols), not shape {arr.shape}")
    return arr if arr.dtype == np.float32 else arr.astype(np.float32)


def stream(
    rows: Iterable[HeadRow],
    geometry: ScanGeometry,
    nx: int,
    *,
    basis: BasisName = "hat",
    mode: Mode = "exact",
    with_variance: bool = False,
    sensor_basis: BasisName = "box",
    edge: Edge = "nan",
    output: OutputGrid | None = None,
    threads: int | None = None,
    copy: bool = False,
    batch: int = 1,
    out: npt.NDArray[np.float32] | None = None,
    out_variance: npt.NDArray[np.float32] | None = None,
) -> Iterator[LightFieldRow]:
    """Reconstruct a scan head row by head row (docs/reconstruction.md): bit-identical to :func:`reconstruct`.

    rows: the nx head rows m = 0, 1, … in order, each images[m] of shape (ny, rows, cols) — or (images[m],
    variance[m]) when with_variance — e.g. as a scan produces them or as read from disk. Yields each output row as
    soon as the head rows its basis support needs have arrived; only those are held (memory independent of nx).
    A float32 head row is read in place, not copied: do not modify it until `ring` (the basis support + 1) more
    rows have been handed in — or pass copy=True (the rows are then copied into the stream's ring). batch: output
    rows computed together (each head row is read once per batch, as in the whole-array call, for `batch` − 1 more
    head rows held and a buffer of `batch` output rows); the rows are yielded when their batch is complete. The
    yielded arrays are views of that buffer, reused for the next batch: out / out_variance, float32 arrays of shape
    (batch, out_ny, rows, cols), are used instead of new ones (no page faults of fresh arrays on repeated calls;
    rows on cache lines, as in the buffer the stream allocates, get the streaming stores — see :func:`reconstruct`).
    Other arguments as for :func:`reconstruct`. For memory independent of ny too, reconstruct tiles:
    :func:`filtercam.optics.distributed.reconstruct_tiled`.
    """
    if basis not in BASES or sensor_basis not in BASES:
        raise InputError(f"unknown basis {basis!r} / {sensor_basis!r}; choose from {', '.join(BASES)}")
    from filtercam import _core

    nthreads = threads if threads is not None else (os.cpu_count() or 1)
    core: Any = None
    grid = output
    values = variance = None
    count = 0
    for item in rows:
        if with_variance:
            if not isinstance(item, tuple) or len(item) != 2:
                raise InputError("with_variance: every head row must be a pair (images, variance)")
            e, var = _as_row(item[0], "head row"), _as_row(item[1], "variance row")
        else:
            e, var = _as_row(item, "head row"), None
        if core is None:
            ny, height, width = e.shape
            grid = grid or OutputGrid.heads(geometry, nx, ny)
            core = _core.ReconStream(
                int(nx), int(ny), int(height), int(width), geometry.h, geometry.d, geometry.x0, geometry.y0,
                geometry.pitch_x, geometry.pitch_y, mode, basis, sensor_basis, int(nthreads), edge, grid.x0, grid.y0,
                grid.step_x, grid.step_y, int(grid.nx), int(grid.ny), with_variance)
            batch = max(1, min(batch, grid.nx))
            core.set_batch(batch)
            values = _block_buffer(out, "out", (batch, grid.ny, height, width))
            variance = _block_buffer(out_variance, "out_variance", values.shape) if with_variance else None
        if count >= nx:
            raise InputError(f"more than nx = {nx} head rows")
        if copy:
            core.push(e, var)
        else:
            core.push_borrowed(e, var)
        count += 1
        while True:
            first, ready = core.pop_block(values, variance)
            if ready == 0:
                break
            assert grid is not None and values is not None
            for k in range(ready):
                yield LightFieldRow(first + k, grid.x0 + (first + k) * grid.step_x, values[k],
                                    None if variance is None else variance[k])
    if count != nx:
        raise InputError(f"the scan has nx = {nx} head rows but {count} arrived")


def phi_numpy(name: BasisName, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Closed-form Φ(x) in plain numpy (independent of the C library; used by :func:`reconstruct_numpy`)."""
    x = np.asarray(x, dtype=np.float64)
    ax = np.abs(x)
    if name == "box":
        return ((x >= -0.5) & (x < 0.5)).astype(np.float64)
    if name == "hat":
        return np.asarray(np.clip(1.0 - ax, 0.0, None), dtype=np.float64)
    if name == "bell":
        return np.where(ax <= 0.5, 1.0 - 2.0 * x * x, np.where(ax <= 1.0, 2.0 * (1.0 - ax) ** 2, 0.0))
    if name == "bspline2":
        return np.where(ax <= 0.5, 0.75 - x * x, np.where(ax < 1.5, 0.5 * (1.5 - ax) ** 2, 0.0))
    if name == "bspline3":
        return np.where(ax <= 1.0, 2.0 / 3.0 - x * x + 0.5 * ax**3, np.where(ax < 2.0, (2.0 - ax) ** 3 / 6.0, 0.0))
    raise InputError(f"unknown basis {name!r}")


def _snap_half(v: float) -> float:
    r = round(2.0 * v) / 2.0
    return r if abs(v - r) < 1e-9 else v


def _shift(img: npt.NDArray[np.float64], off: int, axis: int) -> npt.NDArray[np.float64]:
    """out[..., j] = img[..., j + off] along `axis`, NaN where j + off is outside."""
    out = np.full_like(img, np.nan)
    n = img.shape[axis]
    src = [slice(None)] * img.ndim
    dst = [slice(None)] * img.ndim
    src[axis] = slice(max(off, 0), n + min(off, 0))
    dst[axis] = slice(max(-off, 0), n - max(off, 0))
    if src[axis].start < src[axis].stop:
        out[tuple(dst)] = img[tuple(src)]
    return out


def _axis_terms(name: BasisName, out0: float, step: float, npos: int, x0: float, h: float, nheads: int,
                pitch: float) -> list[list[tuple[int, float, int]]]:
    """Per output position: [(head, weight, pixel offset)] for the box sensor basis; head −1 marks a missing one."""
    reach = {"box": 1, "hat": 1, "bell": 1, "bspline2": 2, "bspline3": 2}[name]
    terms = []
    for p in range(npos):
        u = _snap_half((out0 + p * step - x0) / h)
        row = []
        for m in range(math.floor(u) - reach - 1, math.floor(u) + reach + 2):
            w = float(phi_numpy(name, u - m))
            if w == 0.0:
                continue
            off = math.floor(_snap_half((u - m) * h / pitch) + 0.5)
            row.append((m if 0 <= m < nheads else -1, w, off))
        terms.append(row)
    return terms


def reconstruct_numpy(
    images: npt.ArrayLike,
    geometry: ScanGeometry,
    *,
    basis: BasisName = "hat",
    mode: Mode = "exact",
    variance: npt.ArrayLike | None = None,
    edge: Edge = "nan",
    output: OutputGrid | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    """The same reconstruction as :func:`reconstruct` with the box sensor basis, written plainly in numpy.

    Returns (values, variance) as float64 arrays of shape (P, Q, rows, cols).
    """
    e = np.asarray(images, dtype=np.float64)
    var = None if variance is None else np.asarray(variance, dtype=np.float64)
    nx, ny, height, width = e.shape
    grid = output or OutputGrid.heads(geometry, nx, ny)
    inv_g = inverse_g(geometry, height, width)
    if mode == "approx":
        e = e * inv_g
        var = None if var is None else var * inv_g**2
    tx = _axis_terms(basis, grid.x0, grid.step_x, grid.nx, geometry.x0, geometry.h, nx, geometry.pitch_x)
    ty = _axis_terms(basis, grid.y0, grid.step_y, grid.ny, geometry.y0, geometry.h, ny, geometry.pitch_y)
    out = np.zeros((grid.nx, grid.ny, height, width))
    out_var = None if var is None else np.zeros_like(out)
    for p in range(grid.nx):
        for q in range(grid.ny):
            acc = np.zeros((height, width))
            acc_v = np.zeros((height, width))
            for m, wm, ox in tx[p]:
                for n, wn, oy in ty[q]:
                    if m < 0 or n < 0:
                        if edge == "nan":
                            acc[...] = np.nan
                        continue
                    img = _shift(_shift(e[m, n], ox, 1), oy, 0)
                    vimg = None if var is None else _shift(_shift(var[m, n], ox, 1), oy, 0)
                    if edge == "zero":
                        img = np.nan_to_num(img, nan=0.0)
                        vimg = None if vimg is None else np.nan_to_num(vimg, nan=0.0)
                    acc += wm * wn * img
                    if vimg is not None:
                        acc_v += (wm * wn) ** 2 * vimg
            factor = inv_g if mode == "exact" else 1.0
            out[p, q] = factor * acc
            if out_var is not None:
                out_var[p, q] = np.where(np.isnan(acc), np.nan, factor**2 * acc_v)
    return out, out_var
