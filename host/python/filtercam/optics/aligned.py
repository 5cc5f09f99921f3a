# SPDX-License-Identifier: MIT
"""Arrays whose data start on a 64-byte cache line (docs/reconstruction.md §2 "Outputs on cache lines", figures §5).

numpy's large arrays start 16 bytes past a cache line (the allocator's header), so an image row never starts on
one and the reconstruction's AVX2 sum cannot stream whole output lines with non-temporal stores. The package
allocates its reconstruction outputs here; a caller passing ``out=`` gets the same fast path with an array from
:func:`empty` (or any array whose rows start on a cache line).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

CACHE_LINE = 64  # bytes: x86-64's cache line, the unit the streaming stores write


def empty(shape: tuple[int, ...], dtype: npt.DTypeLike = np.float32) -> npt.NDArray[Any]:
    """A new uninitialised C-contiguous array like numpy.empty whose first element starts on a cache line (an array
    of no elements has no data to align)."""
    dt = np.dtype(dtype)
    nbytes = math.prod(shape) * dt.itemsize
    raw = np.empty(nbytes + CACHE_LINE, np.uint8)
    skip = -raw.ctypes.data % CACHE_LINE
    return raw[skip:skip + nbytes].view(dt).reshape(shape)
