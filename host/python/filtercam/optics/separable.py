# SPDX-License-Identifier: MIT
"""Fast forward model and ground truth of planar emitters parallel to S with axis-aligned, separable radiance
(textured panels, nearest or linear, and rectangles, unrotated and facing −z), behind a tensor-product filter.

The derivation is docs/forward-model.md §8: a ray from the sensor point Q through the filter point x meets the
emitter at p = κx − (κ−1)Q (κ = (z + d)/d), the radiance is Σ_ij tex[j, i]·u_i(p_x)·v_j(p_y) with 1D profiles
u_i, v_j, and the geometric term is expanded into separable Gaussians by Gauss–Laguerre quadrature of
(1 + s)^−2 = ∫ t e^−t e^−ts dt (s = a² + b²):

    E(Q) = Σ_r c_r Σ_ij tex[j, i] · A_ri(Q_x) · B_rj(Q_y),
    A_ri(Q_x) = ∫ Φ′(x) u_i(κx − (κ−1)Q_x − c_x) e^(−t_r ((Q_x − x)/d)²) dx    (and B alike in y).

Each 1D integral is split at the filter knots and at the texel edges' preimages and integrated by Gauss–Legendre;
pixel averages are products of 1D averages. The exact C model (`forward.irradiance(..., image_tol=0)`) stays the
reference and the tests compare against it.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from filtercam.optics.forward import Filter, Head, Sensor, Source

Array = npt.NDArray[np.float64]

X_ORDER = 8         # Gauss–Legendre nodes per smooth piece of the 1D filter integrals
GT_ORDER = 4        # Gauss–Legendre nodes per smooth piece of a pixel (ground truth: pixels split at the kinks)
LAGUERRE_TOL = 1e-13
LAGUERRE_SIZES = (8, 12, 16, 20, 24, 32, 48, 64)


def supported(source: Source) -> bool:
    """Whether `source` (a leaf) is a panel or rectangle parallel to S, unrotated and facing S."""
    from filtercam.optics.forward import LambertianRect, TexturedPanel
    if not isinstance(source, (TexturedPanel, LambertianRect)):
        return False
    p = source.pose
    return tuple(p.normal) == (0.0, 0.0, -1.0) and p.rotation == 0.0 and p.centre[2] > 0.0


def _texture(source: Source) -> tuple[Array, bool]:
    """(radiance texels [rows, cols], linear interpolation?) of a supported leaf."""
    from filtercam.optics.forward import TexturedPanel
    if isinstance(source, TexturedPanel):
        tex = np.asarray(source.texture, dtype=np.float64)
        return source.scale * tex, source.interp == "linear" and tex.size > 1
    return np.full((1, 1), source.exitance / math.pi), False  # type: ignore[attr-defined]


def _geometric_expansion(s_max: float, power: float) -> tuple[Array, Array]:
    """(c_r, t_r) with (1 + s)^−power ≈ Σ c_r e^(−t_r s) to LAGUERRE_TOL relative for 0 ≤ s ≤ s_max."""
    s = np.linspace(0.0, max(s_max, 1e-12), 257)
    exact = (1.0 + s) ** -power
    for n in LAGUERRE_SIZES:
        t, w = np.polynomial.laguerre.laggauss(n)
        c = w * t ** (power - 1.0) / math.gamma(power)
        if float(np.max(np.abs(np.exp(-np.outer(s, t)) @ c / exact - 1.0))) <= LAGUERRE_TOL:
            return c, t
    raise ValueError(f"the geometric term cannot be expanded for slopes² up to {s_max:.3g}")


def _profile_pieces(linear: bool, n: int, half: float) -> Array:
    """The breaks of the 1D texel profiles on [−half, half]: texel edges, or (linear) the texel centres."""
    edges = np.linspace(-half, half, n + 1)
    if not linear:
        return edges
    return np.concatenate([[-half], 0.5 * (edges[:-1] + edges[1:]), [half]])


Index = npt.NDArray[np.int64]


def _texel_weights(alpha: Array, linear: bool, n: int, half: float) -> tuple[Index, Index, Array, Array]:
    """For local coordinates alpha (inside the panel): texel indices i0, i1 and their weights w0, w1."""
    step = 2.0 * half / n
    f = (alpha + half) / step
    if not linear:
        i0 = np.clip(np.floor(f), 0, n - 1).astype(np.int64)
        return i0, i0, np.ones_like(alpha), np.zeros_like(alpha)
    g = np.clip(f - 0.5, 0.0, n - 1.0)  # position between texel centres, clamped in the outer half texels
    i0 = np.minimum(np.floor(g), n - 2).astype(np.int64)
    w1 = g - i0
    return i0, i0 + 1, 1.0 - w1, w1


def _axis_integrals(q: Array, centre: float, kappa: float, d: float, half: float, ntex: int, linear: bool,
                    profile: Any, h: float, head_c: float, t: Array) -> Array:
    """A[r, k, i] = ∫ Φ′((x − head_c)/h) u_i(κx − (κ−1)q_k − centre) e^(−t_r ((q_k − x)/d)²) dx."""
    knots = head_c + h * np.asarray(profile.breakpoints(), dtype=np.float64)
    linear = linear and ntex > 1
    pieces = _profile_pieces(linear, ntex, half)
    moving = (pieces[None, :] + centre + (kappa - 1.0) * q[:, None]) / kappa  # texel breaks mapped onto S
    lo = np.maximum(moving[:, :1], knots[0])
    hi = np.minimum(moving[:, -1:], knots[-1])
    br = np.sort(np.concatenate([np.broadcast_to(knots, (q.size, knots.size)), moving], axis=1), axis=1)
    br = np.clip(br, lo, np.maximum(lo, hi))  # the emitter's and the filter's supports intersected
    keep = br[:, 1:] > br[:, :-1]  # the non-empty pieces only
    k = np.broadcast_to(np.arange(q.size)[:, None], keep.shape)[keep]
    a, b = br[:, :-1][keep], br[:, 1:][keep]
    gx, gw = np.polynomial.legendre.leggauss(X_ORDER)
    x = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * gx          # (piece, node)
    w = 0.5 * (b - a)[:, None] * gw * np.asarray(profile.eval(((x - head_c) / h).ravel())).reshape(x.shape)
    qk = q[k][:, None]
    alpha = np.clip(kappa * x - (kappa - 1.0) * qk - centre, -half, half)
    i0, i1, w0, w1 = _texel_weights(alpha, linear, ntex, half)
    slope2 = ((qk - x) / d) ** 2
    kk = np.broadcast_to(k[:, None], x.shape)
    j0, j1 = (kk * ntex + i0).ravel(), (kk * ntex + i1).ravel()
    out = np.empty((t.size, q.size, ntex))
    for r, tr in enumerate(t):
        g = w * np.exp(-tr * slope2)
        acc = np.bincount(j0, (g * w0).ravel(), q.size * ntex)
        if linear:
            acc += np.bincount(j1, (g * w1).ravel(), q.size * ntex)
        out[r] = acc.reshape(q.size, ntex)
    return out


def _pixel_nodes(n: int, pitch: float, head_c: float, kinks: Array | None, sub_order: int
                 ) -> tuple[Array, Array, Index]:
    """World positions, weights (summing to 1 per pixel) and pixel index of the nodes of one sensor axis:
    sub_order Gauss–Legendre nodes per pixel, or (kinks given) GT_ORDER nodes on each piece between kinks."""
    edges = head_c + (np.arange(n + 1) - 0.5 * n) * pitch
    if kinks is None:
        gx, gw = np.polynomial.legendre.leggauss(sub_order)
        a, b, pix = edges[:-1], edges[1:], np.arange(n, dtype=np.int64)
    else:
        inside = kinks[(kinks > edges[0]) & (kinks < edges[-1])]
        br = np.unique(np.concatenate([edges, inside]))
        a, b = br[:-1], br[1:]
        pix = np.minimum(np.searchsorted(edges, 0.5 * (a + b)) - 1, n - 1)
        gx, gw = np.polynomial.legendre.leggauss(GT_ORDER)
    x = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * gx
    w = (0.5 * (b - a)[:, None] * gw) / pitch
    return x.ravel(), w.ravel(), np.repeat(pix, gx.size)


def _kinks(profile: Any, h: float, head_c: float, centre: float, kappa: float, half: float, ntex: int,
           linear: bool) -> Array:
    """Sensor positions where a texel break's preimage crosses a filter knot (the 1D integrals' kinks)."""
    knots = head_c + h * np.asarray(profile.breakpoints(), dtype=np.float64)
    pieces = _profile_pieces(linear and ntex > 1, ntex, half)
    return ((kappa * knots[:, None] - pieces[None, :] - centre) / (kappa - 1.0)).ravel()


def image(source: Source, head: Head, flt: Filter, sensor: Sensor, *, pixel: str, sub_order: int,
          what: str) -> Array:
    """The image (height, width) of one supported leaf: 'irradiance', 'gt_exact' or 'gt_approx'."""
    tex, linear = _texture(source)
    w_mm, h_mm = float(source.width), float(source.height)  # type: ignore[attr-defined]
    cx, cy, cz = map(float, source.pose.centre)  # type: ignore[attr-defined]
    d = float(head.d)
    kappa = (cz + d) / d
    prof_x = flt.profile
    assert prof_x is not None  # pinhole filters never take this route
    prof_y = flt.profile_y if flt.profile_y is not None else prof_x
    px, pt = float(sensor.pitch_x), float(sensor.pitch_t)
    gt = what.startswith("gt_")
    axes = []
    for n, pitch, head_c, centre, half, ntex, prof in (
            (sensor.width, px, head.x, cx, 0.5 * w_mm, tex.shape[1], prof_x),
            (sensor.height, pt, head.y, cy, 0.5 * h_mm, tex.shape[0], prof_y)):
        kinks = _kinks(prof, head.h, head_c, centre, kappa, half, ntex, linear) if gt else None
        if gt or pixel == "average":
            q, qw, pix = _pixel_nodes(n, pitch, head_c, kinks, sub_order)
        else:
            q = head_c + (np.arange(n) + 0.5 - 0.5 * n) * pitch
            qw, pix = np.ones(n), np.arange(n, dtype=np.int64)
        reach = float(np.max(np.abs(q - head_c))) + head.h * float(np.max(np.abs(prof.breakpoints())))
        axes.append((q, qw, pix, centre, half, ntex, prof, head_c, n, reach))
    if what == "gt_approx":
        c, t = np.ones(1), np.zeros(1)
        scale = 1.0
    else:
        s_max = (axes[0][9] / d) ** 2 + (axes[1][9] / d) ** 2
        c, t = _geometric_expansion(s_max, 2.0)
        scale = 1.0 / (d * d)
    scale *= 1.0 / head.h**2 if flt.scaling == "dual" else flt.kappa
    per_axis = []
    for q, qw, pix, centre, half, ntex, prof, head_c, n, _ in axes:
        a = _axis_integrals(q, centre, kappa, d, half, ntex, linear, prof, head.h, head_c, t)
        starts = np.searchsorted(pix, np.arange(n))  # nodes are in pixel order
        per_axis.append(np.add.reduceat(qw[None, :, None] * a, starts, axis=1))  # pixel averages
    ax, ay = per_axis  # (r, pixel, texel)
    left = ((scale * c)[:, None, None] * ay) @ tex  # (r, row, texel column)
    # Σ_r left_r·ax_rᵀ as one matrix product over the stacked (r, texel column) index
    return np.asarray(left.transpose(1, 0, 2).reshape(sensor.height, -1)
                      @ ax.transpose(0, 2, 1).reshape(-1, sensor.width))
