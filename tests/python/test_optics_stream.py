# SPDX-License-Identifier: MIT
"""Streaming reconstruction (filtercam.optics.reconstruct.stream, filtercam.optics.distributed.reconstruct_rows):
bit-identical to the whole-array call, bad input, and bounded memory — a data set on disk larger than the memory
limit of the process streamed through it."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam.errors import FiltercamError, InputError  # noqa: E402
from filtercam.optics.distributed import Job, reconstruct_rows, reconstruct_tiled, tiles  # noqa: E402
from filtercam.optics.reconstruct import OutputGrid, ScanGeometry, reconstruct, stream  # noqa: E402
from filtercam.optics.store import RawHeadRows, RawLightFieldRows  # noqa: E402

GEOM = ScanGeometry(h=0.3, d=2.0, pitch_x=0.05, pitch_y=0.04, x0=-1.0, y0=0.5)


def _scan(nx: int = 6, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    e = rng.uniform(0.5, 1.5, size=(nx, 4, 18, 22)).astype(np.float32)
    var = rng.uniform(1e-4, 4e-4, size=e.shape).astype(np.float32)
    return e, var


@pytest.mark.parametrize("basis", ["box", "hat", "bell", "bspline2", "bspline3"])
@pytest.mark.parametrize("mode", ["exact", "approx"])
@pytest.mark.parametrize("copy", [False, True])
def test_stream_is_bit_identical(basis: str, mode: str, copy: bool) -> None:
    e, var = _scan()
    grid = OutputGrid.heads(GEOM, 6, 4, refine=2)
    whole = reconstruct(e, GEOM, basis=basis, mode=mode, variance=var, output=grid, threads=2)  # type: ignore[arg-type]
    assert whole.variance is not None
    got = np.full_like(whole.values, -1.0)
    got_var = np.full_like(whole.values, -1.0)
    seen = []
    for row in stream(zip(e, var), GEOM, 6, basis=basis, mode=mode, with_variance=True, output=grid,  # type: ignore[arg-type]
                      threads=2, copy=copy):
        seen.append(row.index)
        assert row.position_x == pytest.approx(grid.x0 + row.index * grid.step_x)
        got[row.index] = row.values
        assert row.variance is not None
        got_var[row.index] = row.variance
    assert seen == list(range(grid.nx))
    assert got.tobytes() == whole.values.tobytes()
    assert got_var.tobytes() == whole.variance.tobytes()


@pytest.mark.parametrize("batch", [1, 3, 100])
def test_stream_batches_are_bit_identical(batch: int) -> None:
    """Output rows computed in blocks of `batch` (the last block shorter, or one block for all): the same bits."""
    e, var = _scan(nx=8)
    grid = OutputGrid.heads(GEOM, 8, 4, refine=2)
    whole = reconstruct(e, GEOM, basis="bspline3", variance=var, output=grid, threads=2)
    assert whole.variance is not None
    rows = [(row.index, row.values.copy(), None if row.variance is None else row.variance.copy())
            for row in stream(zip(e, var), GEOM, 8, basis="bspline3", with_variance=True, output=grid, threads=2,
                              batch=batch)]
    assert [i for i, _, _ in rows] == list(range(grid.nx))
    assert np.stack([v for _, v, _ in rows]).tobytes() == whole.values.tobytes()
    assert np.stack([v for _, _, v in rows]).tobytes() == whole.variance.tobytes()  # type: ignore[misc]


def test_stream_keeps_borrowed_rows_alive() -> None:
    """Rows read in place stay valid while the stream needs them, though the caller drops its references (each
    row is a fresh array nobody else holds, and fresh garbage is allocated between rows)."""
    e, _ = _scan(nx=9)
    whole = reconstruct(e, GEOM, basis="bspline3", threads=1)

    def rows() -> Iterator[np.ndarray]:
        for m in range(9):
            yield e[m].astype(np.float64).astype(np.float32)  # a fresh float32 array per row
            np.full((40, 18, 22), -7.0, np.float32)  # garbage that would land in freed rows

    got = np.stack([row.values.copy() for row in stream(rows(), GEOM, 9, basis="bspline3", threads=1)])
    assert got.tobytes() == whole.values.tobytes()


@pytest.mark.parametrize("tile", [(1, 1), (2, 3), (4, 16)])
def test_tiles_are_bit_identical(tmp_path: Path, tile: tuple[int, int]) -> None:
    """reconstruct_tiled from raw stores: every tile from only its head rows and columns, bit-identical."""
    rng = np.random.default_rng(5)
    e = rng.uniform(0.5, 1.5, size=(7, 9, 10, 12)).astype(np.float32)
    var = rng.uniform(1e-4, 4e-4, size=e.shape).astype(np.float32)
    e.tofile(tmp_path / "e.f32")
    var.tofile(tmp_path / "v.f32")
    src = RawHeadRows(str(tmp_path / "e.f32"), *e.shape, variance_path=str(tmp_path / "v.f32"))
    grid = OutputGrid(GEOM.x0 - 0.1, GEOM.y0 + 0.05, 0.2, 0.25, 11, 13)
    for basis, mode in (("hat", "exact"), ("bspline3", "approx")):
        job = Job.of(src, GEOM, basis=basis, mode=mode, output=grid, threads=2)  # type: ignore[arg-type]
        sink = RawLightFieldRows.create(str(tmp_path / "o.f32"), grid.nx, grid.ny, 10, 12, str(tmp_path / "ov.f32"))
        assert reconstruct_tiled(src, sink, job, tile) == grid.nx * len(range(0, grid.ny, tile[1]))
        whole = reconstruct(e, GEOM, basis=basis, mode=mode, variance=var, output=grid)  # type: ignore[arg-type]
        assert whole.variance is not None
        assert (tmp_path / "o.f32").read_bytes() == whole.values.tobytes()
        assert (tmp_path / "ov.f32").read_bytes() == whole.variance.tobytes()
    with pytest.raises(InputError, match="at least one"):
        tiles(4, 4, (0, 2))


def test_stream_bad_input() -> None:
    e, _ = _scan()
    with pytest.raises(InputError, match="more than nx"):
        list(stream(iter(e), GEOM, 5))
    with pytest.raises(InputError, match="arrived"):
        list(stream(iter(e[:4]), GEOM, 6))
    with pytest.raises(InputError, match="3 dimensions"):
        list(stream(iter(e[:, 0]), GEOM, 6))
    with pytest.raises(InputError, match="pair"):
        list(stream(iter(e), GEOM, 6, with_variance=True))
    with pytest.raises(FiltercamError, match="shape"):
        rows = [e[0], e[1][:, :, :-1]]
        list(stream(iter(rows), GEOM, 6))


def test_store_round_trip(tmp_path: Path) -> None:
    e, var = _scan(nx=7)
    e.tofile(tmp_path / "e.f32")
    var.tofile(tmp_path / "v.f32")
    nx, ny, h, w = e.shape
    src = RawHeadRows(str(tmp_path / "e.f32"), nx, ny, h, w, variance_path=str(tmp_path / "v.f32"))
    job = Job.of(src, GEOM, basis="bspline3", mode="approx")
    sink = RawLightFieldRows.create(str(tmp_path / "o.f32"), job.output.nx, job.output.ny, 18, 22,
                                    str(tmp_path / "ov.f32"))
    assert reconstruct_rows(src, sink, job, 0, job.output.nx) == 7
    whole = reconstruct(e, GEOM, basis="bspline3", mode="approx", variance=var)
    assert whole.variance is not None
    assert (tmp_path / "o.f32").read_bytes() == whole.values.tobytes()
    assert (tmp_path / "ov.f32").read_bytes() == whole.variance.tobytes()
    with pytest.raises(InputError, match="expected"):
        RawHeadRows(str(tmp_path / "e.f32"), 8, 4, 18, 22)


# The child sets RLIMIT_AS to what it uses after the imports plus LIMIT_MARGIN, checks that the data set cannot
# even be allocated under it, then streams the data set from disk to disk.
CHILD = textwrap.dedent("""
    import resource, sys
    import numpy as np
    from filtercam.optics.distributed import Job, reconstruct_rows
    from filtercam.optics.reconstruct import ScanGeometry
    from filtercam.optics.store import RawHeadRows, RawLightFieldRows
    d, nx, ny, h, w, margin = sys.argv[1], *map(int, sys.argv[2:7])
    vm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmSize:")) * 1024
    resource.setrlimit(resource.RLIMIT_AS, (vm + margin, vm + margin))
    try:
        np.ones(nx * ny * h * w, np.float32)
        print("the data set fits under the limit"); sys.exit(3)
    except MemoryError:
        pass
    src = RawHeadRows(d + "/e.f32", nx, ny, h, w)
    job = Job.of(src, ScanGeometry(h=0.3, d=2.0, pitch_x=0.05, pitch_y=0.04), basis="bspline3", threads=2)
    sink = RawLightFieldRows.create(d + "/o.f32", job.output.nx, job.output.ny, h, w)
    print(reconstruct_rows(src, sink, job, 0, job.output.nx), vm + margin)
""")


def test_bounded_memory(tmp_path: Path) -> None:
    nx, ny, h, w = 96, 4, 256, 512  # 192 MB of images on disk
    margin = 64 << 20
    rng = np.random.default_rng(3)
    with open(tmp_path / "e.f32", "wb") as f:
        for _ in range(nx):
            rng.uniform(0.5, 1.5, size=(ny, h, w)).astype(np.float32).tofile(f)
    env = dict(os.environ, MALLOC_ARENA_MAX="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", CHILD, str(tmp_path), str(nx), str(ny), str(h), str(w), str(margin)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    rows, limit = map(int, r.stdout.split())
    assert rows == nx and limit < nx * ny * h * w * 4
    # the same rows as the whole-array call (here, without a limit)
    e = np.fromfile(tmp_path / "e.f32", np.float32).reshape(nx, ny, h, w)
    whole = reconstruct(e, ScanGeometry(h=0.3, d=2.0, pitch_x=0.05, pitch_y=0.04), basis="bspline3", threads=2)
    assert (tmp_path / "o.f32").read_bytes() == whole.values.tobytes()


# Both directions: a head row (ny images) times the ring is larger than the margin, so the row-by-row stream cannot
# run under the limit; tiles of the light field can, whatever nx and ny are.
CHILD_2D = textwrap.dedent("""
    import resource, sys
    import numpy as np
    from filtercam.errors import FiltercamError
    from filtercam.optics.distributed import Job, reconstruct_rows, reconstruct_tiled
    from filtercam.optics.reconstruct import ScanGeometry
    from filtercam.optics.store import RawHeadRows, RawLightFieldRows
    d, nx, ny, h, w, margin = sys.argv[1], *map(int, sys.argv[2:7])
    src = RawHeadRows(d + "/e.f32", nx, ny, h, w)
    job = Job.of(src, ScanGeometry(h=0.3, d=2.0, pitch_x=0.05, pitch_y=0.04), basis="bspline3", threads=2)
    sink = RawLightFieldRows.create(d + "/o.f32", job.output.nx, job.output.ny, h, w)
    vm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmSize:")) * 1024
    resource.setrlimit(resource.RLIMIT_AS, (vm + margin, vm + margin))
    try:
        reconstruct_rows(src, sink, job, 0, job.output.nx)
        print("whole head rows fit under the limit"); sys.exit(3)
    except (MemoryError, FiltercamError):
        pass
    print(reconstruct_tiled(src, sink, job, (3, 8)), vm + margin)
""")


def test_bounded_memory_both_directions(tmp_path: Path) -> None:
    nx, ny, h, w = 12, 96, 192, 256  # 226 MB of images on disk; one head row 18.9 MB, the ring holds 3
    margin = 64 << 20
    rng = np.random.default_rng(4)
    with open(tmp_path / "e.f32", "wb") as f:
        for _ in range(nx):
            rng.uniform(0.5, 1.5, size=(ny, h, w)).astype(np.float32).tofile(f)
    env = dict(os.environ, MALLOC_ARENA_MAX="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", CHILD_2D, str(tmp_path), str(nx), str(ny), str(h), str(w),
                        str(margin)], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    parts, limit = map(int, r.stdout.split())
    assert parts == nx * 12 and limit < nx * ny * h * w * 4
    e = np.fromfile(tmp_path / "e.f32", np.float32).reshape(nx, ny, h, w)
    whole = reconstruct(e, ScanGeometry(h=0.3, d=2.0, pitch_x=0.05, pitch_y=0.04), basis="bspline3", threads=2)
    assert (tmp_path / "o.f32").read_bytes() == whole.values.tobytes()
