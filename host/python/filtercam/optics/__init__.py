# SPDX-License-Identifier: MIT
"""filtercam.optics: bases and duals, physical masks, forward model, reconstruction, error analysis, planning.

Conventions (coordinates, units, geometric term): docs/theory.md. Submodules are imported explicitly, e.g.
`from filtercam.optics import error_analysis`; this package module imports nothing so that pure-Python parts work
without the compiled extension.
"""
from __future__ import annotations

import importlib
from typing import Any

# Lazy re-exports: name → submodule. Resolved on first attribute access, so importing the package stays free.
# Each area adds its names here (one line per name).
_EXPORTS: dict[str, str] = {
    "basis": "bases",
    "dual": "bases",
    "biorth_error": "bases",
    "DualInfo": "bases",
    "BASES": "bases",
    "ScanGeometry": "reconstruct",
    "OutputGrid": "reconstruct",
    "LightField": "reconstruct",
    "reconstruct_scan": "reconstruct",
    "design_masks": "masks",
    "bounds_at_angles": "error_analysis",
    "bounds_at_points": "error_analysis",
    "Plan": "planner",
    "evaluate_plan": "planner",
    "irradiance": "forward",
    "ground_truth": "forward",
}
# exported name → attribute in its submodule
_ALIASES: dict[str, str] = {"reconstruct_scan": "reconstruct", "evaluate_plan": "evaluate"}


def __getattr__(name: str) -> Any:
    """Resolve a lazily re-exported name (PEP 562)."""
    if name in _EXPORTS:
        module = importlib.import_module(f"{__name__}.{_EXPORTS[name]}")
        return getattr(module, _ALIASES.get(name, name))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
