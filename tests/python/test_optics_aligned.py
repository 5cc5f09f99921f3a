# SPDX-License-Identifier: MIT
"""filtercam.optics.aligned: arrays on a cache line; the reconstruction's outputs on cache lines (the AVX2 sum's
streamed stores) hold the same bits as outputs 16 bytes past one (numpy's large arrays, plain stores)."""
from __future__ import annotations

import numpy as np
import pytest

from filtercam.optics import aligned


@pytest.mark.parametrize("shape", [(1,), (3, 5), (2, 3, 7, 48), (4, 480, 640)])
@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.uint16])
def test_empty_starts_on_a_cache_line(shape: tuple[int, ...], dtype: type) -> None:
    for _ in range(5):  # several allocations: the offset numpy gives varies with the size and the allocator
        a = aligned.empty(shape, dtype)
        assert a.shape == shape and a.dtype == dtype
        assert a.flags.c_contiguous and a.flags.writeable
        assert a.ctypes.data % aligned.CACHE_LINE == 0
        a[...] = 1  # the whole array is usable
        assert a.sum() == a.size


pytest.importorskip("filtercam._core")

from filtercam.optics.reconstruct import ScanGeometry, reconstruct, stream  # noqa: E402

# 160 columns of float32: every row is ten whole cache lines when the array starts on one, and its range of
# columns that all head images cover is long enough (recon_sum_avx2.c STREAM_MIN) to be streamed; 40 rows: the
# B-splines' rows reach neighbouring heads 7.5 rows up and down, so not all of their outputs are NaN
GEOM = ScanGeometry(h=0.3, d=2.0, pitch_x=0.05, pitch_y=0.04, x0=-1.0, y0=0.5)
SHAPE = (5, 4, 40, 160)


def _scan() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    e = rng.uniform(0.5, 1.5, size=SHAPE).astype(np.float32)
    e[1, 2, 3, 5:140] = np.nan  # a NaN run: the rows the kernel fills with NaN are compared as well
    return e, rng.uniform(1e-4, 4e-4, size=SHAPE).astype(np.float32)


def _off_line(shape: tuple[int, ...]) -> np.ndarray:
    """A C-contiguous float32 array 16 bytes past a cache line, as numpy's large arrays start."""
    raw = aligned.empty((int(np.prod(shape)) + 4,), np.float32)
    return raw[4:].reshape(shape)


def _bits(a: np.ndarray | None) -> np.ndarray:
    assert a is not None
    return a.view(np.uint32)


@pytest.mark.parametrize("basis", ["box", "hat", "bell", "bspline2", "bspline3"])
@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_aligned_and_unaligned_outputs_are_bit_identical(basis: str, mode: str) -> None:
    e, var = _scan()
    on = reconstruct(e, GEOM, basis=basis, mode=mode, variance=var, threads=2)  # type: ignore[arg-type]
    assert on.values.ctypes.data % 64 == 0 and on.variance is not None and on.variance.ctypes.data % 64 == 0
    assert np.isfinite(on.values).mean() > 0.1  # sums to compare, not only the NaN fill
    off, off_v = _off_line(SHAPE), _off_line(SHAPE)
    assert off.ctypes.data % 64 == 16
    reconstruct(e, GEOM, basis=basis, mode=mode, variance=var, threads=1, out=off, out_variance=off_v)  # type: ignore[arg-type]
    np.testing.assert_array_equal(_bits(on.values), _bits(off))
    np.testing.assert_array_equal(_bits(on.variance), _bits(off_v))
    # the stream's own (aligned) blocks and an unaligned caller block: the same bits as the whole-array call
    block_off, block_off_v = _off_line((2, *SHAPE[1:])), _off_line((2, *SHAPE[1:]))
    for out, out_v in ((None, None), (block_off, block_off_v)):
        rows = stream(zip(e, var), GEOM, SHAPE[0], basis=basis, mode=mode, with_variance=True,  # type: ignore[arg-type]
                      batch=2, out=out, out_variance=out_v)
        for row in rows:
            assert out is not None or row.values.ctypes.data % 64 == 0
            np.testing.assert_array_equal(_bits(row.values), _bits(on.values[row.index]))
            np.testing.assert_array_equal(_bits(row.variance), _bits(on.variance[row.index]))
