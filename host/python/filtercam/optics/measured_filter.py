# SPDX-License-Identifier: MIT
"""Reconstruction with a measured filter: the Gram matrix between the film Φ̃′ and the basis Φ replaces the
identity of ideal biorthogonality (docs/calibration.md §2).

With the film Φ̃′ at every position, exact-mode basis Ψ (Eq. 5) and the world sensor point w shared by all heads,

    E_mn(w) = Σ_kl A[l, k] · I_{m+k, n+l}(w),   A[l, k] = ∫∫ Φ̃′(ζ, θ) Φ(ζ − k) Φ(θ − l) dζ dθ,

where I_jk is the image the ideal head would have recorded. For a designed film A = δ; for a measured one the
small banded (block-Toeplitz) system is solved at every world sensor point, giving the ideal images, which the
unchanged reconstruction (:func:`filtercam.optics.reconstruct.reconstruct`) turns into the light field. The images'
variance goes through the same solve and the reconstruction's weights w: var L = (1/G²)·((wᵀA⁻¹)∘²)·var E per world
point (docs/calibration.md §2.4).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics import bases
from filtercam.optics.bases import BasisName
from filtercam.optics.imperfect import Film
from filtercam.optics.masks import MaskPass
from filtercam.optics.reconstruct import LightField, ScanGeometry, inverse_g, reconstruct

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class GramKernel:
    """kernel[l + K, k + K] = ∫∫Φ̃′_00 Φ_k Φ_l (k along x, l along y), |k|, |l| ≤ K; defect = max|A − δ|."""

    kernel: FloatArray
    half: int
    basis: BasisName

    @property
    def defect(self) -> float:
        """The biorthogonality defect max_kl |A[l, k] − δ_k0 δ_l0|."""
        ideal = np.zeros_like(self.kernel)
        ideal[self.half, self.half] = 1.0
        return float(np.max(np.abs(self.kernel - ideal)))

    @property
    def reach(self) -> int:
        """The largest |k| or |l| of a non-zero entry (the kernel array may be wider than the film's reach)."""
        rows, cols = np.nonzero(np.abs(self.kernel) > 1e-12 * np.abs(self.kernel).max())
        return int(max(np.abs(rows - self.half).max(), np.abs(cols - self.half).max()))


def _cell_integrals(basis: BasisName, n: int, step: float, half: int) -> FloatArray:
    """C[k + K, i] = ∫ over film pixel i (unit spacing, centre (i + ½ − n/2)·step) of Φ(ζ − k) dζ."""
    from filtercam import _core

    phi = bases.basis(basis)
    cell = _core.filter_from_pieces(-0.5 * step, step, np.ones((1, 1)))
    centres = (np.arange(n) + 0.5 - 0.5 * n) * step
    return np.array([[phi.integrate_product(cell, float(c - k)) for c in centres] for k in range(-half, half + 1)])


def gram_kernel(film2d: FloatArray, pixel_mm: float, spacing_mm: float, basis: BasisName) -> GramKernel:
    """The Gram kernel of a film (filter2d[j, i] in the units of MaskSet.filter2d) against basis Φ, exact for a
    film that is constant on each pixel."""
    f = np.asarray(film2d, dtype=np.float64)
    if f.ndim != 2 or f.shape[0] != f.shape[1] or not np.all(np.isfinite(f)):
        raise InputError(f"a film must be a finite square 2-D array, not shape {f.shape}")
    step = pixel_mm / spacing_mm
    lo, hi = bases.basis(basis).support()
    half = int(math.ceil(0.5 * f.shape[0] * step + max(-lo, hi) - 1e-12))
    c = _cell_integrals(basis, f.shape[0], step, half)
    return GramKernel(c @ f @ c.T, half, basis)


def film_gram(film: Film, basis: BasisName) -> GramKernel:
    """gram_kernel() of a :class:`Film`."""
    return gram_kernel(film.filter2d, film.pixel_mm, film.spacing_mm, basis)


def rotated_gram(film: Film, rotation: float, basis: BasisName, *, subdivisions: int = 4,
                 order: int = 3) -> GramKernel:
    """The Gram kernel of `film` rotated by `rotation` (rad, counter-clockwise x → y) about its centre over the
    sensor: A[l, k] = ∫∫ Φ̃′(u, v) Φ((Ru)_x − k) Φ((Ru)_y − l) du dv in the film's own frame
    (docs/calibration.md §5.8). Gauss–Legendre of `order` points on subdivisions × subdivisions sub-cells of every
    film pixel: Φ's knots cross the rotated pixels, so the rule is not exact (its error falls with the sub-cell
    size); rotation 0 is gram_kernel (exact)."""
    if rotation == 0.0:
        return film_gram(film, basis)
    f = np.asarray(film.filter2d, dtype=np.float64)
    n, step = f.shape[0], film.pixel_mm / film.spacing_mm
    nodes, weights = np.polynomial.legendre.leggauss(order)
    sub = step / subdivisions
    within = ((np.arange(subdivisions)[:, None] + 0.5 + 0.5 * nodes[None, :]) * sub).ravel() - 0.5 * step
    u = ((np.arange(n) + 0.5 - 0.5 * n)[:, None] * step + within[None, :]).ravel()  # pixel i's points, in order
    w = np.tile(np.tile(0.5 * sub * weights, subdivisions), n)
    values = np.repeat(np.repeat(f, within.size, axis=0), within.size, axis=1) * np.outer(w, w)  # [v, u]
    c, s = math.cos(rotation), math.sin(rotation)
    x = c * u[None, :] - s * u[:, None]
    y = s * u[None, :] + c * u[:, None]
    phi = bases.basis(basis)
    lo, hi = phi.support()
    half = int(math.ceil(0.5 * n * step * (abs(c) + abs(s)) + max(-lo, hi) - 1e-12))
    shifts = range(-half, half + 1)
    px = np.stack([np.asarray(phi.eval((x - k).ravel())) for k in shifts])
    py = np.stack([np.asarray(phi.eval((y - k).ravel())) for k in shifts])
    return GramKernel((py * values.ravel()) @ px.T, half, basis)


def pass_defects(passes: Sequence[MaskPass], measured: dict[str, FloatArray], pixel_mm: float, spacing_mm: float,
                 basis: BasisName) -> dict[str, float]:
    """Per mask pass: max over shifts of |σ_p w_p ∫∫(T̃_p − T_p)Φ_kΦ_l| — that pass's share of the defect."""
    out = {}
    for p in passes:
        if p.name not in measured:
            raise InputError(f"no measured transmission for pass {p.name!r}")
        diff = p.sign * p.weight * (np.asarray(measured[p.name], dtype=np.float64) - p.transmission)
        out[p.name] = float(np.max(np.abs(gram_kernel(diff, pixel_mm, spacing_mm, basis).kernel)))
    return out


def _steps(geometry: ScanGeometry) -> tuple[int, int]:
    qs = []
    for pitch, axis in ((geometry.pitch_x, "x"), (geometry.pitch_y, "y")):
        q = geometry.h / pitch
        if abs(q - round(q)) > 1e-9 * q or round(q) < 1:
            raise InputError(f"h / pitch_{axis} = {q:g} is not a whole number of pixels: the heads' sensor grids do "
                             "not share the world points the Gram correction is solved at (choose h = k·pitch)")
        qs.append(int(round(q)))
    return qs[0], qs[1]


def _classes(n_world: int, size: int, q: int, n_heads: int) -> list[tuple[int, int, int, int]]:
    """Contiguous runs [w0, w1) of world indices covered by the same head range [m0, m1]."""
    runs: list[tuple[int, int, int, int]] = []
    for w in range(n_world):
        m0, m1 = max(0, -((size - 1 - w) // q)), min(n_heads - 1, w // q)
        if runs and runs[-1][2:] == (m0, m1):
            runs[-1] = (runs[-1][0], w + 1, m0, m1)
        else:
            runs.append((w, w + 1, m0, m1))
    return runs


Heads = list[tuple[int, int]]


def _per_world_point(images: npt.ArrayLike, geometry: ScanGeometry, gram: GramKernel,
                     apply: Callable[[FloatArray, FloatArray, Heads], FloatArray]) -> FloatArray:
    """At each world sensor point, `apply`(A, E, heads) over the heads (m, n) that see it (A: the Gram matrix
    between those heads, E: their images there, one row per head); heads outside the grid or whose sensor misses
    the point are taken as dark (docs/calibration.md §2.2)."""
    e = np.asarray(images, dtype=np.float64)
    if e.ndim != 4:
        raise InputError(f"images must have 4 dimensions (m, n, rows, cols), not shape {e.shape}")
    nx, ny, rows, cols = e.shape
    qx, qy = _steps(geometry)
    kk = gram.half
    out = np.empty_like(e)
    for i0, i1, m0, m1 in _classes(cols + (nx - 1) * qx, cols, qx, nx):
        for j0, j1, n0, n1 in _classes(rows + (ny - 1) * qy, rows, qy, ny):
            heads = [(m, n) for m in range(m0, m1 + 1) for n in range(n0, n1 + 1)]
            if not heads:  # a gap between sensors narrower than h: no image holds these world points
                continue
            a = np.zeros((len(heads), len(heads)))
            for r, (m, n) in enumerate(heads):
                for c, (mm, nn) in enumerate(heads):
                    dk, dl = mm - m, nn - n
                    if abs(dk) <= kk and abs(dl) <= kk:
                        a[r, c] = gram.kernel[dl + kk, dk + kk]
            rhs = np.stack([e[m, n, j0 - n * qy:j1 - n * qy, i0 - m * qx:i1 - m * qx].ravel() for m, n in heads])
            sol = apply(a, rhs, heads)
            for r, (m, n) in enumerate(heads):
                out[m, n, j0 - n * qy:j1 - n * qy, i0 - m * qx:i1 - m * qx] = sol[r].reshape(j1 - j0, i1 - i0)
    return out


def unmix(images: npt.ArrayLike, geometry: ScanGeometry, gram: GramKernel) -> FloatArray:
    """The images (nx, ny, rows, cols) an ideal head would have recorded, from those taken with the film whose
    Gram kernel is `gram`: at each world sensor point, solve E = A·I over the heads that see it (heads outside
    the grid or whose sensor misses the point are taken as dark — docs/calibration.md §2.2)."""
    return _per_world_point(images, geometry, gram, lambda a, rhs, _: np.asarray(np.linalg.solve(a, rhs)))


def _sample_weights(basis: BasisName, heads: Heads) -> FloatArray:
    """W[r, c] = Φ(m_r − m_c)·Φ(n_r − n_c): the weight of head c's image in the exact reconstruction's sample at
    head r's position (head grid), all at one world point; a row is NaN when a head it needs is not among `heads`
    (the reconstruction marks that sample undetermined)."""
    phi = bases.basis(basis)

    def at(x: FloatArray) -> FloatArray:
        return np.asarray(phi.eval(x.ravel()), dtype=np.float64).reshape(x.shape)

    m, n = (np.array([h[i] for h in heads], dtype=np.float64) for i in (0, 1))
    w = at(m[:, None] - m[None, :]) * at(n[:, None] - n[None, :])
    shifts = np.arange(-3.0, 4.0)  # beyond every basis's support
    reach = [int(k) for k in shifts[at(shifts) != 0.0]]
    present = set(heads)
    for r, (hm, hn) in enumerate(heads):
        if any((hm + k, hn + lo) not in present for k in reach for lo in reach):
            w[r] = np.nan
    return w


def combined_variance(variance: npt.ArrayLike, geometry: ScanGeometry, gram: GramKernel) -> FloatArray:
    """The variance of Σ_c W[r, c]·I_c — the exact reconstruction's sample at head r's position before its factor
    1/G — from the per-pixel variance of the recorded images (every head position an independent exposure): at
    each world sensor point, var = ((W·A⁻¹)∘²)·var E, exact (the solve is linear and dense per point;
    docs/calibration.md §2.4); NaN where the reconstruction's sample is undetermined."""
    def apply(a: FloatArray, rhs: FloatArray, heads: Heads) -> FloatArray:
        return np.asarray((_sample_weights(gram.basis, heads) @ np.linalg.inv(a)) ** 2 @ rhs)

    return _per_world_point(variance, geometry, gram, apply)


def mix(images: npt.ArrayLike, geometry: ScanGeometry, gram: GramKernel) -> FloatArray:
    """The inverse of unmix: the images E = A·I a head with the film of Gram kernel `gram` records where the ideal
    head records `images` (same dark-outside convention; docs/calibration.md §7)."""
    return _per_world_point(images, geometry, gram, lambda a, rhs, _: np.asarray(a @ rhs))


def reconstruct_measured(images: npt.ArrayLike, geometry: ScanGeometry, gram: GramKernel, *,
                         variance: npt.ArrayLike | None = None, pixel_grid: ScanGeometry | None = None,
                         **options: Any) -> LightField:
    """Reconstruct with the measured filter: unmix() on `pixel_grid` (default `geometry`; a measured pitch keeps
    the nominal grid, calibration_io), then the ordinary exact reconstruction with gram's basis (options as for
    :func:`filtercam.optics.reconstruct.reconstruct`); `variance` of the images → the light field's through the
    correction (combined_variance, on the head grid with the box sensor basis)."""
    if options.get("mode", "exact") != "exact":
        raise InputError("the Gram correction is derived for the exact reconstruction (mode='exact')")
    if variance is not None:
        if np.shape(variance) != np.shape(images):
            raise InputError(f"variance shape {np.shape(variance)} differs from images shape {np.shape(images)}")
        if options.get("output") is not None or options.get("sensor_basis", "box") != "box" or \
                options.get("edge", "nan") != "nan":
            raise InputError("the variance through the Gram correction is derived for the head grid, the box "
                             "sensor basis and edge='nan' (docs/calibration.md §2.4)")
    grid = geometry if pixel_grid is None else pixel_grid
    lf = reconstruct(unmix(images, grid, gram), geometry, basis=gram.basis, **options)
    if variance is None:
        return lf
    rows, cols = lf.values.shape[2:]
    var = inverse_g(geometry, rows, cols) ** 2 * combined_variance(variance, grid, gram)
    return replace(lf, variance=np.where(np.isnan(lf.values), np.nan, var).astype(np.float32))
