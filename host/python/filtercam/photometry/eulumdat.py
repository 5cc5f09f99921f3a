# SPDX-License-Identifier: MIT
"""EULUMDAT (.ldt) writer: one value per line, intensities in cd/klm of the luminaire's own flux (absolute
photometry: lamp flux = luminaire flux, light output ratio 100 %), dimensions in mm, direct ratios computed.

Symmetry indicator Isym: 0 none (C0…C360−Dc stored), 1 about the vertical axis (one plane), 2 about the C0–C180
plane (C0…C180), 3 about the C90–C270 plane (C270…C90 through C0), 4 about both (C0…C90).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from filtercam.atomic import atomic_write_text
from filtercam.errors import InputError
from filtercam.photometry.farfield import FarField, Symmetry, symmetrise
from filtercam.photometry.formats import LINE_END, Provenance, candela, number

ISYM: dict[Symmetry, int] = {"none": 0, "rotational": 1, "c0-c180": 2, "c90-c270": 3, "quadrant": 4}
ROOM_INDICES = (0.6, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0)


def direct_ratios(ff: FarField) -> npt.NDArray[np.float64]:
    """Direct ratio for each standard room index k: the share of the downward flux that falls directly on the
    working plane of a square room (side 2kh, h the height above the plane) with the luminaires spread evenly
    over its ceiling (docs/photometry.md §6)."""
    cd = candela(ff)
    g = np.radians(ff.gamma_deg)
    c = np.radians(ff.c_deg)
    down = g <= 0.5 * np.pi + 1e-12
    t = np.tan(np.where(down, np.minimum(g, 0.5 * np.pi - 1e-9), 0.0))
    out = []
    full = ff.solid_integral(np.where(down[None, :], cd, 0.0))
    if not full > 0:
        raise InputError("the far field carries no downward light: direct ratios are undefined")
    for k in ROOM_INDICES:
        ax = np.clip(1.0 - np.abs(t[None, :] * np.cos(c)[:, None]) / (2 * k), 0.0, None)
        ay = np.clip(1.0 - np.abs(t[None, :] * np.sin(c)[:, None]) / (2 * k), 0.0, None)
        out.append(ff.solid_integral(np.where(down[None, :], cd * ax * ay, 0.0)) / full)
    return np.array(out)


def _stored_planes(ff: FarField, symmetry: Symmetry) -> npt.NDArray[np.float64]:
    """The C-planes the file stores for the symmetry, in file order, symmetrised."""
    keep, table, _ = symmetrise(ff, symmetry)
    if symmetry != "c90-c270":
        return table
    by_c = {round(float(c) % 360.0, 6): row for c, row in zip(keep, table)}
    step = float(ff.c_deg[1] - ff.c_deg[0])
    order = [(270.0 + k * step) % 360.0 for k in range(len(keep))]  # C270 → C360 → C90
    return np.array([by_c[round(((180.0 - c) if round(c, 6) not in by_c else c) % 360.0, 6)] for c in order])


def eulumdat_text(ff: FarField, symmetry: Symmetry = "none", provenance: Provenance = Provenance()) -> str:
    """The file's text (CR LF line ends)."""
    if len(ff.c_deg) < 2:
        raise InputError("EULUMDAT needs at least two C-planes over 360°")
    lamp_klm = ff.flux / 1000.0
    if not lamp_klm > 0:
        raise InputError("the luminous flux is not positive: EULUMDAT's cd/klm are undefined")
    planes = _stored_planes(ff, symmetry) / lamp_klm
    dc = float(ff.c_deg[1] - ff.c_deg[0])
    dg = float(ff.gamma_deg[1] - ff.gamma_deg[0])
    size = ff.luminous_size_mm
    dff = 100.0  # S sees only downward light (γ ≤ 90°)
    lines = [
        f"filtercam - {provenance.laboratory}"[:78],
        "1" if symmetry == "rotational" else "3",  # Ityp: point source, with or without rotational symmetry
        str(ISYM[symmetry]),
        str(len(ff.c_deg)), number(dc),
        str(len(ff.gamma_deg)), number(dg),
        provenance.test_id[:78], provenance.luminaire[:78], provenance.catalogue[:78], "measured.ldt",
        f"{provenance.issue_date()} filtercam"[:78],
        number(size), "0", "0",           # luminaire: diameter, width 0 = circular, height
        number(size), "0",                # luminous area: diameter, circular
        "0", "0", "0", "0",               # luminous area heights in C0, C90, C180, C270
        number(dff), "100", "1", "0",     # downward flux fraction, LORL, conversion factor, tilt
        "1",                              # one standard set of lamps:
        "1", "filtercam light-field measurement", number(ff.flux), "unknown", "unknown", "0",
        *[number(v) for v in direct_ratios(ff)],
        *[number(c) for c in ff.c_deg],
        *[number(g) for g in ff.gamma_deg],
        *[number(v) for v in planes.ravel()],
    ]
    return LINE_END.join(lines) + LINE_END


def write_eulumdat(path: str | Path, ff: FarField, symmetry: Symmetry = "none",
                   provenance: Provenance = Provenance()) -> Path:
    """Write the far field as a EULUMDAT file (atomically)."""
    return atomic_write_text(path, eulumdat_text(ff, symmetry, provenance))
