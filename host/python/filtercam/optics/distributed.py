# SPDX-License-Identifier: MIT
"""Reconstruction of a stored scan in bounded memory: in this process, or over a dask.distributed cluster.

The output rows are cut into slabs; a slab is reconstructed by the streaming C kernel from only the head rows its
basis support needs (read from a :class:`~filtercam.optics.store.HeadRows`) and written to a
:class:`~filtercam.optics.store.LightFieldRows`. Slabs are independent and idempotent, so a worker that dies
mid-slab is harmless: the scheduler runs the slab again elsewhere and it rewrites the same bytes. Every output row
is bit-identical to :func:`filtercam.optics.reconstruct.reconstruct`. docs/reconstruction.md.
"""
from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from filtercam.errors import InputError
from filtercam.optics import aligned
from filtercam.optics.bases import BASES, BasisName
from filtercam.optics.reconstruct import Edge, LightField, Mode, OutputGrid, ScanGeometry, _directions
from filtercam.optics.store import Columns, HeadRows, LightFieldRows, RawHeadRows, RawLightFieldRows


@dataclass(frozen=True)
class Job:
    """Everything a slab needs besides its store: scan geometry and size, reconstruction parameters."""

    geometry: ScanGeometry
    nx: int
    ny: int
    height: int
    width: int
    output: OutputGrid
    basis: BasisName = "hat"
    mode: Mode = "exact"
    sensor_basis: BasisName = "box"
    edge: Edge = "nan"
    with_variance: bool = False
    threads: int = 1

    @classmethod
    def of(cls, source: HeadRows, geometry: ScanGeometry, *, basis: BasisName = "hat", mode: Mode = "exact",
           sensor_basis: BasisName = "box", edge: Edge = "nan", output: OutputGrid | None = None,
           threads: int | None = None) -> Job:
        if basis not in BASES or sensor_basis not in BASES:
            raise InputError(f"unknown basis {basis!r} / {sensor_basis!r}; choose from {', '.join(BASES)}")
        grid = output or OutputGrid.heads(geometry, source.nx, source.ny)
        return cls(geometry, source.nx, source.ny, source.height, source.width, grid, basis, mode, sensor_basis,
                   edge, bool(source.has_variance), int(threads or os.cpu_count() or 1))


def reconstruct_tile(source: HeadRows, sink: LightFieldRows, job: Job, rows: Columns, columns: Columns) -> int:
    """Reconstruct the tile output rows [rows) × output columns [columns) of `job` from `source` into `sink` here,
    reading only the head rows and head columns it needs (fc_recon_stream_open_tile); the output rows written.
    The stream reads each head row in place (no copy): memory is about (basis support + 1) head rows of the tile's
    head columns, whatever the grid's size."""
    from filtercam import _core

    g, o = job.geometry, job.output
    core = _core.ReconStream(
        job.nx, job.ny, job.height, job.width, g.h, g.d, g.x0, g.y0, g.pitch_x, g.pitch_y, job.mode, job.basis,
        job.sensor_basis, job.threads, job.edge, o.x0, o.y0, o.step_x, o.step_y, o.nx, o.ny, job.with_variance,
        rows[0], rows[1], columns)
    values = aligned.empty((columns[1] - columns[0], job.height, job.width), np.float32)
    variance = aligned.empty(values.shape, np.float32) if job.with_variance else None
    first, end = core.heads
    head_columns = core.head_columns
    written = 0
    for m in range(first, end):
        e, v = source.read(m, head_columns)
        core.push_borrowed(e, v if job.with_variance else None)
        while (index := core.pop(values, variance)) >= 0:
            sink.write(index, values, variance, columns[0])
            written += 1
    return written


def reconstruct_rows(source: HeadRows, sink: LightFieldRows, job: Job, row_begin: int, row_end: int) -> int:
    """Reconstruct output rows [row_begin, row_end) of `job` from `source` into `sink` here; the rows written."""
    return reconstruct_tile(source, sink, job, (row_begin, row_end), (0, job.output.ny))


def tiles(out_nx: int, out_ny: int, tile: Columns) -> list[tuple[Columns, Columns]]:
    """Cut the output positions [0, out_nx) × [0, out_ny) into tiles of at most tile = (rows, columns)."""
    if tile[0] < 1 or tile[1] < 1:
        raise InputError(f"a tile needs at least one output row and column, not {tile}")
    return [((r, min(r + tile[0], out_nx)), (c, min(c + tile[1], out_ny)))
            for r in range(0, out_nx, tile[0]) for c in range(0, out_ny, tile[1])]


def reconstruct_tiled(source: HeadRows, sink: LightFieldRows, job: Job, tile: Columns = (16, 16)) -> int:
    """Reconstruct every output position of `job` here, tile by tile (:func:`reconstruct_tile`): peak memory set by
    the tile and the basis, independent of the number of positions in both directions; bit-identical to the
    whole-array call. Head images in the overlap of neighbouring tiles' supports are read once per tile. Returns
    the (partial) output rows written."""
    return sum(reconstruct_tile(source, sink, job, rows, columns)
               for rows, columns in tiles(job.output.nx, job.output.ny, tile))


def slabs(out_nx: int, count: int) -> list[tuple[int, int]]:
    """Split output rows [0, out_nx) into about `count` contiguous slabs."""
    size = max(1, math.ceil(out_nx / max(1, count)))
    return [(b, min(b + size, out_nx)) for b in range(0, out_nx, size)]


CONNECT_TIMEOUT_S = 30  # connecting to a given scheduler


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as e:
        raise InputError("distributed reconstruction needs dask: pip install 'filtercam[dask]'") from e

    # distributed's Client and LocalCluster carry no annotations (mypy --strict: no-untyped-call)
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError) as e:
            raise InputError(f"cannot reach the dask scheduler at {scheduler!r}: {e}") from e
        with client:
            yield client
        return
    cluster = LocalCluster(n_workers=workers or 1, threads_per_worker=1, processes=True,  # type: ignore[no-untyped-call]
                           dashboard_address=None)
    with cluster, Client(cluster) as client:  # type: ignore[no-untyped-call]
        yield client


def reconstruct_dask(source: HeadRows, sink: LightFieldRows, job: Job, *, scheduler: str | None = None,
                     workers: int | None = None, slab_count: int | None = None, client: Any = None,
                     tile: Columns | None = None) -> int:
    """Reconstruct every output row of `job` over a dask.distributed cluster; the number of rows written (with
    `tile`: of partial rows, one per output row and column tile).

    scheduler: the address of a running scheduler ("tcp://host:8786"); without it a local cluster of `workers`
    processes (default 1) is started and stopped. client: an existing dask Client (overrides both). slab_count:
    how many slabs to cut (default 4 per worker). Each worker process runs the C kernel on `job.threads` threads;
    source and sink must be reachable from every worker (a shared file system for the raw stores). tile: cut
    tiles of (rows, columns) output positions instead of slabs of whole rows (slab_count is then unused), so that a
    worker's memory does not grow with ny either (:func:`reconstruct_tile`).
    """
    def run(c: Any) -> int:
        nworkers = max(1, len(c.scheduler_info().get("workers", {})) or (workers or 1))
        o = job.output
        parts = (tiles(o.nx, o.ny, tile) if tile is not None
                 else [(rows, (0, o.ny)) for rows in slabs(o.nx, slab_count or 4 * nworkers)])
        futures = c.map(reconstruct_tile, [source] * len(parts), [sink] * len(parts), [job] * len(parts),
                        [rows for rows, _ in parts], [cols for _, cols in parts], pure=False)
        return int(sum(c.gather(futures)))

    if client is not None:
        return run(client)
    with _client(scheduler, workers) as c:
        return run(c)


def reconstruct_scan_dask(images: np.ndarray, geometry: ScanGeometry, workdir: str, *, basis: BasisName = "hat",
                          mode: Mode = "exact", variance: np.ndarray | None = None, scheduler: str | None = None,
                          workers: int | None = None) -> LightField:
    """:func:`filtercam.optics.reconstruct.reconstruct` of the scan `images` (nx, ny, rows, cols) over a cluster,
    bit-identical to it: the images go to raw stores in a temporary folder inside `workdir` (which every worker
    must see at the same path: a shared file system), the workers write the output rows there, and the light field
    is read back. scheduler / workers as in :func:`reconstruct_dask`."""
    e = np.ascontiguousarray(images, dtype=np.float32)
    if e.ndim != 4:
        raise InputError(f"images must be 4-D (nx, ny, rows, cols), not shape {e.shape}")
    nx, ny, height, width = e.shape
    with tempfile.TemporaryDirectory(prefix=".reconstruct-", dir=workdir) as tmp:
        e.tofile(os.path.join(tmp, "e.f32"))
        var_path = None
        if variance is not None:
            var_path = os.path.join(tmp, "v.f32")
            np.ascontiguousarray(variance, dtype=np.float32).tofile(var_path)
        source = RawHeadRows(os.path.join(tmp, "e.f32"), nx, ny, height, width, var_path)
        job = Job.of(source, geometry, basis=basis, mode=mode)
        o = job.output
        sink = RawLightFieldRows.create(os.path.join(tmp, "lf.f32"), o.nx, o.ny, height, width,
                                        os.path.join(tmp, "lf_var.f32") if var_path else None)
        reconstruct_dask(source, sink, job, scheduler=scheduler, workers=workers)
        shape = (o.nx, o.ny, height, width)
        values = np.fromfile(sink.path, np.float32).reshape(shape)
        out_var = None if sink.variance_path is None else np.fromfile(sink.variance_path, np.float32).reshape(shape)
    return LightField(values=values, variance=out_var, positions_x=o.x0 + np.arange(o.nx) * o.step_x,
                      positions_y=o.y0 + np.arange(o.ny) * o.step_y,
                      directions_a=_directions(width, geometry.pitch_x, geometry.d),
                      directions_b=_directions(height, geometry.pitch_y, geometry.d), mode=mode, basis=basis,
                      sensor_basis=job.sensor_basis, d=geometry.d)
