# SPDX-License-Identifier: MIT
"""filtercam.optics.bases: closed forms, biorthogonality of every basis/dual pair, errors for bad input."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam.errors import InputError, NoSolutionError  # noqa: E402
from filtercam.optics import bases  # noqa: E402
from filtercam.optics.reconstruct import phi_numpy  # noqa: E402


@pytest.mark.parametrize("name", bases.BASES)
def test_basis_matches_closed_form_and_partition_of_unity(name: str) -> None:
    phi = bases.basis(name)
    x = np.linspace(-3.0, 3.0, 1201)
    np.testing.assert_allclose(phi.eval(x), phi_numpy(name, x), atol=1e-14)
    total = sum(phi.eval(x - k) for k in range(-5, 6))
    np.testing.assert_allclose(total, 1.0, atol=1e-14)
    assert phi.integral() == pytest.approx(1.0, abs=1e-15)
    # strided, multi-dimensional input keeps its shape
    grid = np.linspace(-1, 1, 24).reshape(4, 6)[:, ::2]
    assert phi.eval(grid).shape == (4, 3)
    np.testing.assert_allclose(phi.eval(grid), phi_numpy(name, grid), atol=1e-14)


@pytest.mark.parametrize("name", bases.BASES)
def test_exact_and_compact_duals_are_biorthogonal(name: str) -> None:
    phi = bases.basis(name)
    dual, info = bases.dual(name, "exact", tolerance=1e-13)
    assert bases.biorth_error(phi, dual) < 1e-9
    assert info.biorth_bound <= 1e-13
    # the bound is honest at a loose tolerance
    dual_loose, info_loose = bases.dual(name, "exact", tolerance=1e-5)
    assert bases.biorth_error(phi, dual_loose) <= info_loose.biorth_bound * (1 + 1e-9) + 1e-15
    for objective in ("min_l2", "smooth"):
        cdual, cinfo = bases.dual(name, "compact", half_width=3.0, degree=2, refine=2, objective=objective)
        assert bases.biorth_error(phi, cdual) < 1e-9
        lo, hi = cdual.support()
        assert (lo, hi) == (-3.0, 3.0)
        # Eq. 3 checked independently of the C quadrature: midpoint rule on cells whose edges include all knots
        dx = 1e-5
        x = -3.0 + (np.arange(600000) + 0.5) * dx
        for j in (-1, 0, 1):
            val = np.sum(cdual.eval(x) * phi_numpy(name, x - j)) * dx
            assert val == pytest.approx(1.0 if j == 0 else 0.0, abs=1e-6)


def test_hat_dual_closed_form_and_gram() -> None:
    _dual, info = bases.dual("hat")
    k = np.arange(info.coef.size) - info.truncation
    np.testing.assert_allclose(info.coef, np.sqrt(3) * (np.sqrt(3) - 2) ** np.abs(k), atol=1e-14)
    np.testing.assert_allclose(bases.gram("hat"), [2 / 3, 1 / 6], atol=1e-15)
    assert bases.is_interpolating("bell") and not bases.is_interpolating("bspline3")


def test_bad_input_raises_meaningful_errors() -> None:
    with pytest.raises(InputError):
        bases.basis("gauss")  # type: ignore[arg-type]
    with pytest.raises(NoSolutionError):
        bases.dual("hat", "compact", half_width=1.0, degree=1, refine=1)
    with pytest.raises(InputError):
        bases.dual("hat", "compact", half_width=1.3, degree=2, refine=2)
    with pytest.raises(InputError):
        bases.dual("hat", "exact", tolerance=0.0)
    with pytest.raises(InputError):
        bases.gauss_legendre(0)
    x, w = bases.gauss_legendre(5)
    assert np.sum(w * x**8) == pytest.approx(2 / 9, abs=1e-14)
