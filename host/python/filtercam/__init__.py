# SPDX-License-Identifier: MIT
"""filtercam: measure the light field of a real light source with correct optical filtering."""

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """Lazy re-export: `filtercam.Gantry` loads the compiled extension only when first used."""
    if name == "Gantry":
        from filtercam.gantry import Gantry

        return Gantry
    if name == "Camera":
        from filtercam.camera import Camera

        return Camera
    raise AttributeError(f"module 'filtercam' has no attribute {name!r}")
