# SPDX-License-Identifier: MIT
"""Reconstruction bases Φ and their dual (measurement) filters Φ′ on unit spacing (docs/bases.md).

A filter is a :class:`Filter1D` (the C ``fc_filter1d``): a piecewise polynomial on uniform knots that evaluates
anywhere (``f.eval(x)``), reports its knots (``f.breakpoints()``) and integrates products exactly
(``f.integrate_product(g, shift)``). On a grid of spacing h the project convention is Φ_m(x) = Φ(x/h − m),
Φ′_m(x) = Φ′(x/h − m)/h.

Example::

    from filtercam.optics import bases
    phi = bases.basis("bell")
    dual, info = bases.dual("bell", kind="compact", half_width=2.0, degree=2, refine=2)
    assert bases.biorth_error(phi, dual) < 1e-9
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from filtercam import _core  # the compiled bases library: importing this module needs the extension
from filtercam._core import Filter1D
from filtercam.errors import InputError

BasisName = Literal["box", "hat", "bell", "bspline2", "bspline3"]
DualKind = Literal["exact", "compact"]
DualObjective = Literal["min_l2", "smooth"]

BASES: tuple[BasisName, ...] = ("box", "hat", "bell", "bspline2", "bspline3")


def _check_basis(name: str) -> None:
    if name not in BASES:
        raise InputError(f"unknown basis {name!r}; choose one of {', '.join(BASES)}")


@dataclass(frozen=True)
class DualInfo:
    """What the dual construction found (fc_dual_info).

    biorth_bound: exact duals — the proven bound on max_j |∫Φ′Φ_j − δ_j| from the truncation;
        compact duals — the residual of the biorthogonality constraints as solved.
    decay, gamma, truncation: exact duals — |c_k| ≤ gamma·decay^|k|, coefficients kept for |k| ≤ truncation.
    coef, coef_origin: the expansion coefficients (exact: of Φ(x − k), k = −K..K; compact: of the generator
        B-splines β(refine·(x − coef_origin) − i)).
    l2_norm: (∫Φ′²)^½, the filter's noise gain relative to the box; l1_norm: ∫|Φ′|.
    """

    biorth_bound: float
    decay: float
    gamma: float
    truncation: int
    coef_origin: float
    coef: npt.NDArray[np.float64]
    l2_norm: float
    l1_norm: float


def basis(name: BasisName) -> Filter1D:
    """The basis Φ named `name` on unit spacing."""
    _check_basis(name)
    return _core.basis_filter(name)


def bspline(degree: int) -> Filter1D:
    """The centred B-spline of `degree` (0..5) on unit knots."""
    return _core.bspline_filter(int(degree))


def is_interpolating(name: BasisName) -> bool:
    """Whether Φ(j) = δ_j0 at the integers (box, hat, bell) — then output values at the nodes are coefficients."""
    _check_basis(name)
    return bool(_core.basis_is_interpolating(name))


def gram(name: BasisName) -> npt.NDArray[np.float64]:
    """The Gram sequence a_k = ∫Φ(x)Φ(x − k) dx for k = 0, 1, … (the non-zero terms)."""
    _check_basis(name)
    return np.asarray(_core.basis_gram(name))


def dual(
    name: BasisName,
    kind: DualKind = "exact",
    *,
    tolerance: float = 1e-13,
    half_width: float = 0.0,
    degree: int = 2,
    refine: int = 2,
    objective: DualObjective = "min_l2",
) -> tuple[Filter1D, DualInfo]:
    """A dual Φ′ of basis `name` satisfying ∫Φ′(x)Φ(x − j) dx = δ_j0 (paper Eq. 3).

    kind="exact": the dual in the span of the basis shifts, truncated so that the proven biorthogonality error
    bound is ≤ `tolerance`. kind="compact": a spline of `degree` on knots −half_width + j/refine supported in
    [−half_width, half_width], minimising ∫Φ′² ("min_l2") or its roughness ("smooth") among all duals there;
    raises :class:`filtercam.errors.NoSolutionError` if no dual exists in that space.
    """
    _check_basis(name)
    if kind not in ("exact", "compact"):
        raise InputError(f"unknown dual kind {kind!r}; choose 'exact' or 'compact'")
    f, info = _core.dual_design(name, kind, float(tolerance), float(half_width), int(degree), int(refine), objective)
    return f, DualInfo(**info)


def biorth_error(basis_filter: Filter1D, dual_filter: Filter1D) -> float:
    """max over all integer shifts j of |∫dual(x)·basis(x − j) dx − δ_j0| (exact quadrature)."""
    return float(_core.biorth_error(basis_filter, dual_filter))


def gauss_legendre(n: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The n-point Gauss–Legendre rule on [−1, 1] (1 ≤ n ≤ 64): (nodes, weights)."""
    x, w = _core.gauss_legendre(int(n))
    return np.asarray(x), np.asarray(w)
