# SPDX-License-Identifier: MIT
"""Resolve a (basis, dual kind, support) request into a sampled-ready dual filter Φ′ from the bases library.

The bases themselves live in C (libfiltercam, exposed as `filtercam.optics.bases`); this module only adapts them
for the mask designer and the planner: a callable, its support and knots (in units of h), and its measured
biorthogonality error."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

from filtercam.errors import FiltercamError, InputError, NoSolutionError

OBJECTIVES = {"min-l2": "min_l2", "min_l2": "min_l2", "smooth": "smooth"}


@dataclass(frozen=True)
class DualFilter:
    """A dual filter on unit spacing, ready for masks.design_masks()."""

    basis: str
    kind: str                     # "exact" or "compact"
    label: str                    # human-readable description (printed on the masks)
    phi: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]
    support: tuple[float, float]  # in units of h
    breakpoints: npt.NDArray[np.float64]
    biorth_error: float           # max_j |∫Φ′Φ_j − δ_j0|, measured
    l2_norm: float
    basis_phi: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]  # Φ itself
    basis_support: tuple[float, float]
    basis_breakpoints: npt.NDArray[np.float64]


def resolve_dual(basis: str, dual: str, support: float | None, *, degree: int | None = None,
                 refine: int | None = None, objective: str = "min-l2", tolerance: float = 1e-13) -> DualFilter:
    """The exact (truncated) or compact dual of `basis`; `support` is the compact dual's full width in units of h."""
    if dual not in ("exact", "compact"):
        raise InputError(f"unknown dual kind {dual!r}; choose 'exact' or 'compact'")
    if objective not in OBJECTIVES:
        raise InputError(f"unknown objective {objective!r}; choose min-l2 or smooth")
    if dual == "compact" and support is None:
        raise InputError("a compact dual needs --support (its width in units of h, e.g. 4 for the bell)")
    if support is not None and not (np.isfinite(support) and support > 0):
        raise InputError(f"--support must be a positive width in units of h, got {support!r}")
    if not (np.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        raise InputError(f"--tolerance must be in (0, 1), got {tolerance!r}")
    if dual == "exact" and (support is not None or degree is not None or refine is not None):
        raise InputError("--support/--degree/--refine apply to compact duals only (the exact dual's support "
                         "follows from its truncation tolerance)")
    try:
        from filtercam import _core  # noqa: F401  (the bases library is compiled C)
        from filtercam.optics import bases
    except ImportError as exc:
        raise FiltercamError(f"the bases library is not available in this installation: {exc}") from exc
    name = cast(bases.BasisName, basis)  # validated by the bases library
    if dual == "compact":
        assert support is not None
        r, q = 2 if degree is None else degree, 2 if refine is None else refine
        try:
            f, info = bases.dual(name, "compact", half_width=0.5 * support, degree=r, refine=q,
                                 objective=cast(bases.DualObjective, OBJECTIVES[objective]))
        except NoSolutionError:
            raise InputError(f"no compact dual of {basis} exists on support {support:g} h with degree {r} and "
                             f"{q} knots per unit; widen --support or change --degree/--refine "
                             "(table in docs/bases.md §4)") from None
        label = f"compact S={0.5 * support:g} r={r} q={q} {OBJECTIVES[objective]}"
    else:
        f, info = bases.dual(name, "exact", tolerance=tolerance)
        label = f"exact K={info.truncation} tol={tolerance:g}"
    lo, hi = f.support()
    phi = bases.basis(name)
    b_lo, b_hi = phi.support()
    return DualFilter(basis=basis, kind=dual, label=label, phi=lambda x: np.asarray(f.eval(x), dtype=np.float64),
                      support=(float(lo), float(hi)), breakpoints=np.asarray(f.breakpoints(), dtype=np.float64),
                      biorth_error=float(bases.biorth_error(phi, f)), l2_norm=float(info.l2_norm),
                      basis_phi=lambda x: np.asarray(phi.eval(x), dtype=np.float64),
                      basis_support=(float(b_lo), float(b_hi)),
                      basis_breakpoints=np.asarray(phi.breakpoints(), dtype=np.float64))
