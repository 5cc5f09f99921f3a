# SPDX-License-Identifier: MIT
"""IES LM-63-2019 (.ies) writer: type C photometry, absolute (lumens per lamp −1), metres, TILT=NONE.

Layout: the version line, keyword lines (the four required by LM-63-2019 first), TILT=NONE, then
``lamps lumens/lamp multiplier nV nH type units width length height``, ``ballast-factor file-generation-type
input-watts``, the vertical angles (γ), the horizontal angles (C, by symmetry: 0 | 0–90 | 0–180 | 0–360; the
C90–C270 symmetry is written in full over 0–360, since not every reader takes a 90–270 range)
and nH rows of nV candela values.
"""
from __future__ import annotations

from pathlib import Path

from filtercam.atomic import atomic_write_text
from filtercam.photometry.farfield import FarField, Symmetry, symmetrise
from filtercam.photometry.formats import LINE_END, Provenance, candela, coverage_note, number, rows

PHOTOMETRIC_TYPE_C = 1
UNITS_METRES = 2
FILE_GENERATION_UNDEFINED = "1.00001"  # LM-63-2019: provenance flags not claimed (no accredited lab, not simulated)


def lm63_text(ff: FarField, symmetry: Symmetry = "none", provenance: Provenance = Provenance()) -> str:
    """The file's text (CR LF line ends)."""
    candela(ff)  # checks the unit
    kept, planes, _ = symmetrise(ff, symmetry)
    c_keep, table = [float(c) for c in kept], list(planes)
    if symmetry == "c90-c270":  # a 90–270° range is not read by every reader: write the symmetric data in full
        by_c = {round(c % 360.0, 6): row for c, row in zip(c_keep, table)}
        c_keep = [float(c) for c in ff.c_deg]
        table = [by_c[round(c, 6)] if round(c, 6) in by_c else by_c[round((180.0 - c) % 360.0, 6)] for c in c_keep]
    if symmetry in ("none", "c90-c270"):  # LM-63 closes the full circle: C = 360° repeats C = 0°
        c_keep.append(360.0)
        table.append(table[0])
    d_m = ff.luminous_size_mm / 1000.0  # a circular luminous opening: negative width and length = diameter
    lines = [
        "IES:LM-63-2019",
        f"[TEST] {provenance.test_id}",
        f"[TESTLAB] {provenance.laboratory}",
        f"[ISSUEDATE] {provenance.issue_date()}",
        f"[MANUFAC] {provenance.manufacturer}",
        f"[LUMINAIRE] {provenance.luminaire}",
        *([f"[LUMCAT] {provenance.catalogue}"] if provenance.catalogue else []),
        f"[FILEGENINFO] {coverage_note(ff)}",
        f"[_FILTERCAM_FLUX] {ff.flux:.6g} lm through the sampling plane"
        + (f" +- {ff.flux_sigma:.2g}" if ff.flux_sigma is not None else ""),
        "TILT=NONE",
        f"1 -1 1 {len(ff.gamma_deg)} {len(c_keep)} {PHOTOMETRIC_TYPE_C} {UNITS_METRES} "
        f"{number(-d_m)} {number(-d_m)} 0",
        f"1 {FILE_GENERATION_UNDEFINED} 0",
        *rows(ff.gamma_deg),
        *rows(c_keep),
    ]
    for row in table:
        lines += rows(row)
    return LINE_END.join(lines) + LINE_END


def write_lm63(path: str | Path, ff: FarField, symmetry: Symmetry = "none",
               provenance: Provenance = Provenance()) -> Path:
    """Write the far field as an IES LM-63-2019 file (atomically)."""
    return atomic_write_text(path, lm63_text(ff, symmetry, provenance))
