# SPDX-License-Identifier: MIT
"""What IES LM-63 and EULUMDAT files share: provenance text, the intensities in candela, number formatting."""
from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.photometry.farfield import FarField

LINE_END = "\r\n"  # both formats are DOS text files


@dataclass(frozen=True)
class Provenance:
    """Identification written into the file headers."""

    test_id: str = "filtercam light-field measurement"
    laboratory: str = "filtercam"
    manufacturer: str = "unknown"
    luminaire: str = "measured light source"
    catalogue: str = ""
    issued: str = ""

    def issue_date(self) -> str:
        """The issue date (today, ISO 8601, unless given)."""
        return self.issued or _dt.date.today().isoformat()


def candela(ff: FarField) -> npt.NDArray[np.float64]:
    """The grid in candela (unmeasured directions 0); an InputError unless the far field is photometric."""
    if ff.unit != "cd":
        raise InputError("IES and EULUMDAT files hold candela, but this far field is in "
                         f"{ff.unit}: give the luminous efficacy of the source (--luminous-efficacy LM_PER_W) "
                         "or use a photometrically calibrated light field")
    return ff.filled()


def coverage_note(ff: FarField) -> str:
    """One line saying which directions were measured and what the file holds elsewhere."""
    return (f"near-field light-field measurement; intensities measured for gamma <= {ff.gamma_covered_deg:.2f} deg "
            "(beyond: outside the sensor's field of view, written as 0); luminous centre "
            f"({ff.centre_mm[0]:.2f}, {ff.centre_mm[1]:.2f}, {ff.centre_mm[2]:.2f}) mm; photometric distance "
            f"{ff.photometric_distance_mm:.0f} mm")


def number(v: float) -> str:
    """A value with 6 significant digits, no exponent for ordinary magnitudes (both formats are read by
    strtod-like parsers, which accept either)."""
    return f"{v:.6g}"


def rows(values: npt.ArrayLike, per_line: int = 10) -> list[str]:
    """Values as lines of at most `per_line` numbers (LM-63 limits lines to 256 characters)."""
    flat = [number(float(v)) for v in np.asarray(values, dtype=np.float64).ravel()]
    return [" ".join(flat[k:k + per_line]) for k in range(0, len(flat), per_line)]
