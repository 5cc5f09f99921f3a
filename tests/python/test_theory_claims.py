# SPDX-License-Identifier: MIT
"""The claims of docs/theory.md §5 (which projection the exact reconstruction is) and §6 (the error of the
approximate coefficients), measured.

The approximate coefficient divides by G at the filter centre, G0; with a non-negative filter Φ' and radiance
L >= 0 over the filter, its relative error is  e[L] = ∫(G/G0 - 1) Φ' L dξ / ∫Φ' L dξ.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from filtercam.optics.error_analysis import bounds_at_angles, g_of_tan

D = 30.0  # filter-to-sensor distance [mm]


def _ratio(theta0: float, w: float, n: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    """Filter points ξ across a box filter of width w, and G(ξ)/G0 seen from a sensor point at angle theta0."""
    xi = np.linspace(-0.5 * w, 0.5 * w, n)
    tan0 = np.tan(theta0)
    return xi, g_of_tan(tan0 + xi / D) / g_of_tan(tan0)


def _error(ratio: np.ndarray, phi: np.ndarray, radiance: np.ndarray) -> float:
    weight = phi * radiance
    return float(np.sum((ratio - 1.0) * weight) / np.sum(weight))


def test_worst_case_is_the_one_sided_deviation_not_the_paper_bound() -> None:
    rng = np.random.default_rng(7)
    for deg in (0.0, 15.0, 30.0, 45.0, 60.0):
        theta0, w = np.radians(deg), 0.1 * D
        xi, ratio = _ratio(theta0, w)
        box = np.ones_like(xi)
        # radiance concentrated at one filter point attains |G(ξ)/G0 - 1|: the worst case is its maximum
        worst = max(abs(_error(ratio, box, (np.arange(xi.size) == k).astype(float))) for k in range(0, xi.size, 50))
        b = bounds_at_angles(theta0, w, D, "1d")
        assert abs(worst - float(b.relative_one_sided)) < 2e-3
        # no non-negative radiance does worse
        for _ in range(200):
            assert abs(_error(ratio, box, rng.random(xi.size) ** 8)) <= float(b.relative_one_sided) + 1e-12
        if deg == 45.0:  # the figures docs/theory.md quotes
            assert abs(float(b.relative_one_sided) - 0.105) < 0.001 and abs(float(b.relative) - 0.200) < 0.001
        if deg > 0.0:  # the paper's E_r over-states it, by about 2x away from the axis
            assert float(b.relative) > 1.8 * float(b.relative_one_sided)
        else:  # on the axis g0 is the maximum: the two coincide
            assert abs(float(b.relative) - float(b.relative_one_sided)) < 1e-12


def _order(radiance_change: float) -> float:
    """Log-log slope of the error against w/d at 30°, for radiance changing linearly by `radiance_change` (a
    fraction of its mean) across the filter, and a symmetric (box) filter."""
    ws = np.array([0.01, 0.02, 0.04]) * D
    errs = []
    for w in ws:
        xi, ratio = _ratio(np.radians(30.0), w)
        errs.append(abs(_error(ratio, np.ones_like(xi), 1.0 + radiance_change * xi / w)))
    return float(np.polyfit(np.log(ws), np.log(errs), 1)[0])


def test_error_is_second_order_only_for_constant_radiance() -> None:
    assert abs(_order(0.0) - 2.0) < 0.05  # the first-order term ∫ξΦ'L vanishes only for L constant
    assert abs(_order(0.5) - 1.0) < 0.05  # a linear gradient across the filter keeps it: first order in w/d



def test_pixel_average_kernels_are_not_the_point_samples() -> None:
    """docs/bases.md §5: q_t = ∫ box(u) Φ^M(u - t) du, the pixel-average kernel, differs from the point samples
    Φ^M(t) (δ for an interpolating basis) for every basis but the box."""
    from filtercam.optics import bases

    box = bases.basis("box")
    stated = {"hat": [1 / 8, 3 / 4, 1 / 8], "bspline2": [1 / 6, 2 / 3, 1 / 6],
              "bspline3": [v / 384 for v in (1, 76, 230, 76, 1)]}
    for name, q in stated.items():
        phi = bases.basis(name)  # type: ignore[arg-type]
        r = len(q) // 2
        measured = [box.integrate_product(phi, float(t)) for t in range(-r, r + 1)]
        assert np.allclose(measured, q, atol=1e-12)
        samples = np.asarray(phi.eval(np.arange(-r, r + 1, dtype=np.float64)))
        assert not np.allclose(samples, q)
    hat = bases.basis("hat")
    assert np.array_equal(np.asarray(hat.eval(np.array([-1.0, 0.0, 1.0]))), [0.0, 1.0, 0.0])  # interpolating: δ
    assert np.allclose([box.integrate_product(box, float(t)) for t in (-1, 0, 1)], [0, 1, 0])  # box: both δ


# theory.md §5 item 3 and bases.md §3: which projection the exact reconstruction is. In world coordinates (u on
# the filter plane, s on the sensor plane, 1D) head m at x_m = m·h has pixels I_mk = [x_m + k·p, x_m + (k+1)·p);
# W_mk = Φ_m(u)·1_{I_mk}(s) and the measured coefficient is ⟨χ'_mk, G·L⟩ with χ'_mk = Φ'_m(u)·1_{I_mk}(s)/p, so
# G·L̃ = Σ W_mk ⟨χ'_mk, G·L⟩. The residual r = G·L − G·L̃ is measured against every W_jl near the centre.
SPACING, DIST = 1.0, 4.0   # h and d in the same unit
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


def _g_world(u: np.ndarray, s: np.ndarray) -> np.ndarray:
    return 1.0 / (DIST**2 * (1.0 + ((s - u) / DIST) ** 2) ** 2)


def _radiance(u: np.ndarray, s: np.ndarray) -> np.ndarray:
    return np.exp(-u**2 / 8.0) * (1.0 + 0.4 * np.sin(1.3 * s + 0.7 * u))


class _Basis:
    """A position basis on unit knots: Φ_j, its Gram sequence a and its exact dual's coefficients c (Φ' = Σ c_i Φ_i)."""

    def __init__(self, name: str) -> None:
        self.name = name
        if name == "hat":
            self.a = {0: 2.0 / 3.0, 1: 1.0 / 6.0, -1: 1.0 / 6.0}
            z = np.sqrt(3.0) - 2.0  # c_k = √3 (√3 − 2)^|k| (bases.md §3), |c_30| < 1e-16
            self.c = {k: float(np.sqrt(3.0) * z ** abs(k)) for k in range(-30, 31)}
            self.pieces = ((-1.0, 0.0), (0.0, 1.0))
        else:  # box: self-dual
            self.a, self.c, self.pieces = {0: 1.0}, {0: 1.0}, ((-0.5, 0.5),)

    def phi(self, j: int, u: np.ndarray) -> np.ndarray:
        x = (u - j * SPACING) / SPACING
        return np.maximum(0.0, 1.0 - np.abs(x)) if self.name == "hat" else ((x >= -0.5) & (x < 0.5)) * 1.0

    def nodes(self, js: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Quadrature nodes and weights in u over the pieces of Φ_j, j in js (exact for the polynomial pieces)."""
        us, ws = [], []
        for lo, hi in sorted({(j + lo, j + hi) for j in js for lo, hi in self.pieces}):  # each interval once
            a, b = lo * SPACING, hi * SPACING
            us.append(0.5 * (a + b) + 0.5 * (b - a) * _GL_X)
            ws.append(0.5 * (b - a) * _GL_W)
        return np.concatenate(us), np.concatenate(ws)


def _s_nodes(lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * _GL_X, 0.5 * (hi - lo) * _GL_W


def _integral(basis: _Basis, j_weights: dict[int, float], lo: float, hi: float,
              f: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> float:
    """∫∫ (Σ_j w_j Φ_j(u)) · 1_[lo,hi)(s) · f(u, s) du ds."""
    u, wu = basis.nodes(list(j_weights))
    s, ws = _s_nodes(lo, hi)
    uu, ss = np.meshgrid(u, s, indexing="ij")
    phi = sum(w * basis.phi(j, u) for j, w in j_weights.items())
    return float(np.einsum("i,j,i,ij->", wu, ws, phi, f(uu, ss)))


def _pixel(m: int, k: int, p: float) -> tuple[float, float]:
    return m * SPACING + k * p, m * SPACING + (k + 1) * p


def _projection_residuals(basis: _Basis, p: float) -> tuple[float, float]:
    """max over W_jl near the centre of |⟨W_jl, G·L − G·L̃⟩| (the G-weighted least-squares condition) and of
    |⟨Ψ_jl, L − L̃⟩| (the unweighted one, Ψ = W/G), each relative to the largest ⟨W_jl, G·L⟩ / ⟨Ψ_jl, L⟩."""
    def gl(u: np.ndarray, s: np.ndarray) -> np.ndarray:
        return _g_world(u, s) * _radiance(u, s)

    def coef(m: int, k: int) -> float:  # ⟨χ'_mk, G·L⟩
        lo, hi = _pixel(m, k, p)
        return _integral(basis, {m + i: ci for i, ci in basis.c.items()}, lo, hi, gl) / p

    weighted, unweighted, scale_w, scale_u = [], [], 0.0, 0.0
    for j in (-1, 0, 1):
        for pix in range(-3, 3):
            lo, hi = _pixel(j, pix, p)
            target_w = _integral(basis, {j: 1.0}, lo, hi, gl)
            target_u = _integral(basis, {j: 1.0}, lo, hi, lambda u, s: _radiance(u, s) / _g_world(u, s))
            got_w = got_u = 0.0
            for dm, a in basis.a.items():  # ⟨W_jl, W_mk⟩ = a_{j−m} · |I_jl ∩ I_mk|
                m = j - dm
                for k in range(int(np.floor((lo - m * SPACING) / p)) - 1, int(np.ceil((hi - m * SPACING) / p)) + 1):
                    klo, khi = _pixel(m, k, p)
                    olo, ohi = max(lo, klo), min(hi, khi)
                    if ohi <= olo:
                        continue
                    ck = coef(m, k)
                    got_w += a * (ohi - olo) * ck
                    # ⟨Ψ_jl, Ψ_mk⟩ = ∫∫ Φ_j Φ_m 1_{I_jl ∩ I_mk} / G²
                    got_u += ck * _integral(basis, {j: 1.0}, olo, ohi,
                                            lambda u, s, m=m: basis.phi(m, u) / _g_world(u, s) ** 2)
            weighted.append(abs(target_w - got_w))
            unweighted.append(abs(target_u - got_u))
            scale_w, scale_u = max(scale_w, abs(target_w)), max(scale_u, abs(target_u))
    return max(weighted) / scale_w, max(unweighted) / scale_u


def test_least_squares_for_g_times_l_only_when_h_over_p_is_an_integer() -> None:
    hat = _Basis("hat")
    on_grid, plain = _projection_residuals(hat, p=0.25)      # h/p = 4: the heads' pixel grids coincide
    assert on_grid < 1e-10, "G·L̃ should be the least-squares fit of G·L when h/p is an integer"
    assert plain > 1e-4, "L̃ is not the unweighted least-squares fit of L (G varies over a Ψ)"
    off_grid, _ = _projection_residuals(hat, p=0.3)          # h/p = 3.33…: an oblique projection
    assert off_grid > 1e-4, "with h/p not an integer the exact dual gives an oblique projection"


def test_the_box_is_least_squares_for_any_pixel_pitch() -> None:
    # Φ' = Φ: only head m's own pixels enter coefficient m, so no pixel grid has to line up with another.
    off_grid, plain = _projection_residuals(_Basis("box"), p=0.3)
    assert off_grid < 1e-10
    assert plain > 1e-4  # and, as for every basis, not in the unweighted norm
