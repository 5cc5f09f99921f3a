# SPDX-License-Identifier: MIT
"""Light fields of analytic sources shared by the photometry tests (small enough to build in a second or two)."""
from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np

from filtercam.optics import forward
from filtercam.photometry import synth
from filtercam.photometry.lightfield import SampledLightField

DISK_Z, DISK_R, DISK_M = 20.0, 3.0, 1000.0
LED_Z, LED_R, LED_N, LED_FLUX = 8.0, 2.0, 3.0, 0.02


def disk() -> forward.LambertianDisk:
    """A Lambertian disk facing S: radiance M/π, intensity M·A·cosγ (W/sr with A in m²)."""
    return forward.LambertianDisk(forward.Pose((0.0, 0.0, DISK_Z)), radius=DISK_R, exitance=DISK_M)


def disk_factor(r: float, z: float, rho: float) -> float:
    """Configuration factor from a receiving element to a parallel coaxial disk (radius r, distance z, offset rho):
    E = M·factor."""
    a = z * z + rho * rho + r * r
    return 0.5 * (1.0 - (z * z + rho * rho - r * r) / math.sqrt(a * a - 4.0 * r * r * rho * rho))


@functools.lru_cache(maxsize=None)
def disk_lightfield() -> SampledLightField:
    """The disk on ±10 mm of S (dx 0.5) and slopes ±0.2 (da 0.02), box-prefiltered in position, unit variance."""
    grid = synth.SampleGrid(nx=41, ny=41, dx=0.5, na=21, nb=21, da=0.02)
    return synth.sample_source(disk(), grid, variance=1.0, supersample=8)


def led() -> forward.LED:
    """A small cosⁿ LED facing S: I = I0·cosⁿγ."""
    return forward.LED.from_flux(forward.Pose((0.0, 0.0, LED_Z)), radius=LED_R, exponent=LED_N, flux_w=LED_FLUX)


@functools.lru_cache(maxsize=None)
def led_lightfield() -> SampledLightField:
    """The LED with slopes ±1 (γ up to 45° in the C0 and C90 planes) over ±10.5 mm of S."""
    grid = synth.SampleGrid(nx=43, ny=43, dx=0.5, na=21, nb=21, da=0.1)
    return synth.sample_source(led(), grid, variance=1e-4, supersample=8)


def save_npz(lf: SampledLightField, path: Path, variance: bool = True) -> Path:
    """The light field in the .npz layout `filtercam demo` writes."""
    np.savez(path, values=lf.values, variance=lf.variance if variance and lf.variance is not None else np.empty(0),
             positions_x=lf.axis("x"), positions_y=lf.axis("y"), directions_a=lf.axis("a"),
             directions_b=lf.axis("b"), meta=json.dumps({"mode": "exact", "basis": "hat", "d_mm": 10.0}))
    return path
