# SPDX-License-Identifier: MIT
"""The claims of docs/theory.md §6 about the error of the approximate coefficients, measured.

The approximate coefficient divides by G at the filter centre, G0; with a non-negative filter Φ' and radiance
L >= 0 over the filter, its relative error is  e[L] = ∫(G/G0 - 1) Φ' L dξ / ∫Φ' L dξ.
"""
from __future__ import annotations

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
