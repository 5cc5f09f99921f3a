# SPDX-License-Identifier: MIT
"""Filter transmission from a flatbed scan: register the printed film by its fiducials, then average the scan
over each design pixel — transmission and standard error on the design grid (docs/calibration.md §3).

The scan is a transmission image (the scanner's reading divided by its blank-glass reference, rows ↓ = +η,
columns → = +ξ, as the exported mask page) at a known resolution. The fiducials are those the mask export prints
(:mod:`filtercam.optics.masks_export`): a circle of radius FIDUCIAL_RADIUS_MM and a cross of arm 2·radius,
centred FIDUCIAL_OFFSET_MM beyond each corner of the mask image. `simulate_flatbed` renders such a scan of a known
film for the tests.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics.masks import MM_PER_INCH
from filtercam.optics.masks_export import FIDUCIAL_OFFSET_MM, FIDUCIAL_RADIUS_MM

FloatArray = npt.NDArray[np.float64]
CIRCLE_STROKE_MM = 0.1  # stroke widths of the exported fiducial (masks_export._fiducial)
CROSS_STROKE_MM = 0.05


def fiducial_centres(n_pixels: int, pixel_mm: float) -> FloatArray:
    """Design coordinates (ξ, η) mm of the four fiducials (nw, ne, sw, se) of an N-pixel mask, origin at its centre."""
    half = 0.5 * n_pixels * pixel_mm + FIDUCIAL_OFFSET_MM
    return np.array([(-half, -half), (half, -half), (-half, half), (half, half)])


def _fiducial_ink(x: FloatArray, y: FloatArray) -> npt.NDArray[np.bool_]:
    """Whether design point (x, y) (mm, relative to a fiducial centre) is inked."""
    r, arm = FIDUCIAL_RADIUS_MM, 2.0 * FIDUCIAL_RADIUS_MM
    ring = np.abs(np.hypot(x, y) - r) < 0.5 * CIRCLE_STROKE_MM
    cross = ((np.abs(y) < 0.5 * CROSS_STROKE_MM) & (np.abs(x) < arm)) | ((np.abs(x) < 0.5 * CROSS_STROKE_MM)
                                                                      & (np.abs(y) < arm))
    return np.asarray(ring | cross)


def _page(xi: FloatArray, eta: FloatArray, film: FloatArray, pixel_mm: float) -> FloatArray:
    """Transmission of the mask page at design points: the film pixels, the fiducials (opaque), clear elsewhere."""
    n = film.shape[0]
    i = np.floor(xi / pixel_mm + 0.5 * n).astype(np.int64)
    j = np.floor(eta / pixel_mm + 0.5 * n).astype(np.int64)
    inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
    t = np.ones(xi.shape)
    t[inside] = film[j[inside], i[inside]]
    for cx, cy in fiducial_centres(n, pixel_mm):
        t[_fiducial_ink(xi - cx, eta - cy)] = 0.0
    return t


@dataclass(frozen=True)
class Placement:
    """Where the film lies on the scanner: design point p (mm) is at scan point R_angle·p + offset_mm (mm from the
    scan's first pixel corner, x → columns, y → rows)."""

    offset_mm: tuple[float, float]
    angle: float = 0.0


def simulate_flatbed(film: FloatArray, pixel_mm: float, dpi: float, placement: Placement, shape: tuple[int, int],
                     noise: float, rng: np.random.Generator, supersample: int = 2) -> FloatArray:
    """A scan (rows, cols) of the mask page with the film `film` (design grid, pitch pixel_mm) placed as given:
    each scan pixel the mean of supersample² point samples, plus Gaussian noise of standard deviation `noise`."""
    p = MM_PER_INCH / dpi
    rows, cols = shape
    off = (np.arange(supersample) + 0.5) / supersample
    acc = np.zeros(shape)
    c, s = math.cos(placement.angle), math.sin(placement.angle)
    for oy in off:
        for ox in off:
            sx, sy = np.meshgrid((np.arange(cols) + ox) * p - placement.offset_mm[0],
                                 (np.arange(rows) + oy) * p - placement.offset_mm[1])
            acc += _page(c * sx + s * sy, -s * sx + c * sy, np.asarray(film, dtype=np.float64), pixel_mm)
    return acc / supersample**2 + noise * rng.standard_normal(shape)


@dataclass(frozen=True)
class MeasuredFilm:
    """A film measured on its design grid: transmission[j, i] and its standard error, the affine map design mm →
    scan pixels (columns, rows) = matrix·(ξ, η) + offset, and the fiducial fit's rms residual (scan pixels)."""

    transmission: FloatArray
    sigma: FloatArray
    matrix: FloatArray
    offset: FloatArray
    fiducial_rms_px: float


def _centroid(darkness: FloatArray, guess: FloatArray, radius_px: float, strict: bool) -> FloatArray:
    """Darkness-weighted centroid in a disk of radius_px around guess (col, row), iterated to convergence; the
    disk is clipped to the scan unless `strict` (then a disk crossing the edge is refused: the mark is cut)."""
    c = guess.astype(np.float64)
    rows, cols = darkness.shape
    for _ in range(30):
        c0, c1 = int(math.floor(c[0] - radius_px)), int(math.ceil(c[0] + radius_px)) + 1
        r0, r1 = int(math.floor(c[1] - radius_px)), int(math.ceil(c[1] + radius_px)) + 1
        if strict and (c0 < 0 or r0 < 0 or c1 > cols or r1 > rows):
            raise InputError("a fiducial lies at or beyond the edge of the scan: scan the whole mask page "
                             "including the four corner marks")
        c0, r0, c1, r1 = max(c0, 0), max(r0, 0), min(c1, cols), min(r1, rows)
        yy, xx = np.mgrid[r0:r1, c0:c1] + 0.5
        w = darkness[r0:r1, c0:c1] * (np.hypot(xx - c[0], yy - c[1]) <= radius_px)
        if not w.sum() > 0:
            raise InputError("no fiducial mark found near its expected place: is this a scan of a filtercam mask?")
        new: npt.NDArray[np.float64] = np.array([(w * xx).sum(), (w * yy).sum()]) / w.sum()
        if np.hypot(*(new - c)) < 1e-4:
            return new
        c = new
    return c


def measure_transmission(scan: npt.ArrayLike, dpi: float, n_pixels: int, pixel_mm: float) -> MeasuredFilm:
    """The transmission of an N-pixel mask (design pitch pixel_mm) from its flatbed scan at `dpi`."""
    img = np.asarray(scan, dtype=np.float64)
    if img.ndim != 2 or not np.all(np.isfinite(img)):
        raise InputError("a scan must be a finite 2-D transmission image")
    p = MM_PER_INCH / dpi
    margin = 0.75 * math.sqrt(2.0) * p  # a scan pixel whose centre is this far inside lies wholly in the cell
    if pixel_mm - 2 * margin < 2 * p:
        raise InputError(f"{dpi:g} dpi resolves a {pixel_mm * 1000:.1f} µm film pixel with fewer than 2 whole scan "
                         f"pixels across; scan at ≥ {MM_PER_INCH * (2 + 1.5 * math.sqrt(2)) / pixel_mm:.0f} dpi")
    darkness = np.median(img) - img  # the page is mostly clear film
    dark = np.argwhere(darkness > 0.5 * darkness.max())[:, ::-1] + 0.5  # (col, row) of inked pixels
    design = fiducial_centres(n_pixels, pixel_mm)
    coarse = [dark[np.argmax(dark @ np.array(sign))] for sign in ((-1, -1), (1, -1), (-1, 1), (1, 1))]
    arm_px = 2.0 * FIDUCIAL_RADIUS_MM / p
    found = []
    for guess in coarse:  # the outermost inked pixel is the end of a cross arm or the ring: pull inwards
        inward = np.sign(np.mean(coarse, axis=0) - guess)
        rough = _centroid(darkness, guess + inward * 0.7 * arm_px, 1.5 * arm_px, strict=False)
        found.append(_centroid(darkness, rough, 1.1 * arm_px, strict=True))
    scan_pts = np.array(found)
    lhs = np.hstack([design, np.ones((4, 1))])
    sol, *_ = np.linalg.lstsq(lhs, scan_pts, rcond=None)
    matrix, offset = sol[:2].T, sol[2]
    rms = float(np.sqrt(np.mean((lhs @ sol - scan_pts) ** 2)))
    inv = np.linalg.inv(matrix)
    rows, cols = img.shape
    yy, xx = np.mgrid[0:rows, 0:cols] + 0.5
    d = inv @ (np.stack([xx.ravel(), yy.ravel()]) - offset[:, None])  # design mm of every scan pixel centre
    u = d / pixel_mm + 0.5 * n_pixels
    cell = np.floor(u).astype(np.int64)
    frac = u - cell
    inner = margin / pixel_mm
    keep = (np.all((cell >= 0) & (cell < n_pixels), axis=0)
            & np.all((frac > inner) & (frac < 1 - inner), axis=0))
    idx = cell[1, keep] * n_pixels + cell[0, keep]
    v = img.ravel()[keep]
    count = np.bincount(idx, minlength=n_pixels**2).astype(np.float64)
    if count.min() < 2:
        raise InputError("some film pixels are covered by fewer than 2 scan pixels: scan at a higher resolution")
    mean = np.bincount(idx, v, minlength=n_pixels**2) / count
    var = (np.bincount(idx, v**2, minlength=n_pixels**2) - count * mean**2) / (count - 1)
    sigma = np.sqrt(np.maximum(var, 0.0) / count)
    return MeasuredFilm(mean.reshape(n_pixels, n_pixels), sigma.reshape(n_pixels, n_pixels), matrix, offset, rms)
