# SPDX-License-Identifier: MIT
"""The plots a lighting engineer expects, through matplotlib (PNG or SVG by the file's suffix): polar candela
curves of C-plane pairs, the isolux diagram of a plane, and false-colour images (illuminance, luminance) with a
colour scale and a length or angle scale bar."""
from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from filtercam.atomic import atomic_write_bytes
from filtercam.errors import InputError
from filtercam.photometry.farfield import FarField
from filtercam.photometry.nearfield import NearFieldImage

FORMATS = {".png": "png", ".svg": "svg"}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: str | Path) -> Path:
    """Render `fig` to PNG or SVG (by suffix) and write it atomically."""
    p = Path(path)
    fmt = FORMATS.get(p.suffix.lower())
    if fmt is None:
        raise InputError(f"{p}: plots are written as .png or .svg")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=150, bbox_inches="tight")
    _pyplot().close(fig)
    return atomic_write_bytes(p, buf.getvalue())


def polar_candela(ff: FarField, path: str | Path, planes: tuple[float, ...] = (0.0, 90.0)) -> Path:
    """Polar candela curves: for each C in `planes`, I(C, γ) on the right and I(C + 180°, γ) on the left, nadir
    down; dashed beyond the measured directions (written as 0 in the files)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("S")
    g = ff.gamma_deg
    for c in planes:
        for side, cc in ((1.0, c), (-1.0, (c + 180.0) % 360.0)):
            k = int(np.argmin(np.abs((ff.c_deg - cc + 180.0) % 360.0 - 180.0)))
            label = f"C{c:g}-C{(c + 180) % 360:g}" if side > 0 else None
            line = ax.plot(side * np.radians(g), ff.filled()[k], label=label)[0]
            line.set_color(f"C{planes.index(c)}")
    ax.axvspan(np.radians(ff.gamma_covered_deg), np.radians(180.0), color="0.9", zorder=0)
    ax.axvspan(-np.radians(180.0), -np.radians(ff.gamma_covered_deg), color="0.9", zorder=0)
    ax.set_thetamin(-90)
    ax.set_thetamax(90)
    ax.set_title(f"luminous intensity ({ff.unit}); grey: not measured (γ > {ff.gamma_covered_deg:.1f}°)")
    ax.legend(loc="lower right")
    return save(fig, path)


def _scale_bar(ax: Any, extent: tuple[float, float, float, float], unit: str) -> None:
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    span = extent[1] - extent[0]
    length = float(10 ** np.floor(np.log10(span / 4)))
    for m in (5, 2):
        if m * length <= span / 4:
            length *= m
            break
    ax.add_artist(AnchoredSizeBar(ax.transData, length, f"{length:g} {unit}", "lower left", pad=0.5, color="white",
                                  frameon=False, size_vertical=span / 200))


def false_colour(img: NearFieldImage, path: str | Path, title: str = "") -> Path:
    """The image in false colour with its colour scale (unit) and a scale bar (mm on a plane, degrees for a
    camera)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 5))
    origin = "lower" if img.extent_unit == "mm" else "upper"
    shown = ax.imshow(img.values, extent=img.extent, origin=origin, cmap="inferno", interpolation="nearest")
    fig.colorbar(shown, ax=ax, label=f"{img.quantity} ({img.unit})")
    ax.set_xlabel(f"u ({img.extent_unit})")
    ax.set_ylabel(f"v ({img.extent_unit})")
    _scale_bar(ax, img.extent, img.extent_unit)
    if img.sigma is not None:
        peak = float(np.max(img.values)) if img.values.size else 0.0
        k = int(np.argmax(img.values))
        rel = float(img.sigma.ravel()[k] / peak) if peak > 0 else float("nan")
        title = f"{title}  (σ at the peak {rel:.1e} of it)".strip()
    ax.set_title(title)
    return save(fig, path)


def isolux(img: NearFieldImage, path: str | Path, levels: int = 8) -> Path:
    """Isolux diagram: labelled contour lines of the illuminance on the plane (mm)."""
    if img.quantity != "illuminance":
        raise InputError("an isolux diagram shows an illuminance map")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 5))
    ny, nx = img.values.shape
    x = np.linspace(img.extent[0], img.extent[1], nx + 1)
    y = np.linspace(img.extent[2], img.extent[3], ny + 1)
    xc, yc = 0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1])
    top = float(np.max(img.values))
    if not top > 0:
        raise InputError("the illuminance map is zero everywhere: no isolux lines to draw")
    cs = ax.contour(xc, yc, img.values, levels=np.linspace(top / levels, top, levels, endpoint=False))
    ax.clabel(cs, fmt=lambda v: f"{v:.3g}")
    ax.set_aspect("equal")
    ax.set_xlabel("u (mm)")
    ax.set_ylabel("v (mm)")
    ax.set_title(f"isolux lines ({img.unit})")
    return save(fig, path)

