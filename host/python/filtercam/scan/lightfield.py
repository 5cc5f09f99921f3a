# SPDX-License-Identifier: MIT
"""The light field of a data set (docs/dataset.md §light field): passes combined per position with their signs,
weights and variances, reconstructed exactly (Eq. 7) or approximately (Eq. 11–12) with propagated variance, and
written as one OpenEXR image with the geometry as attributes; previews as PNG."""
from __future__ import annotations

import io
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from PIL import Image

from filtercam import exr
from filtercam.atomic import atomic_write_bytes
from filtercam.errors import InputError
from filtercam.optics.reconstruct import LightField, Mode, ScanGeometry, stream
from filtercam.optics.reconstruct import _directions as directions
from filtercam.scan import dataset

LIGHTFIELD_LAYOUT = ("mosaic: pixel (row = Q*nj + j, column = P*ni + i) holds L(x_P, y_Q, a_i, b_j); "
                     "x_P = filtercam:positions_x_mm[P], a_i = filtercam:directions_a[i] (slope s/d), W/(m^2 sr)")


def geometry_of(manifest: dict[str, Any]) -> ScanGeometry:
    g = manifest["geometry"]
    return ScanGeometry(h=g["h_mm"], d=g["d_mm"], pitch_x=g["pitch_x_mm"], pitch_y=g["pitch_y_mm"],
                        x0=g["x0_mm"], y0=g["y0_mm"])


def check_complete(folder: Path) -> None:
    """InputError unless every position-pass of the data set is measured and intact (journal, SHA-256, headers)."""
    rep = dataset.check(folder, verify_pixels=False)
    if rep.problems:
        raise InputError(f"{folder}: the data set has problems (run `filtercam dataset check {folder}`): "
                         + "; ".join(rep.problems[:3]))
    if rep.missing:
        raise InputError(f"{folder}: {len(rep.missing)} position-pass(es) not measured yet (first: "
                         f"{rep.missing[0]}); finish the scan with `filtercam scan --resume {folder}`")


HeadRowPair = tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]


def head_rows(folder: Path, manifest: dict[str, Any]) -> Iterator[HeadRowPair]:
    """The combined head rows m = 0, 1, … of a checked data set: E_m[n, t, s] and its variance, read one head row
    (ny images × passes) at a time: E = (1/h²)·Σ_p σ_p w_p E_p, var = (1/h⁴)·Σ_p w_p² var_p (the passes are
    independent exposures)."""
    g, s = manifest["geometry"], manifest["sensor"]
    h = g["h_mm"]
    passes = {p["name"]: p for p in manifest["passes"]}
    files: dict[int, list[dict[str, Any]]] = {}
    for pos in manifest["positions"]:
        files.setdefault(pos["m"], []).append(pos)
    shape = (g["ny"], s["height_px"], s["width_px"])
    for m in range(g["nx"]):
        images, variance = np.zeros(shape, np.float64), np.zeros(shape, np.float64)
        for pos in files.get(m, []):
            p = passes[pos["pass"]]
            e, v = exr.read(folder / pos["file"], dataset.CHANNELS)
            images[pos["n"]] += p["sign"] * p["weight"] / h**2 * e
            variance[pos["n"]] += (p["weight"] / h**2) ** 2 * v
        yield images.astype(np.float32), variance.astype(np.float32)


def _mosaic_view(mosaic: npt.NDArray[np.float32], nx: int, ny: int) -> npt.NDArray[np.float32]:
    """values[P, Q, j, i] as a view of the LIGHTFIELD_LAYOUT mosaic (row Q·nj + j, column P·ni + i)."""
    rows, cols = mosaic.shape
    return mosaic.reshape(ny, rows // ny, nx, cols // nx).transpose(2, 0, 1, 3)


def reconstruct_dataset(folder: Path, mode: Mode = "exact", manifest: dict[str, Any] | None = None,
                        preview: "MosaicPreview | None" = None) -> LightField:
    """The light field of a complete data set, streamed (filtercam.optics.reconstruct.stream): the data set is read
    one combined head row at a time and every finished output row goes straight into the light-field mosaic, so
    the memory is the light field itself plus a few head rows. `preview` receives every combined head row."""
    if manifest is None:
        manifest = dataset.read_manifest(folder)
    check_complete(folder)
    g, s = manifest["geometry"], manifest["sensor"]
    nx, ny, height, width = g["nx"], g["ny"], s["height_px"], s["width_px"]
    geometry = geometry_of(manifest)
    exact = mode == "exact"
    values = np.empty((ny * height, nx * width), np.float32)
    variance = np.empty_like(values) if exact else None

    def rows() -> Iterator[Any]:
        for m, (e, v) in enumerate(head_rows(folder, manifest)):
            if preview is not None:
                preview.add(m, e)
            yield (e, v) if exact else e

    out_values = _mosaic_view(values, nx, ny)
    out_variance = None if variance is None else _mosaic_view(variance, nx, ny)
    for row in stream(rows(), geometry, nx, basis=manifest["filter"]["basis"], mode=mode, with_variance=exact):
        out_values[row.index] = row.values
        if out_variance is not None and row.variance is not None:
            out_variance[row.index] = row.variance
    return LightField(values=out_values, variance=out_variance,
                      positions_x=geometry.x0 + np.arange(nx) * geometry.h,
                      positions_y=geometry.y0 + np.arange(ny) * geometry.h,
                      directions_a=directions(width, geometry.pitch_x, geometry.d),
                      directions_b=directions(height, geometry.pitch_y, geometry.d),
                      mode=mode, basis=manifest["filter"]["basis"], sensor_basis="box", d=geometry.d)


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


PREVIEW_TILE_PX = 160  # the widest tile of the mosaic preview: a 9 x 9 scan of 640 x 480 px stays 1.4 Mpx


class MosaicPreview:
    """The combined irradiance images E_mn side by side (column m, row n, one gap pixel between tiles), each tile
    reduced by block means to at most PREVIEW_TILE_PX columns; filled head row by head row."""

    def __init__(self, nx: int, ny: int, height: int, width: int) -> None:
        self.step = max(1, math.ceil(width / PREVIEW_TILE_PX))
        self.tile = (height // self.step, width // self.step)
        th, tw = self.tile
        self.canvas = np.zeros((ny * (th + 1) - 1, nx * (tw + 1) - 1))

    def add(self, m: int, row: npt.NDArray[np.float32]) -> None:
        th, tw = self.tile
        k = self.step
        tiles = row[:, :th * k, :tw * k].reshape(row.shape[0], th, k, tw, k).mean(axis=(2, 4))
        for n, tile in enumerate(tiles):
            self.canvas[n * (th + 1):n * (th + 1) + th, m * (tw + 1):m * (tw + 1) + tw] = tile

    def write(self, path: Path) -> None:
        atomic_write_bytes(path, _png(self.canvas))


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
