# SPDX-License-Identifier: MIT
"""Near-field images as OpenEXR (libfiltercam's OpenEXR module, host/include/filtercam/exr.h): two FLOAT channels,
the quantity and its standard deviation, row 0 at the top of the picture, with the unit, the extent and the
frame written as header attributes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from filtercam.errors import InputError
from filtercam.photometry.nearfield import NearFieldImage


def write_exr(path: str | Path, img: NearFieldImage) -> Path:
    """Write `img` (and its σ, if known) to `path` atomically; returns the path."""
    from filtercam import _core

    p = Path(path)
    if p.suffix.lower() != ".exr":
        raise InputError(f"{p}: OpenEXR images are written as .exr")
    # a plane's rows run along +v from the bottom; a camera's from the top (what EXR viewers show first)
    flip = img.extent_unit == "mm"
    planes = [img.values] + ([img.sigma] if img.sigma is not None else [])
    names = [img.quantity] + (["sigma"] if img.sigma is not None else [])
    data = [np.ascontiguousarray((a[::-1] if flip else a), dtype=np.float32) for a in planes]
    strings = {"filtercamQuantity": img.quantity, "filtercamUnit": img.unit, "filtercamExtentUnit": img.extent_unit,
               "filtercamConvention": "docs/photometry.md; sigma = standard deviation from the light field's "
                                      "variance; row 0 = top (+v for a plane)"}
    _core.exr_write_float_image(str(p), names, data, strings, {"filtercamExtent": list(map(float, img.extent))})
    return p
