# SPDX-License-Identifier: MIT
"""The head's geometry from a calibration scan (docs/calibration.md §5).

A pinhole LED (a point source) is seen through the head's film by every head of a small grid, at one or more
source heights whose differences are known. A point source projects the film onto the sensor (no integral: each
sensor point sees one film point), so the image is a closed-form function of the geometry — filter–sensor
distance d, pixel pitch p, the film's offset and rotation over the sensor, the gantry's step scales and skew —
and of nuisance parameters (the source's position and each height's intensity). Weighted non-linear least squares
(Levenberg–Marquardt) fits them all; their covariance is (JᵀWJ)⁻¹ from the Jacobian and the per-pixel variance.
A scan whose shadow geometry does not determine a parameter (one source height, one position, one row) is refused
naming the parameter and the rank of the Jacobian.

Example::

    scan = PinholeScan(images, variance, h=1.0, dz=(0.0, 10.0))        # images[k, m, n, row, col]
    fit = fit_geometry(scan, film, HeadGeometry(d=20.0, pitch=0.1), Pinhole(0.0, 0.0, 50.0))
    fit.geometry.d, fit.sigma["d"]
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics.imperfect import Film, Gantry, film_weights, sample_film
from filtercam.optics.reconstruct import ScanGeometry

FloatArray = npt.NDArray[np.float64]

GEOMETRY_PARAMETERS = ("d", "pitch", "offset_x", "offset_y", "rotation", "scale_x", "scale_y", "skew")
SOURCE_PARAMETERS = ("source_x", "source_y", "source_z")
RANK_RCOND = 1e-7  # relative singular value of the column-normalised Jacobian below which a direction is unmeasured


@dataclass(frozen=True)
class HeadGeometry:
    """A head's geometry (mm, rad): filter–sensor distance d, square pixel pitch, the film centre's offset from the
    sensor centre (on S), the film's rotation about its centre (counter-clockwise x → y, relative to the sensor's
    axes), and the gantry (step scales and skew, :class:`filtercam.optics.imperfect.Gantry`)."""

    d: float
    pitch: float
    offset_x: float = 0.0
    offset_y: float = 0.0
    rotation: float = 0.0
    gantry: Gantry = Gantry()

    def vector(self) -> FloatArray:
        """The parameters in the order of GEOMETRY_PARAMETERS."""
        g = self.gantry
        return np.array([self.d, self.pitch, self.offset_x, self.offset_y, self.rotation, g.scale_x, g.scale_y,
                         g.skew])

    def commanded(self, x: float, y: float) -> tuple[float, float]:
        """The gantry displacement to command so that the head really moves by (x, y) mm: G⁻¹·(x, y) with
        G = [[scale_x, scale_y·sin skew], [0, scale_y·cos skew]] (docs/calibration.md §5.5)."""
        g = self.gantry
        n = y / (g.scale_y * math.cos(g.skew))
        return (x - g.scale_y * math.sin(g.skew) * n) / g.scale_x, n

    @classmethod
    def from_vector(cls, v: Sequence[float] | FloatArray) -> HeadGeometry:
        """Inverse of vector()."""
        d, pitch, ox, oy, rot, sx, sy, skew = (float(x) for x in v)
        return cls(d, pitch, ox, oy, rot, Gantry(sx, sy, skew))


@dataclass(frozen=True)
class Pinhole:
    """The calibration source: a point at (x, y) mm in the scan's frame (head (0, 0) at (x0, y0)) and height z mm
    above S at the first source height; height k is z + dz[k]."""

    x: float
    y: float
    z: float


@dataclass(frozen=True)
class PinholeScan:
    """A calibration scan: images[k, m, n, row, col] (any linear unit) of the pinhole at source height k, and the
    per-pixel variance (same shape). h: the designed gantry step (mm); dz: the known height offsets (dz[0] = 0);
    subsamples: the pixel response is the mean of subsamples² points per pixel (the model's pixel average)."""

    images: FloatArray
    variance: FloatArray
    h: float
    dz: tuple[float, ...] = (0.0,)
    x0: float = 0.0
    y0: float = 0.0
    subsamples: int = 2

    def __post_init__(self) -> None:
        e, v = np.asarray(self.images), np.asarray(self.variance)
        if e.ndim != 5 or v.shape != e.shape:
            raise InputError(f"a calibration scan needs images and variance of one shape (heights, nx, ny, rows, "
                             f"cols), not {e.shape} and {v.shape}")
        if e.shape[0] != len(self.dz) or (self.dz and self.dz[0] != 0.0):
            raise InputError(f"{e.shape[0]} source heights need {e.shape[0]} height offsets dz starting at 0, not "
                             f"{self.dz}")
        if not (np.all(np.isfinite(e)) and np.all(np.isfinite(v)) and np.all(v > 0)):
            raise InputError("calibration images must be finite and their variance finite and positive")
        if not (self.h > 0 and self.subsamples >= 1):
            raise InputError(f"the gantry step h must be positive ({self.h}) and subsamples ≥ 1 ({self.subsamples})")


def _shadow(geometry: HeadGeometry, pinhole: Pinhole, h: float, dz: Sequence[float],
            shape: tuple[int, int, int, int], x0: float, y0: float,
            subsamples: int) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    """Per source height: the film-frame point ζ = (ζx, ζy) each sub-sample point of every sensor sees the pinhole
    through, and the falloff (D/r)³ there, each (nx, ny, rows·s, cols·s) (docs/calibration.md §5.1)."""
    nx, ny, rows, cols = shape
    s, g = subsamples, geometry
    scan = ScanGeometry(h=h, d=g.d, pitch_x=g.pitch, pitch_y=g.pitch, x0=x0, y0=y0)
    pos = np.array([[g.gantry.position(scan, m, n) for n in range(ny)] for m in range(nx)])  # (nx, ny, 2)
    px, py = pos[:, :, 0, None, None], pos[:, :, 1, None, None]
    u = (np.arange(cols * s) + 0.5) / s - 0.5 * cols  # sub-sample centres in pixels from the sensor centre
    v = (np.arange(rows * s) + 0.5) / s - 0.5 * rows
    wx = px + g.pitch * u[None, None, None, :]  # (nx, ny, 1, cols·s): world position of the sensor point
    wy = py + g.pitch * v[None, None, :, None]  # (nx, ny, rows·s, 1)
    c, sn = math.cos(g.rotation), math.sin(g.rotation)
    out = []
    for dzk in dz:
        z = pinhole.z + dzk
        depth = z + g.d
        xi = pinhole.x + (wx - pinhole.x) * (z / depth) - px - g.offset_x  # the ray's crossing of S, film frame
        eta = pinhole.y + (wy - pinhole.y) * (z / depth) - py - g.offset_y
        fall = (depth / np.sqrt((wx - pinhole.x) ** 2 + (wy - pinhole.y) ** 2 + depth**2)) ** 3
        zx, zy = np.broadcast_arrays(c * xi + sn * eta, -sn * xi + c * eta)  # R⁻¹ applied
        out.append((zx, zy, np.broadcast_to(fall, zx.shape)))
    return out


def render_pinhole(film: Film, geometry: HeadGeometry, pinhole: Pinhole, intensity: Sequence[float] | FloatArray,
                   h: float, dz: Sequence[float], shape: tuple[int, int, int, int], *, x0: float = 0.0,
                   y0: float = 0.0, subsamples: int = 2,
                   falloff: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
    """The images (heights, nx, ny, rows, cols) of the pinhole through `film`, and the radiometric falloff
    (D/r)³ at the sub-sample points (docs/calibration.md §5.1). `falloff` given: use it instead (the shadow's
    geometry alone, for the identifiability test)."""
    nx, ny, rows, cols = shape
    s = subsamples
    images, falloffs = [], []
    for k, (zx, zy, fall) in enumerate(_shadow(geometry, pinhole, h, dz, shape, x0, y0, s)):
        f = sample_film(film.filter2d, film.pixel_mm, zx, zy)
        if falloff is not None:
            fall = falloff[k]
        falloffs.append(fall)
        fine = intensity[k] * fall * f
        images.append(fine.reshape(nx, ny, rows, s, cols, s).mean(axis=(3, 5)))
    return np.asarray(images, dtype=np.float64), np.asarray(falloffs, dtype=np.float64)


def simulate_pinhole_scan(film: Film, truth: HeadGeometry, pinhole: Pinhole, intensity: Sequence[float], h: float,
                          dz: Sequence[float], shape: tuple[int, int, int, int], *, read_noise: float,
                          gain: float, rng: np.random.Generator, x0: float = 0.0, y0: float = 0.0,
                          subsamples: int = 2) -> PinholeScan:
    """The calibration scan a head of geometry `truth` records, with Gaussian noise of variance
    read_noise² + gain·|E| per pixel (read and shot noise), and that variance as the scan's."""
    clean, _ = render_pinhole(film, truth, pinhole, intensity, h, dz, shape, x0=x0, y0=y0, subsamples=subsamples)
    var = read_noise**2 + gain * np.abs(clean)
    noisy = clean + np.sqrt(var) * rng.standard_normal(clean.shape)
    return PinholeScan(noisy, var, h, tuple(float(v) for v in dz), x0, y0, subsamples)


@dataclass(frozen=True)
class GeometryFit:
    """The fitted geometry with its standard deviations, the fitted source and intensities, the covariance of all
    parameters (order: `names`), and the fit's χ² with its degrees of freedom (χ²/dof ≈ 1 when the model and the
    variance are right)."""

    geometry: HeadGeometry
    sigma: dict[str, float]
    pinhole: Pinhole
    intensity: tuple[float, ...]
    covariance: FloatArray
    names: tuple[str, ...]
    chi2: float
    dof: int
    iterations: int

    def normalised_errors(self, truth: HeadGeometry) -> dict[str, float]:
        """(fitted − truth)/σ per geometry parameter."""
        diff = self.geometry.vector() - truth.vector()
        return {n: float(diff[i] / self.sigma[n]) for i, n in enumerate(GEOMETRY_PARAMETERS)}


class _Problem:
    """The least-squares problem: θ = (geometry, source x y z, intensity per height), weighted residuals."""

    def __init__(self, scan: PinholeScan, film: Film) -> None:
        self.scan, self.film = scan, film
        self.shape = scan.images.shape[1:]
        self.heights = len(scan.dz)
        self.names = GEOMETRY_PARAMETERS + SOURCE_PARAMETERS + tuple(f"intensity_{k}" for k in range(self.heights))
        self.weight = 1.0 / np.sqrt(scan.variance)

    def model(self, theta: FloatArray, falloff: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        geometry = HeadGeometry.from_vector(theta[:8])
        pinhole = Pinhole(float(theta[8]), float(theta[9]), float(theta[10]))
        return render_pinhole(self.film, geometry, pinhole, theta[11:], self.scan.h, self.scan.dz,
                              self.shape, x0=self.scan.x0, y0=self.scan.y0,
                              subsamples=self.scan.subsamples, falloff=falloff)

    def residual(self, theta: FloatArray) -> FloatArray:
        return np.asarray(((self.scan.images - self.model(theta)[0]) * self.weight).ravel(), dtype=np.float64)

    def steps(self, theta: FloatArray) -> FloatArray:
        """Central-difference steps: small against each parameter's natural scale."""
        p = abs(theta[1])
        scale = np.array([abs(theta[0]), p, p, p, 1.0, 1.0, 1.0, 1.0, p, p, abs(theta[10]),
                          *np.abs(theta[11:])])
        return np.asarray(1e-6 * np.maximum(scale, 1e-12), dtype=np.float64)

    def jacobian(self, theta: FloatArray, falloff: FloatArray | None = None) -> FloatArray:
        """∂(weighted model)/∂θ by central differences, (pixels, parameters)."""
        cols = []
        for j, step in enumerate(self.steps(theta)):
            up, down = theta.copy(), theta.copy()
            up[j] += step
            down[j] -= step
            diff = self.model(up, falloff)[0] - self.model(down, falloff)[0]
            cols.append((diff * self.weight).ravel() / (2.0 * step))
        return np.stack(cols, axis=1)


def _unconstrained(problem: _Problem, theta: FloatArray) -> tuple[list[str], int, FloatArray]:
    """Parameters in the (numerical) null space of the shadow geometry's column-normalised Jacobian, its rank and
    its relative singular values."""
    _, falloff = problem.model(theta)
    jac = problem.jacobian(theta, falloff)
    norms = np.linalg.norm(jac, axis=0)
    zero = norms <= 1e-12 * norms.max()
    sv, vt = np.linalg.svd(jac / np.where(zero, 1.0, norms), full_matrices=False)[1:]
    rel = sv / sv[0]
    null = vt[rel < RANK_RCOND]
    weight = np.sum(null**2, axis=0) if len(null) else np.zeros(len(norms))
    names = [n for j, n in enumerate(problem.names) if zero[j] or weight[j] > 1e-2]
    return names, int(np.sum(rel >= RANK_RCOND)), rel


def _why(names: Sequence[str], scan: PinholeScan) -> str:
    nx, ny = scan.images.shape[1:3]
    reasons = []
    if nx * ny == 1:
        reasons.append("a single position does not measure the gantry at all")
    elif nx == 1 or ny == 1:
        reasons.append("a single row or column of positions does not measure the other gantry axis")
    if len(scan.dz) == 1 and any(n in names for n in ("d", "pitch", "offset_x", "offset_y")):
        reasons.append("one source height cannot separate d from the source height, the pitch and step scales "
                       "from d/z, or the filter offset from the source position (docs/calibration.md §5.2): "
                       "add a second source height at a known distance")
    return "; ".join(reasons) if reasons else "the scan's geometry is degenerate"


def _levenberg_marquardt(problem: _Problem, theta: FloatArray,
                         max_iterations: int) -> tuple[FloatArray, FloatArray, float, int]:
    """Minimise |residual|². Converged when the Gauss–Newton step moves every parameter by < 10⁻² of its σ, or
    when no step lowers the cost while that step is < 0.5 σ (the film's bilinear interpolation has kinks: the
    cost is piecewise quadratic, which limits the minimisation to a small fraction of σ). Returns θ, the Jacobian
    and the cost there, and the iterations taken."""
    r = problem.residual(theta)
    cost, lam = float(r @ r), 1e-3
    for iterations in range(1, max_iterations + 1):
        jac = problem.jacobian(theta)
        hess, grad = jac.T @ jac, jac.T @ r
        sigma = np.sqrt(np.diag(np.linalg.inv(hess)))
        gauss_newton = float(np.max(np.abs(np.linalg.solve(hess, grad)) / sigma))
        if gauss_newton < 1e-2:
            return theta, jac, cost, iterations
        damp = np.diag(np.diag(hess))
        while True:
            trial = theta + np.linalg.solve(hess + lam * damp, grad)
            r_trial = problem.residual(trial)
            cost_trial = float(r_trial @ r_trial)
            if cost_trial < cost:
                break
            lam *= 4.0
            if lam > 1e12:
                if gauss_newton < 0.5:
                    return theta, jac, cost, iterations
                raise InputError("the geometry fit did not converge: the nominal geometry or source position is "
                                 "too far from the truth (the shadow must overlap its model)")
        theta, r, cost, lam = trial, r_trial, cost_trial, max(lam / 3.0, 1e-9)
    raise InputError(f"the geometry fit did not converge in {max_iterations} iterations: check the nominal geometry "
                     "and source position")


def fit_geometry(scan: PinholeScan, film: Film, nominal: HeadGeometry, source: Pinhole, *,
                 max_iterations: int = 50) -> GeometryFit:
    """Fit the head's geometry to a calibration scan, starting from the nominal geometry and the source's nominal
    position. Refuses (InputError) a scan that does not determine every parameter."""
    problem = _Problem(scan, film)
    theta = np.concatenate([nominal.vector(), [source.x, source.y, source.z], np.ones(problem.heights)])
    unit, _ = problem.model(theta)  # intensity 1: the first guess of each intensity is linear least squares
    w2 = problem.weight**2
    for k in range(problem.heights):
        denom = float(np.sum(w2[k] * unit[k] ** 2))
        if denom <= 0:
            raise InputError(f"the pinhole's shadow misses every sensor at source height {k}: check the nominal "
                             "source position and the film")
        theta[11 + k] = float(np.sum(w2[k] * unit[k] * scan.images[k])) / denom
    names, rank, rel = _unconstrained(problem, theta)
    if names:
        raise InputError(f"the calibration scan does not constrain {', '.join(names)}: the Jacobian of the shadow "
                         f"geometry has rank {rank} of {len(problem.names)} (smallest relative singular value "
                         f"{rel[-1]:.1e}); {_why(names, scan)}")
    theta, jac, cost, iterations = _levenberg_marquardt(problem, theta, max_iterations)
    covariance = np.asarray(np.linalg.inv(jac.T @ jac), dtype=np.float64)
    sigma = np.sqrt(np.diag(covariance))
    return GeometryFit(HeadGeometry.from_vector(theta[:8]),
                       {n: float(sigma[i]) for i, n in enumerate(GEOMETRY_PARAMETERS)},
                       Pinhole(float(theta[8]), float(theta[9]), float(theta[10])),
                       tuple(float(v) for v in theta[11:]), covariance, problem.names, cost,
                       jac.shape[0] - theta.size, iterations)



@dataclass(frozen=True)
class PinholeFilm:
    """A film pass measured through the head: transmission[j, i] on the film's design grid and its standard
    deviation (NaN where no sensor point saw the cell), from the pinhole images (docs/calibration.md §5.7)."""

    transmission: FloatArray
    sigma: FloatArray


def pinhole_intensities(open_scan: PinholeScan, geometry: HeadGeometry, pinhole: Pinhole) -> tuple[float, ...]:
    """The pinhole's intensity at each height from exposures with the film removed (E = I_k·(D/r)³)."""
    n = open_scan.images.shape
    s = open_scan.subsamples
    w = 1.0 / open_scan.variance
    out = []
    for k, (_, _, fall) in enumerate(_shadow(geometry, pinhole, open_scan.h, open_scan.dz, n[1:],
                                             open_scan.x0, open_scan.y0, s)):
        unit = fall.reshape(n[1], n[2], n[3], s, n[4], s).mean(axis=(3, 5))
        out.append(float(np.sum(w[k] * unit * open_scan.images[k]) / np.sum(w[k] * unit**2)))
    return tuple(out)


def measure_pinhole_film(scan: PinholeScan, shape: tuple[int, int], pixel_mm: float, geometry: HeadGeometry,
                         pinhole: Pinhole, intensity: Sequence[float]) -> PinholeFilm:
    """The transmission of the film pass seen in `scan`, on a grid of `shape` cells of `pixel_mm`: the images are
    linear in the film's values, E = A·T (A[pixel, cell]: the pixel's mean of I_k·(D/r)³ times the cell's bilinear
    weight at ζ, through the measured geometry), so T = (AᵀWA)⁻¹AᵀW·E with covariance (AᵀWA)⁻¹ over the cells the
    scan sees (docs/calibration.md §5.7)."""
    n = scan.images.shape
    s = scan.subsamples
    padded = (shape[0] + 2) * (shape[1] + 2)
    # the pixel (flat index into the images) each sub-sample point belongs to, in the layout of _shadow
    pixel = np.arange(int(np.prod(n[1:]))).reshape(n[1], n[2], n[3], 1, n[4], 1)
    pixel = np.broadcast_to(pixel, (n[1], n[2], n[3], s, n[4], s)).reshape(n[1], n[2], n[3] * s, n[4] * s)
    a = np.zeros((n[0], int(np.prod(n[1:])), padded))  # per height: pixels × padded film cells
    for k, (zx, zy, fall) in enumerate(_shadow(geometry, pinhole, scan.h, scan.dz, n[1:],
                                               scan.x0, scan.y0, s)):
        for idx, weight in film_weights(shape, pixel_mm, zx, zy):
            np.add.at(a[k], (pixel.ravel(), idx.ravel()), (intensity[k] * fall * weight).ravel() / (s * s))
    interior = np.pad(np.ones(shape, dtype=bool), 1).ravel()  # the zero border is opaque, not unknown
    w = 1.0 / np.sqrt(scan.variance.ravel())
    design = a.reshape(-1, padded)[:, interior] * w[:, None]
    normal = design.T @ design
    seen = np.diag(normal) > 1e-6 * np.diag(normal).max()
    cov = np.linalg.inv(normal[np.ix_(seen, seen)])
    t = np.full(shape[0] * shape[1], np.nan)
    sigma = np.full_like(t, np.nan)
    t[seen] = cov @ (design[:, seen].T @ (scan.images.ravel() * w))
    sigma[seen] = np.sqrt(np.diag(cov))
    return PinholeFilm(t.reshape(shape), sigma.reshape(shape))
