# SPDX-License-Identifier: MIT
"""The far field of a light field: intensity I(C, γ), flux, beam and field angles, the luminous centre and the
photometric distance beyond which I(C, γ)/D² describes the illuminance (docs/photometry.md §2–3).

Photometric frame (type C): γ = 0 is the nadir (−z, the direction the measured light travels), C = 0 along +x,
C = 90° along +y (counter-clockwise seen from above). Direction (C, γ) = (sinγ cosC, sinγ sinC, −cosγ), i.e. the
ray slopes a = tanγ cosC, b = tanγ sinC. I(ω) = cosγ ∫∫_S L(x, y, ω) dx dy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.photometry import _core
from filtercam.photometry.lightfield import SampledLightField

Symmetry = Literal["none", "c0-c180", "c90-c270", "quadrant", "rotational"]
SYMMETRIES: tuple[Symmetry, ...] = ("none", "c0-c180", "c90-c270", "quadrant", "rotational")
FIVE_TIMES_RULE = 5.0   # photometric distance / largest luminous dimension: ≤ 1 % error for a Lambertian disk (§3)
FAR_FIELD_TOLERANCE = 0.01
MM2_TO_M2 = 1e-6


def _efficacy_factor(lf: SampledLightField, efficacy: float | None) -> tuple[float, str]:
    """Factor from sample units to the output quantity, and the intensity unit."""
    if efficacy is None:
        return 1.0, lf.units()["intensity"]
    if lf.quantity == "luminance":
        raise InputError("the light field is already photometric (luminance): do not give a luminous efficacy")
    if not (math.isfinite(efficacy) and efficacy > 0):
        raise InputError(f"the luminous efficacy must be positive (lm/W), not {efficacy}")
    return float(efficacy), "cd"


@dataclass(frozen=True)
class DirectionIntegral:
    """J(a_i, b_j) = ∫∫ L dx dy at every measured direction (sample units · mm²) and its variance."""

    j: npt.NDArray[np.float64]
    var: npt.NDArray[np.float64] | None

    @classmethod
    def of(cls, lf: SampledLightField) -> DirectionIntegral:
        """Positions integrate exactly to dx·dy·Σ (every φ has mass one step)."""
        area = lf.dx * lf.dy
        j = area * lf.values.sum(axis=(0, 1), dtype=np.float64)
        var = None if lf.variance is None else area**2 * lf.variance.sum(axis=(0, 1), dtype=np.float64)
        return cls(j, var)


def intensity(lf: SampledLightField, c_deg: npt.ArrayLike, gamma_deg: npt.ArrayLike,
              integral: DirectionIntegral | None = None
              ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    """I(C, γ) in the light field's intensity unit (broadcast), NaN outside the measured directions; and its
    variance (None without variance). Bilinear in (a, b) between the measured directions, as the interpolant."""
    c, g = np.broadcast_arrays(np.radians(np.asarray(c_deg, dtype=np.float64)),
                               np.radians(np.asarray(gamma_deg, dtype=np.float64)))
    dint = integral or DirectionIntegral.of(lf)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(g < 0.5 * math.pi, np.tan(g), np.inf)
        a, b = t * np.cos(c), t * np.sin(c)
        a = np.where(t == 0, 0.0, a)
        b = np.where(t == 0, 0.0, b)
    nx, ny, nb, na = lf.shape
    fa, fb = (a - lf.a0) / lf.da, (b - lf.b0) / lf.db
    inside = (fa >= -0.5) & (fa <= na - 0.5) & (fb >= -0.5) & (fb <= nb - 0.5)
    fa = np.clip(np.where(inside, fa, 0.0), 0.0, na - 1.0)
    fb = np.clip(np.where(inside, fb, 0.0), 0.0, nb - 1.0)
    i0 = np.minimum(np.floor(fa).astype(np.int64), max(na - 2, 0))
    j0 = np.minimum(np.floor(fb).astype(np.int64), max(nb - 2, 0))
    ta, tb = fa - i0, fb - j0
    i1, j1 = np.minimum(i0 + 1, na - 1), np.minimum(j0 + 1, nb - 1)
    taps = [(j0, i0, (1 - ta) * (1 - tb)), (j0, i1, ta * (1 - tb)), (j1, i0, (1 - ta) * tb), (j1, i1, ta * tb)]
    cos_g = np.cos(g)
    scale = MM2_TO_M2 * cos_g
    value = scale * sum(w * dint.j[jj, ii] for jj, ii, w in taps)
    value = np.where(inside, value, np.nan)
    if dint.var is None:
        return value, None
    var = scale**2 * sum(w**2 * dint.var[jj, ii] for jj, ii, w in taps)
    return value, np.where(inside, var, np.nan)


@dataclass(frozen=True)
class Beam:
    """Beam (50 %) and field (10 %) angles in one C-plane pair, degrees; None where the drop lies outside the
    measured directions."""

    plane: str
    beam_deg: float | None
    field_deg: float | None


@dataclass(frozen=True)
class DistanceCheck:
    """Near-field illuminance on the peak direction at distance D from the luminous centre against I/D²."""

    distance_mm: float
    near_field: float
    far_field: float

    @property
    def deviation(self) -> float:
        """I/D² relative to the near field, minus one."""
        return self.far_field / self.near_field - 1.0 if self.near_field > 0 else math.inf


@dataclass(frozen=True)
class FarField:
    """I(C, γ) on a grid with everything a photometric report states. intensity, sigma: (nC, nγ), NaN outside
    the measured directions; flux: through S from the light field itself (exact for the interpolant)."""

    c_deg: npt.NDArray[np.float64]
    gamma_deg: npt.NDArray[np.float64]
    intensity: npt.NDArray[np.float64]
    sigma: npt.NDArray[np.float64] | None
    unit: str
    flux_unit: str
    flux: float
    flux_sigma: float | None
    negative_flux: float
    gamma_covered_deg: float
    centre_mm: tuple[float, float, float]
    luminous_size_mm: float
    photometric_distance_mm: float
    checks: tuple[DistanceCheck, ...]
    beams: tuple[Beam, ...] = field(default_factory=tuple)

    @property
    def far_field_from_mm(self) -> float | None:
        """The smallest checked distance from which every farther check agrees with I/D² within 1 %."""
        ok = None
        for chk in reversed(self.checks):
            if abs(chk.deviation) > FAR_FIELD_TOLERANCE:
                break
            ok = chk.distance_mm
        return ok

    def filled(self) -> npt.NDArray[np.float64]:
        """The intensities with the unmeasured directions as 0 (what the file formats must hold)."""
        return np.nan_to_num(self.intensity, nan=0.0)

    def solid_integral(self, f: npt.NDArray[np.float64]) -> float:
        """∫ f dΩ of values on the (C, γ) grid: trapezoid in γ and in C (closed over 360°)."""
        g = np.radians(self.gamma_deg)
        per_c = _trapezoid(f * np.sin(g)[None, :], g)
        c = np.radians(np.append(self.c_deg, 360.0))
        return float(_trapezoid(np.append(per_c, per_c[:1]), c))

    def grid_flux(self) -> float:
        """∫ I dΩ over the grid (unmeasured directions as 0) — a check of the grid against the flux."""
        return self.solid_integral(self.filled())


def _trapezoid(y: npt.NDArray[np.float64], x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Trapezoid rule along the last axis."""
    return np.asarray(np.sum(0.5 * (y[..., 1:] + y[..., :-1]) * np.diff(x), axis=-1))


def gamma_covered(lf: SampledLightField) -> float:
    """The largest γ (degrees) such that every direction with γ' ≤ γ was measured."""
    a_lo, a_hi, b_lo, b_hi = lf.slope_box()
    r = min(-a_lo, a_hi, -b_lo, b_hi)
    return math.degrees(math.atan(r)) if r > 0 else 0.0


def _flux_weights(lf: SampledLightField) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Non-negative flux of every sample (dx·dy·max(L, 0)·W_ij) and W."""
    _, _, w = _core.flux(lf)
    return np.maximum(lf.values, 0.0) * w[None, None, :, :] * (lf.dx * lf.dy), w


def luminous_centre(lf: SampledLightField) -> npt.NDArray[np.float64]:
    """The point nearest (least squares, flux-weighted) to all the light field's rays: the waist of the ray
    bundle, on the emitter for a planar source (docs/photometry.md §3)."""
    wf, _ = _flux_weights(lf)
    a, b = lf.axis("a"), lf.axis("b")
    A, B = np.meshgrid(a, b)  # (nb, na)
    d = np.stack([A, B, -np.ones_like(A)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    proj = np.eye(3)[None, None] - d[..., :, None] * d[..., None, :]  # (nb, na, 3, 3)
    w_dir = wf.sum(axis=(0, 1))
    sx = np.einsum("pqji,p->ji", wf, lf.axis("x"))
    sy = np.einsum("pqji,q->ji", wf, lf.axis("y"))
    if not w_dir.sum() > 0:
        raise InputError("the light field carries no light")
    mat = np.einsum("ji,jikl->kl", w_dir, proj)
    rhs = np.einsum("jikl,jil->k", proj, np.stack([sx, sy, np.zeros_like(sx)], axis=-1))
    centre, *_ = np.linalg.lstsq(mat, rhs, rcond=1e-10)
    return np.asarray(centre)


def luminous_size(lf: SampledLightField, centre: npt.ArrayLike, fraction: float = 0.99) -> float:
    """Diameter (mm) of the circle about the centre, in the plane z = centre_z, through which `fraction` of the
    flux passes."""
    c = np.asarray(centre, dtype=np.float64)
    wf, _ = _flux_weights(lf)
    x, y, a, b = lf.axis("x"), lf.axis("y"), lf.axis("a"), lf.axis("b")
    xs = x[:, None, None, None] - a[None, None, None, :] * c[2] - c[0]
    ys = y[None, :, None, None] - b[None, None, :, None] * c[2] - c[1]
    rho = np.hypot(xs, ys).ravel()
    order = np.argsort(rho)
    cum = np.cumsum(wf.ravel()[order])
    k = int(np.searchsorted(cum, fraction * cum[-1]))
    return float(2.0 * rho[order][min(k, len(rho) - 1)])


def beam_angles(lf: SampledLightField, integral: DirectionIntegral | None = None, step_deg: float = 0.05
                ) -> tuple[Beam, ...]:
    """Beam (50 % of the plane's maximum) and field (10 %) angles in the planes C0–C180 and C90–C270."""
    dint = integral or DirectionIntegral.of(lf)
    out = []
    gmax = 89.9
    signed = np.arange(-gmax, gmax + step_deg / 2, step_deg)
    for name, c in (("C0-C180", 0.0), ("C90-C270", 90.0)):
        cs = np.where(signed >= 0, c, c + 180.0)
        i, _ = intensity(lf, cs, np.abs(signed), dint)
        peak = int(np.nanargmax(i)) if np.any(np.isfinite(i)) else -1
        angles: list[float | None] = []
        for frac in (0.5, 0.1):
            if peak < 0:
                angles.append(None)
                continue
            level = frac * i[peak]
            edges: list[float | None] = []
            for direction in (-1, 1):
                k = peak
                while 0 <= k + direction < len(i) and np.isfinite(i[k + direction]) and i[k + direction] >= level:
                    k += direction
                nxt = k + direction
                if not (0 <= nxt < len(i)) or not np.isfinite(i[nxt]):
                    edges.append(None)
                    break
                t = (i[k] - level) / (i[k] - i[nxt])
                edges.append(signed[k] + direction * t * step_deg)
            lo, hi = (edges + [None, None])[:2]
            angles.append(None if lo is None or hi is None else float(hi - lo))
        out.append(Beam(name, angles[0], angles[1]))
    return tuple(out)


def check_distances(lf: SampledLightField, centre: npt.NDArray[np.float64], size_mm: float,
                    integral: DirectionIntegral, factors: tuple[float, ...] = (1, 2, 3, 5, 10, 20, 50, 100, 200),
                    threads: int | None = None) -> tuple[DistanceCheck, ...]:
    """E from the light field on the peak direction at D = factor·size from the centre, facing the centre,
    against I/D² (points that would lie above S are skipped)."""
    a, b = lf.axis("a"), lf.axis("b")
    jp, ip = np.unravel_index(int(np.argmax(integral.j * (1 + a[None, :] ** 2 + b[:, None] ** 2) ** -0.5)),
                              integral.j.shape)
    v = np.array([a[ip], b[jp], -1.0])
    v /= np.linalg.norm(v)
    gamma = math.degrees(math.acos(-v[2]))
    c_deg = math.degrees(math.atan2(v[1], v[0]))
    i_peak, _ = intensity(lf, c_deg, gamma, integral)
    out = []
    for f in factors:
        dist = f * size_mm
        p = centre + dist * v
        if p[2] >= -1e-9:
            continue
        e, _ = _core.illuminance(lf, p[None, :], -v, _core.auto_oversample(lf, -p[2]), threads, with_variance=False)
        out.append(DistanceCheck(dist, float(e[0]), float(i_peak) / (dist**2 * MM2_TO_M2)))
    return tuple(out)


def far_field(lf: SampledLightField, c_step_deg: float = 15.0, gamma_step_deg: float = 1.0,
              gamma_max_deg: float = 90.0, efficacy: float | None = None, threads: int | None = None) -> FarField:
    """The far field on the grid C = 0, c_step, … < 360 and γ = 0, gamma_step, … ≤ gamma_max (degrees), with
    flux, beam angles, the luminous centre and size, and the photometric distance (stated and checked).
    efficacy (lm/W): converts a radiometric light field to candela and lumen."""
    for name, step, span in (("C", c_step_deg, 360.0), ("gamma", gamma_step_deg, gamma_max_deg)):
        if not (step > 0 and abs(span / step - round(span / step)) < 1e-9):
            raise InputError(f"the {name} step must divide {span:g}°, not {step:g}°")
    if gamma_max_deg not in (90.0, 180.0):
        raise InputError("the γ range ends at 90° (downward light, what S sees) or 180°")
    k, unit = _efficacy_factor(lf, efficacy)
    flux_unit = "lm" if unit == "cd" else lf.units()["flux"]
    dint = DirectionIntegral.of(lf)
    c = np.arange(0.0, 360.0 - 1e-9, c_step_deg)
    g = np.linspace(0.0, gamma_max_deg, int(round(gamma_max_deg / gamma_step_deg)) + 1)
    i, var = intensity(lf, c[:, None], g[None, :], dint)
    flux, flux_var, w = _core.flux(lf)
    neg = MM2_TO_M2 * lf.dx * lf.dy * float(np.sum(np.minimum(lf.values, 0.0) * w[None, None], dtype=np.float64))
    centre = luminous_centre(lf)
    size = luminous_size(lf, centre)
    checks = check_distances(lf, centre, size, dint, threads=threads)
    return FarField(
        c_deg=c, gamma_deg=g, intensity=k * i, sigma=None if var is None else k * np.sqrt(var), unit=unit,
        flux_unit=flux_unit, flux=k * flux, flux_sigma=None if flux_var is None else k * math.sqrt(flux_var),
        negative_flux=k * neg, gamma_covered_deg=gamma_covered(lf),
        centre_mm=(float(centre[0]), float(centre[1]), float(centre[2])), luminous_size_mm=size,
        photometric_distance_mm=FIVE_TIMES_RULE * size, checks=checks, beams=beam_angles(lf, dint))


def symmetrise(ff: FarField, symmetry: Symmetry) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
    """(C angles kept, intensities (nC', nγ) averaged over the planes the symmetry makes equal, largest relative
    deviation of a plane from its average — how far the distribution is from that symmetry)."""
    if symmetry not in SYMMETRIES:
        raise InputError(f"symmetry must be one of {', '.join(SYMMETRIES)}, not {symmetry!r}")
    step = float(ff.c_deg[1] - ff.c_deg[0]) if len(ff.c_deg) > 1 else 360.0
    need = {"none": 360.0, "c0-c180": 180.0, "c90-c270": 180.0, "quadrant": 90.0, "rotational": 360.0}[symmetry]
    if abs(need / step - round(need / step)) > 1e-9 or (
            symmetry == "c90-c270" and abs(90 / step - round(90 / step)) > 1e-9):
        raise InputError(f"a C step of {step:g}° does not fit {symmetry} symmetry (it must divide 90°)")
    data = ff.filled()
    index = {round(float(c), 6): n for n, c in enumerate(ff.c_deg)}

    def row(c: float) -> npt.NDArray[np.float64]:
        values: npt.NDArray[np.float64] = data[index[round(c % 360.0, 6)]]
        return values

    def mates(c: float) -> list[float]:
        return {"none": [c], "c0-c180": [c, -c], "c90-c270": [c, 180.0 - c],
                "quadrant": [c, -c, 180.0 - c, 180.0 + c], "rotational": list(ff.c_deg)}[symmetry]

    keep = {"none": np.arange(0.0, 360.0, step), "c0-c180": np.arange(0.0, 180.0 + step / 2, step),
            "c90-c270": np.arange(90.0, 270.0 + step / 2, step), "quadrant": np.arange(0.0, 90.0 + step / 2, step),
            "rotational": np.array([0.0])}[symmetry]
    rows, worst = [], 0.0
    peak = float(np.max(data)) if data.size else 0.0
    for c in keep:
        group = np.array([row(m) for m in mates(float(c))])
        mean = group.mean(axis=0)
        if peak > 0:
            worst = max(worst, float(np.max(np.abs(group - mean)) / peak))
        rows.append(mean)
    return keep, np.array(rows), worst
