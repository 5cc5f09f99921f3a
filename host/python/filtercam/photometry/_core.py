# SPDX-License-Identifier: MIT
"""Thin wrappers of libfiltercam's photometry (photometry.h): flux, illuminance at points, ray sampling."""
from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import numpy.typing as npt

from filtercam.photometry.lightfield import SampledLightField


def _lib() -> Any:
    from filtercam import _core

    return _core


def threads(n: int | None) -> int:
    """Worker threads: `n`, or every CPU."""
    return int(n) if n is not None else (os.cpu_count() or 1)


def flux(lf: SampledLightField) -> tuple[float, float | None, npt.NDArray[np.float64]]:
    """Φ through S (W for radiance, lm for luminance), its variance (None without variance) and W[j, i]."""
    f, var, w = _lib().lf_flux(lf.values, lf.variance, lf.grid())
    return float(f), (None if var is None else float(var)), np.asarray(w)


def auto_oversample(lf: SampledLightField, height_mm: float) -> int:
    """Sub-samples per position step so that the ray to a point `height_mm` below S moves by at most a quarter
    of a direction step between them (docs/photometry.md §4), within 1..16."""
    q = 4.0 * max(lf.dx / (height_mm * lf.da), lf.dy / (height_mm * lf.db))
    return int(min(max(math.ceil(q), 1), 16))


def illuminance(lf: SampledLightField, points: npt.ArrayLike, normal: npt.ArrayLike, oversample: int,
                nthreads: int | None = None, with_variance: bool = True
                ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    """E (and Var E if the light field has a variance and `with_variance`) at points (n, 3) mm."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    n = np.asarray(normal, dtype=np.float64)
    var = lf.variance if with_variance else None
    e, ev = _lib().lf_illuminance(lf.values, var, lf.grid(), pts, (float(n[0]), float(n[1]), float(n[2])),
                                  int(oversample), threads(nthreads))
    return np.asarray(e), (None if ev is None else np.asarray(ev))


def sample_rays(lf: SampledLightField, count: int, seed: int, origin_z: float, nthreads: int | None = None
                ) -> tuple[npt.NDArray[np.float32], float, float]:
    """(rays (count, 7) = x y z kx ky kz flux, Φ, negative flux left out)."""
    rays, total, negative = _lib().lf_sample_rays(lf.values, lf.grid(), int(count), int(seed), float(origin_z),
                                                  threads(nthreads))
    return np.asarray(rays), float(total), float(negative)
