# SPDX-License-Identifier: MIT
"""Light fields of the simulator's analytic sources: sampled directly from their radiance, or reconstructed from a
forward-model scan with sensor noise and propagated variance (what the demo measures)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics import forward
from filtercam.optics.bases import BasisName
from filtercam.optics.reconstruct import ScanGeometry, reconstruct
from filtercam.photometry.lightfield import SampledLightField
from filtercam.scan.simulated import SensorNoise, add_sensor_noise, demo_filter


@dataclass(frozen=True)
class SampleGrid:
    """A regular grid: nx × ny positions of spacing dx, dy centred on (cx, cy) mm, na × nb slopes of spacing
    da, db centred on 0."""

    nx: int
    ny: int
    dx: float
    na: int
    nb: int
    da: float
    cx: float = 0.0
    cy: float = 0.0
    dy: float | None = None
    db: float | None = None

    def axes(self) -> tuple[npt.NDArray[np.float64], ...]:
        """x, y, a, b sample coordinates."""
        dy = self.dx if self.dy is None else self.dy
        db = self.da if self.db is None else self.db

        def centred(n: int, step: float, c: float) -> npt.NDArray[np.float64]:
            return c + (np.arange(n) - 0.5 * (n - 1)) * step

        return (centred(self.nx, self.dx, self.cx), centred(self.ny, dy, self.cy), centred(self.na, self.da, 0.0),
                centred(self.nb, db, 0.0))


def sample_source(source: forward.Source, grid: SampleGrid, variance: float | None = None, supersample: int = 1,
                  supersample_directions: int = 1) -> SampledLightField:
    """The radiance of `source` averaged over each sample's cell — supersample² points in position times
    supersample_directions² in direction (1, 1: the sample point itself). A box prefilter, so that the sharp
    edges of the emitters do not alias into integrals of the interpolant; `variance`: a constant per-sample
    variance to attach (None: no variance channel)."""
    if supersample < 1 or supersample_directions < 1:
        raise InputError("supersampling counts must be at least 1")
    x, y, a, b = grid.axes()
    dx, dy, da, db = (float(v[1] - v[0]) for v in (x, y, a, b))
    X, Y, B, A = np.meshgrid(x, y, b, a, indexing="ij")

    def offsets(n: int) -> npt.NDArray[np.float64]:
        return (np.arange(n) + 0.5) / n - 0.5

    acc = np.zeros(X.shape)
    for ox in offsets(supersample):
        for oy in offsets(supersample):
            for oa in offsets(supersample_directions):
                for ob in offsets(supersample_directions):
                    acc += source.radiance(X + ox * dx, Y + oy * dy, A + oa * da, B + ob * db)
    values = np.ascontiguousarray(acc / (supersample * supersample_directions) ** 2, dtype=np.float32)
    var = None if variance is None else np.full(values.shape, variance, np.float32)
    return SampledLightField(values, var, float(x[0]), float(y[0]), dx, dy, float(a[0]), float(b[0]), da, db,
                             basis="cell averages",
                             mode="analytic")


@dataclass(frozen=True)
class ScanSetup:
    """A simulated Setup-3 scan: grid × grid heads of spacing h, sensor width × height pixels of `pitch` at
    distance d behind the compact dual of `basis` (mm)."""

    grid: int = 9
    h: float = 2.0
    d: float = 10.0
    width: int = 16
    height: int = 16
    pitch: float = 0.4
    basis: BasisName = "hat"
    centre: tuple[float, float] = (0.0, 0.0)

    def geometry(self) -> ScanGeometry:
        """Head (0, 0) at the lower-left of a grid centred on `centre`."""
        half = 0.5 * (self.grid - 1) * self.h
        return ScanGeometry(h=self.h, d=self.d, pitch_x=self.pitch, pitch_y=self.pitch, x0=self.centre[0] - half,
                            y0=self.centre[1] - half)


@dataclass(frozen=True)
class ScannedLightField:
    """A reconstructed light field with noise and variance, and the same reconstruction without noise (its truth)."""

    measured: SampledLightField
    truth: SampledLightField


def scan_source(source: forward.Source, setup: ScanSetup, noise: SensorNoise = SensorNoise(), seed: int = 1,
                order: int = 4) -> ScannedLightField:
    """Forward-model scan of `source` through the demo's compact dual filters, shot and read noise, exact
    reconstruction (Eq. 7) with propagated variance; the noise-free reconstruction is returned as the truth the
    noise is judged by."""
    if setup.grid < 2:
        raise InputError("a scan needs at least 2 positions per axis")
    geom = setup.geometry()
    sensor = forward.Sensor(setup.width, setup.height, setup.pitch)
    clean = forward.irradiance_scan(source, geom, setup.grid, setup.grid, demo_filter(setup.basis), sensor,
                                    order=order, sub_order=2).astype(np.float32)
    noisy, var = add_sensor_noise(clean, noise, np.random.default_rng(seed))
    measured = reconstruct(noisy, geom, basis=setup.basis, mode="exact", variance=var)
    truth = reconstruct(clean, geom, basis=setup.basis, mode="exact")
    return ScannedLightField(SampledLightField.from_reconstruction(measured),
                             SampledLightField.from_reconstruction(truth))
