# SPDX-License-Identifier: MIT
"""Imperfect heads for the simulator: a misprinted filter, a wrong d, a rotated filter, a non-square gantry.

The forward model (host/src/optics, :mod:`filtercam.optics.forward`) takes a tensor-product filter. A printed
film is not one: its density curve and dot gain act on the product Φ′(ξ)Φ′(η) pointwise, and a rotated or blurred
film mixes the axes. Because the measurement is LINEAR in the filter, the film Φ̃′ (sampled on the mask's design
grid, piecewise constant per film pixel — exactly what a film recorder prints) is written as its singular value
expansion Φ̃′ = Σ_r σ_r u_r(η)·v_r(ξ) and the image is Σ_r σ_r·E[v_r ⊗ u_r], each term one call of the existing
forward model with a piecewise-constant profile. The derivation and the defect models: docs/calibration.md §1.

Example::

    ms = masks.design_masks(...)                      # the designed passes
    rng = np.random.default_rng(7)
    film = printed_filter(ms, [PrintDefects.random(rng) for _ in ms.passes])
    head = ImperfectHead(film, d=30.3, gantry=Gantry(scale_x=1.002, skew=1e-3))
    images = simulate_scan(source, head, geometry, nx, ny, sensor)
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics import forward
from filtercam.optics.masks import MaskSet
from filtercam.optics.reconstruct import ScanGeometry

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PrintDefects:
    """How one film pass deviates from its design (docs/calibration.md §1.1).

    gamma: density curve, printed density = gamma · designed density (T′ = t_clear · T^gamma);
    t_clear: transmission of the clear (unexposed) film, ≤ 1;
    dot_gain: mid-tone coverage gain g, T″ = T′ − 4g·T′(1 − T′) (g = 0.05: a 50 % tone prints as 45 %);
    blur_mm: standard deviation of the printer's Gaussian spot (mm);
    shift_mm: registration offset (dx, dy) of the printed film against the design (mm);
    rotation: rotation of the printed film about the filter centre (rad, counter-clockwise x → y).
    """

    gamma: float = 1.0
    t_clear: float = 1.0
    dot_gain: float = 0.0
    blur_mm: float = 0.0
    shift_mm: tuple[float, float] = (0.0, 0.0)
    rotation: float = 0.0

    def __post_init__(self) -> None:
        if not (self.gamma > 0 and 0 < self.t_clear <= 1 and 0 <= self.dot_gain < 0.25 and self.blur_mm >= 0
                and all(math.isfinite(v) for v in (*self.shift_mm, self.rotation))):
            raise InputError(f"print defects out of range: {self} (need gamma > 0, 0 < t_clear ≤ 1, "
                             "0 ≤ dot_gain < 0.25, blur_mm ≥ 0, finite shift and rotation)")

    @classmethod
    def random(cls, rng: np.random.Generator, severity: float = 1.0) -> PrintDefects:
        """Seeded defects of a typical film recorder, scaled by `severity` (1: γ ± 10 %, ≤ 5 % dot gain, ≤ 20 µm
        blur, 20 µm registration, 2 mrad rotation)."""
        return cls(gamma=float(1.0 + 0.1 * severity * rng.standard_normal()),
                   t_clear=float(1.0 - 0.03 * severity * rng.uniform()),
                   dot_gain=float(0.05 * severity * rng.uniform()),
                   blur_mm=float(0.02 * severity * rng.uniform()),
                   shift_mm=(float(0.02 * severity * rng.standard_normal()),
                             float(0.02 * severity * rng.standard_normal())),
                   rotation=float(0.002 * severity * rng.standard_normal()))


def _gaussian_blur(t: FloatArray, sigma_px: float) -> FloatArray:
    """Blur by a Gaussian of `sigma_px` pixels (FFT on a zero-padded grid: the film is opaque outside)."""
    if sigma_px <= 0:
        return t
    pad = int(math.ceil(4 * sigma_px)) + 1
    big = np.pad(t, pad)
    fy = np.fft.fftfreq(big.shape[0])[:, None]
    fx = np.fft.fftfreq(big.shape[1])[None, :]
    kernel = np.exp(-2.0 * (math.pi * sigma_px) ** 2 * (fx**2 + fy**2))
    out = np.real(np.fft.ifft2(np.fft.fft2(big) * kernel))
    return np.asarray(out[pad:-pad, pad:-pad], dtype=np.float64)


def film_weights(shape: tuple[int, int], pixel_mm: float, x: FloatArray,
                 y: FloatArray) -> list[tuple[npt.NDArray[np.int64], FloatArray]]:
    """Bilinear interpolation of a film of `shape` (pixel `pixel_mm`, centred on the origin) at the points (x, y)
    mm, as 4 (flat index into the film padded by one zero pixel each side, weight) pairs: the film is linear in its
    values there, falling to 0 half a pixel beyond its edge (opaque outside)."""
    n_rows, n_cols = shape
    # fractional pixel index, clipped to the zero border (index −1 and n of the film) beyond which all is 0
    fi = np.clip(x / pixel_mm - 0.5 + 0.5 * n_cols, -1.0, float(n_cols))
    fj = np.clip(y / pixel_mm - 0.5 + 0.5 * n_rows, -1.0, float(n_rows))
    i0 = np.minimum(np.floor(fi).astype(np.int64), n_cols - 1)
    j0 = np.minimum(np.floor(fj).astype(np.int64), n_rows - 1)
    wi, wj = fi - i0, fj - j0
    row0, row1 = (j0 + 1) * (n_cols + 2), (j0 + 2) * (n_cols + 2)  # indices into the padded film
    return [(row0 + i0 + 1, (1 - wj) * (1 - wi)), (row0 + i0 + 2, (1 - wj) * wi),
            (row1 + i0 + 1, wj * (1 - wi)), (row1 + i0 + 2, wj * wi)]


def sample_film(t: FloatArray, pixel_mm: float, x: FloatArray, y: FloatArray) -> FloatArray:
    """The film t[row, col] at the points (x, y) mm, bilinear between pixel centres (film_weights)."""
    padded = np.pad(t, 1).ravel()
    out = sum(w * padded[idx] for idx, w in film_weights((t.shape[0], t.shape[1]), pixel_mm, x, y))
    return np.asarray(out, dtype=np.float64)


def _place(t: FloatArray, pixel_mm: float, shift_mm: tuple[float, float], rotation: float) -> FloatArray:
    """T′(ξ) = T(R⁻¹(ξ − δ)) on the same pixel grid, bilinear between pixel centres, 0 outside the film."""
    if shift_mm == (0.0, 0.0) and rotation == 0.0:
        return t
    n_rows, n_cols = t.shape
    xi = (np.arange(n_cols) + 0.5 - 0.5 * n_cols) * pixel_mm
    eta = (np.arange(n_rows) + 0.5 - 0.5 * n_rows) * pixel_mm
    x, y = np.meshgrid(xi - shift_mm[0], eta - shift_mm[1])
    c, s = math.cos(rotation), math.sin(rotation)
    return sample_film(t, pixel_mm, c * x + s * y, -s * x + c * y)  # R⁻¹ applied


def print_pass(transmission: FloatArray, pixel_mm: float, defects: PrintDefects) -> FloatArray:
    """The transmission a film recorder with `defects` prints for the designed `transmission` (same grid):
    tone reproduction (density curve, dot gain), then the spot blur, then the placement on the head."""
    t = np.asarray(transmission, dtype=np.float64)
    if t.ndim != 2 or not np.all(np.isfinite(t)) or t.min() < 0 or t.max() > 1:
        raise InputError("a film transmission must be a finite 2-D array within [0, 1]")
    tone = defects.t_clear * np.power(t, defects.gamma)
    tone = tone - 4.0 * defects.dot_gain * tone * (1.0 - tone)
    blurred = _gaussian_blur(tone, defects.blur_mm / pixel_mm)
    return _place(blurred, pixel_mm, defects.shift_mm, defects.rotation)


@dataclass(frozen=True)
class Film:
    """A head's filter on its design grid: filter2d[j, i] = Φ̃′ in the units of MaskSet.filter2d (unit-spacing
    Φ′(ξ/h)Φ′(η/h), piecewise constant per pixel of `pixel_mm`), for spacing `spacing_mm`."""

    filter2d: FloatArray
    pixel_mm: float
    spacing_mm: float


def design_film(ms: MaskSet) -> Film:
    """The film exactly as designed (the ideal head)."""
    return Film(ms.recombine(), ms.pixel_mm, ms.spacing_mm)


def printed_filter(ms: MaskSet, defects: Sequence[PrintDefects]) -> Film:
    """The effective filter Σ_p σ_p w_p T̃_p of the passes of `ms` printed with `defects` (one per pass; the
    weights w_p are the designed ones — the reading is un-scaled as designed)."""
    if len(defects) != len(ms.passes):
        raise InputError(f"{len(ms.passes)} passes need {len(ms.passes)} defect sets, got {len(defects)}")
    total = np.zeros_like(ms.filter2d)
    for p, dfx in zip(ms.passes, defects):
        total += p.sign * p.weight * print_pass(p.transmission, ms.pixel_mm, dfx)
    return Film(total, ms.pixel_mm, ms.spacing_mm)


def separable_terms(film: Film, rtol: float = 1e-7) -> list[tuple[float, forward.Filter]]:
    """Σ_r σ_r·(v_r ⊗ u_r) = film.filter2d with σ_r > rtol·σ_0, each term a DUAL forward-model filter of
    piecewise-constant profiles (one piece per film pixel). The dropped remainder is ≤ rtol·σ_0 in spectral norm."""
    from filtercam import _core

    n_rows, n_cols = film.filter2d.shape
    u, sig, vt = np.linalg.svd(film.filter2d)
    step = film.pixel_mm / film.spacing_mm
    terms = []
    for r in range(len(sig)):
        if sig[r] <= rtol * sig[0]:
            break
        fx = _core.filter_from_pieces(-0.5 * n_cols * step, step, np.ascontiguousarray(vt[r][:, None]))
        fy = _core.filter_from_pieces(-0.5 * n_rows * step, step, np.ascontiguousarray(u[:, r][:, None]))
        terms.append((float(sig[r]), forward.Filter.dual(fx, fy)))
    return terms


def truncated(film: Film, rtol: float) -> Film:
    """The film as separable_terms(film, rtol) renders it (the simulator's truth when terms are dropped)."""
    u, sig, vt = np.linalg.svd(film.filter2d)
    k = int(np.sum(sig > rtol * sig[0]))
    return Film((u[:, :k] * sig[:k]) @ vt[:k], film.pixel_mm, film.spacing_mm)


@dataclass(frozen=True)
class Gantry:
    """Where the gantry really puts head (m, n): x0 + h·(scale_x·m + scale_y·sin(skew)·n),
    y0 + h·scale_y·cos(skew)·n — step scale per axis and the y axis tilted by `skew` rad from square."""

    scale_x: float = 1.0
    scale_y: float = 1.0
    skew: float = 0.0

    def position(self, geometry: ScanGeometry, m: int, n: int) -> tuple[float, float]:
        h = geometry.h
        return (geometry.x0 + h * (self.scale_x * m + self.scale_y * math.sin(self.skew) * n),
                geometry.y0 + h * self.scale_y * math.cos(self.skew) * n)


@dataclass(frozen=True)
class ImperfectHead:
    """The truth of a simulated head: its film, its real filter–sensor distance d (None: as designed) and gantry."""

    film: Film
    d: float | None = None
    gantry: Gantry = Gantry()


def simulate_scan(source: forward.Source, head: ImperfectHead, geometry: ScanGeometry, nx: int, ny: int,
                  sensor: forward.Sensor, *, order: int = 2, rtol: float = 1e-7,
                  threads: int | None = None) -> npt.NDArray[np.float64]:
    """Pixel-averaged images (nx, ny, height, width) of the scan `geometry` (as designed) taken by the real
    `head`, in the DUAL normalisation of docs/theory.md §3 (E_mn = Σ_p σ_p w_p E^phys_p / h²). order: Gauss–Legendre
    nodes per film pixel and axis (the film is constant on a pixel, the integrand smooth there)."""
    if abs(head.film.spacing_mm - geometry.h) > 1e-12 * geometry.h:
        raise InputError(f"the film is for spacing {head.film.spacing_mm} mm, the scan has h = {geometry.h} mm")
    if abs(sensor.pitch_x - geometry.pitch_x) > 1e-12 or abs(sensor.pitch_t - geometry.pitch_y) > 1e-12:
        raise InputError("the sensor's pixel pitch differs from the scan geometry's")
    d = geometry.d if head.d is None else head.d
    out = np.zeros((nx, ny, sensor.height, sensor.width))
    terms = separable_terms(head.film, rtol)
    for m in range(nx):
        for n in range(ny):
            x, y = head.gantry.position(geometry, m, n)
            where = forward.Head(h=geometry.h, d=d, x=x, y=y)
            for sigma, flt in terms:
                out[m, n] += sigma * forward.irradiance(source, where, flt, sensor, pixel="average", order=order,
                                                        threads=threads)
    return out
