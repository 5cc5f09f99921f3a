# SPDX-License-Identifier: MIT
"""The light field of a data set (docs/dataset.md §light field): passes combined per position with their signs,
weights and variances, reconstructed exactly (Eq. 7) or approximately (Eq. 11–12) with propagated variance, and
written as one OpenEXR image with the geometry as attributes; previews as PNG."""
from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from PIL import Image

from filtercam import exr
from filtercam.atomic import atomic_write_bytes
from filtercam.errors import InputError
from filtercam.optics.reconstruct import LightField, Mode, ScanGeometry, reconstruct
from filtercam.scan import dataset

LIGHTFIELD_LAYOUT = ("mosaic: pixel (row = Q*nj + j, column = P*ni + i) holds L(x_P, y_Q, a_i, b_j); "
                     "x_P = filtercam:positions_x_mm[P], a_i = filtercam:directions_a[i] (slope s/d), W/(m^2 sr)")


def geometry_of(manifest: dict[str, Any]) -> ScanGeometry:
    g = manifest["geometry"]
    return ScanGeometry(h=g["h_mm"], d=g["d_mm"], pitch_x=g["pitch_x_mm"], pitch_y=g["pitch_y_mm"],
                        x0=g["x0_mm"], y0=g["y0_mm"])


def combined_images(folder: Path, manifest: dict[str, Any]
                    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """E_mn and its variance for every position [m, n, t, s], one file read at a time:
    E = (1/h²)·Σ_p σ_p w_p E_p, var = (1/h⁴)·Σ_p w_p² var_p (the passes are independent exposures)."""
    rep = dataset.check(folder, verify_pixels=False)
    if rep.problems:
        raise InputError(f"{folder}: the data set has problems (run `filtercam dataset check {folder}`): "
                         + "; ".join(rep.problems[:3]))
    if rep.missing:
        raise InputError(f"{folder}: {len(rep.missing)} position-pass(es) not measured yet (first: "
                         f"{rep.missing[0]}); finish the scan with `filtercam scan --resume {folder}`")
    g, s = manifest["geometry"], manifest["sensor"]
    h = g["h_mm"]
    shape = (g["nx"], g["ny"], s["height_px"], s["width_px"])
    images = np.zeros(shape, np.float64)
    variance = np.zeros(shape, np.float64)
    passes = {p["name"]: p for p in manifest["passes"]}
    for pos in manifest["positions"]:
        p = passes[pos["pass"]]
        e, v = exr.read(folder / pos["file"], dataset.CHANNELS)
        images[pos["m"], pos["n"]] += p["sign"] * p["weight"] / h**2 * e
        variance[pos["m"], pos["n"]] += (p["weight"] / h**2) ** 2 * v
    return images.astype(np.float32), variance.astype(np.float32)


def reconstruct_dataset(folder: Path, mode: Mode = "exact") -> LightField:
    manifest = dataset.read_manifest(folder)
    images, variance = combined_images(folder, manifest)
    head = manifest["calibration"].get("head")
    if head is None:
        return reconstruct(images, geometry_of(manifest), basis=manifest["filter"]["basis"], mode=mode,
                           variance=variance if mode == "exact" else None)
    from filtercam.optics.calibration_io import reconstruct_calibrated

    return reconstruct_calibrated(images, variance, geometry_of(manifest), head, manifest["filter"]["basis"], mode)


def write_lightfield(path: Path, lf: LightField, manifest: dict[str, Any]) -> None:
    """One OpenEXR image: channels L (and var for the exact mode) as the mosaic LIGHTFIELD_LAYOUT."""
    nP, nQ, nj, ni = lf.values.shape

    def mosaic(a: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        return np.ascontiguousarray(a.transpose(1, 2, 0, 3).reshape(nQ * nj, nP * ni))

    channels: list[tuple[str, exr.ChannelType, Any]] = [("L", "float", mosaic(lf.values))]
    if lf.variance is not None:
        channels.append(("var", "float", mosaic(lf.variance)))
    exr.write(path, channels, [
        ("filtercam:layout", "string", LIGHTFIELD_LAYOUT),
        ("filtercam:positions", "v2i", (nP, nQ)),
        ("filtercam:directions", "v2i", (ni, nj)),
        ("filtercam:positions_x_mm", "doublevector", [float(v) for v in lf.positions_x]),
        ("filtercam:positions_y_mm", "doublevector", [float(v) for v in lf.positions_y]),
        ("filtercam:directions_a", "doublevector", [float(v) for v in lf.directions_a]),
        ("filtercam:directions_b", "doublevector", [float(v) for v in lf.directions_b]),
        ("filtercam:d_mm", "double", float(lf.d)),
        ("filtercam:mode", "string", lf.mode),
        ("filtercam:basis", "string", lf.basis),
        ("filtercam:sensor_basis", "string", lf.sensor_basis),
        ("filtercam:plan_sha256", "string", manifest["plan_sha256"]),
        ("filtercam:convention", "string", "docs/theory.md"),
    ])


def _png(gray: npt.NDArray[np.float64]) -> bytes:
    finite = np.where(np.isfinite(gray), gray, 0.0)
    top = float(np.percentile(np.abs(finite), 99.5)) or 1.0
    img = Image.fromarray((np.clip(finite / top, 0.0, 1.0) * 255).astype(np.uint8), mode="L")
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


def write_mosaic_png(path: Path, images: npt.NDArray[np.float32]) -> None:
    """The combined irradiance images E_mn side by side (column m, row n), one gap pixel between tiles."""
    nx, ny, hgt, wid = images.shape
    canvas = np.zeros((ny * (hgt + 1) - 1, nx * (wid + 1) - 1))
    for m in range(nx):
        for n in range(ny):
            canvas[n * (hgt + 1):n * (hgt + 1) + hgt, m * (wid + 1):m * (wid + 1) + wid] = images[m, n]
    atomic_write_bytes(path, _png(canvas))


def render_view(lf: LightField, vx: float, vy: float, dv: float) -> npt.NDArray[np.float64]:
    """What a pinhole at (vx, vy) a distance dv behind S (on the sensor side) sees through S: for each position
    (x_P, y_Q) the ray that reaches the pinhole has slopes a = (vx − x_P)/dv, b = (vy − y_Q)/dv; the light field
    is sampled at the nearest direction (NaN where the ray lies outside the measured directions)."""
    if not dv > 0:
        raise InputError(f"the viewpoint distance must be positive, got {dv}")
    out = np.full((lf.values.shape[1], lf.values.shape[0]), np.nan)
    da = lf.directions_a[1] - lf.directions_a[0] if len(lf.directions_a) > 1 else 1.0
    db = lf.directions_b[1] - lf.directions_b[0] if len(lf.directions_b) > 1 else 1.0
    for P, x in enumerate(lf.positions_x):
        i = int(round(((vx - x) / dv - lf.directions_a[0]) / da))
        for Q, y in enumerate(lf.positions_y):
            j = int(round(((vy - y) / dv - lf.directions_b[0]) / db))
            if 0 <= i < len(lf.directions_a) and 0 <= j < len(lf.directions_b):
                out[Q, P] = lf.values[P, Q, j, i]
    return out


def write_view_png(path: Path, view: npt.NDArray[np.float64]) -> None:
    atomic_write_bytes(path, _png(view))
