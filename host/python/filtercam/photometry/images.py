# SPDX-License-Identifier: MIT
"""Near-field images as OpenEXR (filtercam.exr, libfiltercam's OpenEXR module host/include/filtercam/exr.h): two
FLOAT channels, the quantity and its standard deviation, row 0 at the top of the picture, with the unit, the extent
and the frame as header attributes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from filtercam import exr
from filtercam.errors import InputError
from filtercam.photometry.nearfield import NearFieldImage


def write_exr(path: str | Path, img: NearFieldImage) -> Path:
    """Write `img` (and its σ, if known) to `path` atomically; returns the path."""
    p = Path(path)
    if p.suffix.lower() != ".exr":
        raise InputError(f"{p}: OpenEXR images are written as .exr")
    # a plane's rows run along +v from the bottom; a camera's from the top (what EXR viewers show first)
    flip = img.extent_unit == "mm"
    planes = [(img.quantity, img.values)] + ([("sigma", img.sigma)] if img.sigma is not None else [])
    exr.write(p, [(name, "float", np.ascontiguousarray(a[::-1] if flip else a, dtype=np.float32))
                  for name, a in planes], [
        ("filtercam:quantity", "string", img.quantity),
        ("filtercam:unit", "string", img.unit),
        ("filtercam:extent", "doublevector", [float(v) for v in img.extent]),
        ("filtercam:extent_unit", "string", img.extent_unit),
        ("filtercam:convention", "string", "docs/photometry.md; sigma = standard deviation from the light field's "
                                           "variance; row 0 = top (+v for a plane); extent = left right bottom top"),
    ])
    return p
