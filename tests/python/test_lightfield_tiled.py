# SPDX-License-Identifier: MIT
"""The data set's light field as a tiled OpenEXR image (filtercam.scan.lightfield.write_lightfield): swept in
blocks of output positions, bit-identical to the in-memory reconstruction, read back by the photometry reader and
the previews; written under an address-space limit smaller than the data set, in which the former route (whole head
columns of nx images) cannot run."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from calib_support import write_passes  # noqa: E402

from filtercam import exr  # noqa: E402
from filtercam.photometry.lightfield import _read_exr  # noqa: E402
from filtercam.scan import dataset, lightfield  # noqa: E402


def _passes(nx: int, ny: int, rows: int, cols: int, seed: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return {name: (rng.uniform(0.5, 1.5, (nx, ny, rows, cols)).astype(np.float32),
                   rng.uniform(0.0, 1e-3, (nx, ny, rows, cols)).astype(np.float32)) for name in ("a", "b")}


def test_sweeps_of_positions_are_bit_identical_to_the_in_memory_light_field(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    nx, ny, rows, cols = 7, 5, 6, 8
    folder = tmp_path / "scan"
    write_passes(folder, _passes(nx, ny, rows, cols, 3), h=0.4, d=2.0, pitch=0.05)
    manifest = dataset.read_manifest(folder)
    # sweeps of 2 output positions: P in [0, 2), [2, 4), [4, 6), [6, 7), each reading its neighbours' head columns
    monkeypatch.setattr(lightfield, "SWEEP_POSITIONS", 2)
    view = lightfield.ViewPreview(manifest, 0.3, 0.2, 2.0)
    preview = lightfield.MosaicPreview(nx, ny, rows, cols)
    out = tmp_path / "lf.exr"
    kept = lightfield.write_lightfield(out, folder, manifest, preview=preview, view=view, keep=[(6, 4), (0, 2)])
    h = exr.header(out)
    assert h.tile == (cols, rows) and (h.width, h.height) == (nx * cols, ny * rows)
    mosaic, var = exr.read(out, [("L", "float"), ("var", "float")])
    lf = lightfield.reconstruct_dataset(folder, "exact", manifest)
    assert lf.variance is not None and np.isfinite(lf.values).any()
    for written, values in ((mosaic, lf.values), (var, lf.variance)):
        assert np.array_equal(written, values.transpose(1, 2, 0, 3).reshape(ny * rows, nx * cols), equal_nan=True)
    for (P, Q), (L, v) in kept.items():
        assert v is not None
        assert np.array_equal(L, lf.values[P, Q], equal_nan=True) and np.array_equal(v, lf.variance[P, Q],
                                                                                     equal_nan=True)
    # one tile by region: only that position's pixels
    tile, = exr.read(out, [("L", "float")], (3 * cols, 2 * rows, cols, rows))
    assert np.array_equal(tile, lf.values[3, 2], equal_nan=True)
    # the previews see what the row-by-row route showed them
    whole_view = lightfield.ViewPreview(manifest, 0.3, 0.2, 2.0)
    for Q in range(ny):
        whole_view.add(Q, lf.values[:, Q].transpose(0, 2, 1))
    assert np.array_equal(view.image, whole_view.image, equal_nan=True)
    whole_preview = lightfield.MosaicPreview(nx, ny, rows, cols)
    images, _ = lightfield.combined_images(folder, manifest)
    for m in range(nx):
        for n in range(ny):
            whole_preview.add(m, n, images[m, n])
    assert np.array_equal(preview.canvas, whole_preview.canvas)
    # the photometry reader (export, luminance, ...: filtercam.photometry.lightfield.load) reads the tiled file
    read = _read_exr(out)
    assert read.variance is not None
    assert np.array_equal(read.values, lf.values, equal_nan=True)
    assert np.array_equal(read.variance, lf.variance, equal_nan=True)
    assert np.array_equal(read.positions_x, lf.positions_x) and np.array_equal(read.directions_b, lf.directions_b)


CHILD = textwrap.dedent("""
    import resource, sys
    from pathlib import Path
    from filtercam.errors import FiltercamError
    from filtercam.optics.reconstruct import ScanGeometry, stream
    from filtercam.scan import dataset, lightfield
    folder, margin = Path(sys.argv[1]), int(sys.argv[2])
    manifest = dataset.read_manifest(folder)
    vm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmSize:")) * 1024
    resource.setrlimit(resource.RLIMIT_AS, (vm + margin, vm + margin))
    g = lightfield.geometry_of(manifest)
    swapped = ScanGeometry(h=g.h, d=g.d, pitch_x=g.pitch_y, pitch_y=g.pitch_x, x0=g.y0, y0=g.x0)
    try:  # the former route: whole head columns of nx images, whole output rows
        for _ in stream(lightfield.head_rows(folder, manifest, along="y"), swapped, manifest["geometry"]["ny"],
                        with_variance=True):
            pass
        print("whole head columns fit under the limit"); sys.exit(3)
    except (MemoryError, FiltercamError):
        pass
    kept = lightfield.write_lightfield(folder / "lf.exr", folder, manifest, keep=[(41, 2)])
    kept[41, 2][0].tofile(str(folder / "kept.f32"))
    print(vm + margin)
""")


def test_data_set_light_field_under_a_memory_limit_smaller_than_the_data_set(tmp_path: Path) -> None:
    # 48 x 12 positions of 192 x 256 px, one pass: 226 MB of combined images and variances; the sweep holds 3 head
    # columns of 10 positions (12 MB) and one block of 8 tiles, a stream of whole head columns 3 of 48 (57 MB)
    nx, ny, rows, cols = 48, 12, 192, 256
    folder = tmp_path / "scan"
    rng = np.random.default_rng(5)
    images = rng.uniform(0.5, 1.5, (nx, ny, rows, cols)).astype(np.float32)
    write_passes(folder, {"open": (images, np.broadcast_to(np.float32(1e-4), images.shape))}, h=0.4, d=2.0,
                 pitch=0.05)
    del images
    margin = 48 << 20
    env = dict(os.environ, MALLOC_ARENA_MAX="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", CHILD, str(folder), str(margin)], capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    limit = int(r.stdout.split()[-1])
    assert limit < nx * ny * rows * cols * 4 * 2  # the combined images and variances do not fit
    h = exr.header(folder / "lf.exr")
    assert h.tile == (cols, rows) and (h.width, h.height) == (nx * cols, ny * rows)
    tile, var = exr.read(folder / "lf.exr", [("L", "float"), ("var", "float")], (41 * cols, 2 * rows, cols, rows))
    assert np.array_equal(tile, np.fromfile(folder / "kept.f32", np.float32).reshape(rows, cols))
    assert np.isfinite(tile).all() and np.isfinite(var).all()
