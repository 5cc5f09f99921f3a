# SPDX-License-Identifier: MIT
"""The light field of a data set (docs/dataset.md §light field): passes combined per position with their signs,
weights and variances, reconstructed exactly (Eq. 7) or approximately (Eq. 11–12) with propagated variance by the
streaming reconstruction, and written as one tiled OpenEXR image (one tile per position) with the geometry as
attributes, tile by tile (memory independent of the number of positions in both directions); previews as PNG."""
from __future__ import annotations

import io
import math
from collections.abc import Callable, Collection, Iterator
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from PIL import Image

from filtercam import exr
from filtercam.atomic import atomic_write_bytes
from filtercam.errors import InputError
from filtercam.optics.distributed import Job, reconstruct_tile
from filtercam.optics.reconstruct import LightField, LightFieldRow, Mode, ScanGeometry, stream
from filtercam.optics.reconstruct import _directions as directions
from filtercam.optics.store import Columns, LightFieldRows
from filtercam.scan import dataset

LIGHTFIELD_LAYOUT = ("mosaic: pixel (row = Q*nj + j, column = P*ni + i) holds L(x_P, y_Q, a_i, b_j); "
                     "x_P = filtercam:positions_x_mm[P], a_i = filtercam:directions_a[i] (slope s/d), W/(m^2 sr); "
                     "tiled: tile (P, Q) of ni x nj pixels holds position (P, Q)")
# Output positions P reconstructed per sweep over the data set's head columns: each sweep also reads the head
# columns its basis support needs beyond them (for the hat, one on each side: 10 read per 8 written).
SWEEP_POSITIONS = 8

HeadRowPair = tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]
Kept = dict[tuple[int, int], tuple[npt.NDArray[np.float32], "npt.NDArray[np.float32] | None"]]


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


class _Combiner:
    """E = (1/h²)·Σ_p σ_p w_p E_p, var = (1/h⁴)·Σ_p w_p² var_p of one position (the passes are independent
    exposures), from its files; `only`: the images E_p of that one pass as recorded instead (no sign, weight or
    1/h²); transposed: images [s, t] instead of [t, s]."""

    def __init__(self, folder: Path, manifest: dict[str, Any], only: str | None, transposed: bool) -> None:
        s = manifest["sensor"]
        self.folder, self.only, self.transposed, self.h = folder, only, transposed, manifest["geometry"]["h_mm"]
        self.passes = {p["name"]: p for p in manifest["passes"]}
        self.files: dict[tuple[int, int], list[dict[str, Any]]] = {}
        for pos in manifest["positions"]:
            self.files.setdefault((pos["m"], pos["n"]), []).append(pos)
        self.image = (s["width_px"], s["height_px"]) if transposed else (s["height_px"], s["width_px"])

    def __call__(self, m: int, n: int, e_out: npt.NDArray[np.float32], v_out: npt.NDArray[np.float32]) -> None:
        e_sum, v_sum = np.zeros(self.image), np.zeros(self.image)  # float64 for the sum of the passes
        for pos in self.files.get((m, n), []):
            if self.only is not None and pos["pass"] != self.only:
                continue
            p = self.passes[pos["pass"]]
            e, v = exr.read(self.folder / pos["file"], dataset.CHANNELS)
            if self.transposed:
                e, v = e.T, v.T
            scale = 1.0 if self.only is not None else p["sign"] * p["weight"] / self.h**2
            e_sum += scale * e
            v_sum += scale**2 * v
        e_out[...], v_out[...] = e_sum, v_sum


def head_rows(folder: Path, manifest: dict[str, Any], along: Literal["x", "y"] = "x",
              only: str | None = None) -> Iterator[HeadRowPair]:
    """The combined images of a checked data set with their variance (_Combiner), read one head row (ny images ×
    passes) at a time: along "x", row m holds E_mn[n, t, s]; along "y", row n holds E_mn[m, s, t] (transposed
    images)."""
    g = manifest["geometry"]
    combine = _Combiner(folder, manifest, only, transposed=along == "y")
    count = g["ny"] if along == "x" else g["nx"]
    for k in range(g["nx"] if along == "x" else g["ny"]):
        images = np.empty((count, *combine.image), np.float32)
        variance = np.empty_like(images)
        for i in range(count):
            combine(*((k, i) if along == "x" else (i, k)), images[i], variance[i])
        yield images, variance


class _DatasetColumns:
    """A checked data set as the scan the light field is streamed over (filtercam.optics.store.HeadRows): head row n
    holds the combined, transposed images E_mn[m, s, t]; read(n, (m0, m1)) reads only the position files of head
    columns m in [m0, m1). preview receives every combined image read."""

    def __init__(self, folder: Path, manifest: dict[str, Any], preview: MosaicPreview | None) -> None:
        g, s = manifest["geometry"], manifest["sensor"]
        self.nx, self.ny, self.height, self.width = g["ny"], g["nx"], s["width_px"], s["height_px"]
        self.has_variance = True
        self._combine = _Combiner(folder, manifest, None, transposed=True)
        self._preview = preview

    def read(self, m: int, columns: Columns | None = None
             ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32] | None]:
        first, end = columns or (0, self.ny)
        images = np.empty((end - first, self.height, self.width), np.float32)
        variance = np.empty_like(images)
        for k in range(end - first):
            self._combine(first + k, m, images[k], variance[k])
            if self._preview is not None:
                self._preview.add(first + k, m, images[k].T)
        return images, variance


def reconstruct_dataset(folder: Path, mode: Mode = "exact", manifest: dict[str, Any] | None = None) -> LightField:
    """The light field of a complete (small) data set in memory, streamed head row by head row into one array (or
    with the head's measured filter and geometry when the manifest references a head calibration)."""
    if manifest is None:
        manifest = dataset.read_manifest(folder)
    if manifest["calibration"].get("head") is not None:
        return reconstruct_dataset_calibrated(folder, mode, manifest)
    check_complete(folder)
    g, s = manifest["geometry"], manifest["sensor"]
    nx, ny, height, width = g["nx"], g["ny"], s["height_px"], s["width_px"]
    geometry = geometry_of(manifest)
    values = np.empty((nx, ny, height, width), np.float32)
    variance = np.empty_like(values)
    for row in stream(head_rows(folder, manifest), geometry, nx, basis=manifest["filter"]["basis"], mode=mode,
                      with_variance=True):
        values[row.index] = row.values
        if variance is not None and row.variance is not None:
            variance[row.index] = row.variance
    return LightField(values=values, variance=variance,
                      positions_x=geometry.x0 + np.arange(nx) * geometry.h,
                      positions_y=geometry.y0 + np.arange(ny) * geometry.h,
                      directions_a=directions(width, geometry.pitch_x, geometry.d),
                      directions_b=directions(height, geometry.pitch_y, geometry.d),
                      mode=mode, basis=manifest["filter"]["basis"], sensor_basis="box", d=geometry.d)


def combined_images(folder: Path, manifest: dict[str, Any], preview: MosaicPreview | None = None,
                    only: str | None = None) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """The combined images and variances of a checked, complete data set as (nx, ny, rows, cols) arrays (`only`:
    one pass's own images, head_rows)."""
    check_complete(folder)
    rows = list(head_rows(folder, manifest, only=only))
    if preview is not None:
        for m, (e, _) in enumerate(rows):
            for n in range(e.shape[0]):
                preview.add(m, n, e[n])
    return np.stack([e for e, _ in rows]), np.stack([v for _, v in rows])


def reconstruct_dataset_calibrated(folder: Path, mode: Mode, manifest: dict[str, Any],
                                   preview: MosaicPreview | None = None) -> LightField:
    """The light field with the head calibration the manifest references (measured film: Gram system, the variance
    through it; measured geometry: d, pitch and positions; docs/calibration.md). The Gram system couples
    neighbouring heads across the whole scan, so this route holds the scan in memory once."""
    from filtercam.optics.calibration_io import reconstruct_calibrated

    images, variance = combined_images(folder, manifest, preview)
    return reconstruct_calibrated(images, variance, geometry_of(manifest), manifest["calibration"]["head"],
                                  manifest["filter"], mode)


def reconstruct_dataset_dask(folder: Path, mode: Mode, manifest: dict[str, Any], *, scheduler: str | None,
                             workers: int | None, preview: MosaicPreview | None = None) -> LightField:
    """The light field of a complete data set over a dask.distributed cluster (docs/reconstruction.md): the combined
    images are staged in raw stores inside `folder`, which every worker must see at the same path. Unlike the
    streaming route this holds the whole scan in memory once. preview receives every combined image."""
    from filtercam.optics.distributed import reconstruct_scan_dask

    images, variance = combined_images(folder, manifest, preview)
    return reconstruct_scan_dask(images, geometry_of(manifest), str(folder), basis=manifest["filter"]["basis"],
                                 mode=mode, variance=variance,
                                 scheduler=scheduler, workers=workers)


def _rows_along_y(lf: LightField) -> Iterator[LightFieldRow]:
    """The output rows of an in-memory light field in the layout of the streaming route along y."""
    for q in range(lf.values.shape[1]):
        yield LightFieldRow(index=q, position_x=float(lf.positions_y[q]), values=lf.values[:, q].transpose(0, 2, 1),
                            variance=None if lf.variance is None else lf.variance[:, q].transpose(0, 2, 1))


def _attrs(positions_x: npt.ArrayLike, positions_y: npt.ArrayLike, directions_a: npt.ArrayLike,
           directions_b: npt.ArrayLike, d: float, mode: str, basis: str, sensor_basis: str,
           plan_sha256: str) -> list[exr.Attr]:
    """The light-field file's attributes (docs/dataset.md §light field)."""
    px, py, da, db = (np.asarray(a, float) for a in (positions_x, positions_y, directions_a, directions_b))
    return [
        ("filtercam:layout", "string", LIGHTFIELD_LAYOUT),
        ("filtercam:positions", "v2i", (len(px), len(py))),
        ("filtercam:directions", "v2i", (len(da), len(db))),
        ("filtercam:positions_x_mm", "doublevector", [float(v) for v in px]),
        ("filtercam:positions_y_mm", "doublevector", [float(v) for v in py]),
        ("filtercam:directions_a", "doublevector", [float(v) for v in da]),
        ("filtercam:directions_b", "doublevector", [float(v) for v in db]),
        ("filtercam:d_mm", "double", float(d)),
        ("filtercam:mode", "string", mode),
        ("filtercam:basis", "string", basis),
        ("filtercam:sensor_basis", "string", sensor_basis),
        ("filtercam:plan_sha256", "string", plan_sha256),
        ("filtercam:convention", "string", "docs/theory.md"),
    ]


class _TileSink:
    """Receives output rows Q of the light field along y (values[k, i, j] = L(x_P, y_Q, a_i, b_j) for P = first + k,
    filtercam.optics.store.LightFieldRows) and writes position (P, Q) as the tile (P, Q) of the mosaic."""

    def __init__(self, out: exr.TileWriter, view: ViewPreview | None, keep: Collection[tuple[int, int]]) -> None:
        self.out, self.view, self.keep = out, view, set(keep)
        self.kept: Kept = {}

    def write(self, index: int, values: npt.NDArray[np.float32], variance: npt.NDArray[np.float32] | None,
              first_column: int = 0) -> None:
        for k in range(values.shape[0]):
            P = first_column + k
            tile = (values[k].T, variance[k].T if variance is not None else None)
            self.out.write(P, index, *(t for t in tile if t is not None))
            if (P, index) in self.keep:
                self.kept[P, index] = (tile[0].copy(), tile[1].copy() if tile[1] is not None else None)
        if self.view is not None:
            self.view.add(index, values, first_column)


def _write_tiles(path: Path, shape: tuple[int, int, int, int], with_variance: bool, attrs: list[exr.Attr],
                 view: ViewPreview | None, keep: Collection[tuple[int, int]],
                 produce: Callable[[LightFieldRows], None]) -> Kept:
    """Write the light field that `produce` hands to its sink as the tiles of the mosaic, one tile of width × height
    per position (exr.TileWriter: the file appears atomically when every tile is written)."""
    nx, ny, height, width = shape
    channels: list[tuple[str, exr.ChannelType]] = [("L", "float")]
    if with_variance:
        channels.append(("var", "float"))
    with exr.TileWriter(path, nx * width, ny * height, channels, (width, height), attrs) as out:
        sink = _TileSink(out, view, keep)
        produce(sink)
    return sink.kept


def write_lightfield(path: Path, folder: Path, manifest: dict[str, Any], mode: Mode = "exact", *,
                     preview: MosaicPreview | None = None, view: ViewPreview | None = None,
                     keep: Collection[tuple[int, int]] = ()) -> Kept:
    """Reconstruct a complete data set and write its light field as one uncompressed tiled OpenEXR image (channels L
    and var; layout LIGHTFIELD_LAYOUT), in memory independent of the number of positions in both directions: the
    output positions are swept SWEEP_POSITIONS columns P at a time; each sweep streams the data set head column
    (fixed n) by head column, reading only the position files of the head columns m its tile needs, through the
    tiled streaming reconstruction along y on transposed images (reconstruct_tile), and writes each finished
    position as its tile. preview receives every combined image, view every output row's positions; returns the
    light field L[j, i] (and var) at the positions (P, Q) in `keep`."""
    check_complete(folder)
    g, s = manifest["geometry"], manifest["sensor"]
    nx, ny, height, width = g["nx"], g["ny"], s["height_px"], s["width_px"]
    geometry = geometry_of(manifest)
    swapped = ScanGeometry(h=geometry.h, d=geometry.d, pitch_x=geometry.pitch_y, pitch_y=geometry.pitch_x,
                           x0=geometry.y0, y0=geometry.x0)
    source = _DatasetColumns(folder, manifest, preview)
    job = Job.of(source, swapped, basis=manifest["filter"]["basis"], mode=mode)
    attrs = _attrs(geometry.x0 + np.arange(nx) * geometry.h, geometry.y0 + np.arange(ny) * geometry.h,
                   directions(width, geometry.pitch_x, geometry.d), directions(height, geometry.pitch_y, geometry.d),
                   geometry.d, mode, manifest["filter"]["basis"], "box", manifest["plan_sha256"])

    def produce(sink: LightFieldRows) -> None:
        out_rows, out_columns = job.output.nx, job.output.ny  # Q and P: the stream runs along y
        for first in range(0, out_columns, SWEEP_POSITIONS):
            reconstruct_tile(source, sink, job, (0, out_rows), (first, min(first + SWEEP_POSITIONS, out_columns)))

    return _write_tiles(path, (nx, ny, height, width), True, attrs, view, keep, produce)


def write_lightfield_array(path: Path, lf: LightField, plan_sha256: str, *, view: ViewPreview | None = None,
                           keep: Collection[tuple[int, int]] = ()) -> Kept:
    """Write a light field reconstructed in memory (the Dask and calibrated routes, or any LightField) in the same
    file format, with its own axes as attributes (a calibrated head's relabelled positions and directions)."""
    nx, ny, height, width = lf.values.shape
    attrs = _attrs(lf.positions_x, lf.positions_y, lf.directions_a, lf.directions_b, lf.d, lf.mode, lf.basis,
                   lf.sensor_basis, plan_sha256)

    def produce(sink: LightFieldRows) -> None:
        for row in _rows_along_y(lf):
            sink.write(row.index, row.values, row.variance)

    return _write_tiles(path, (nx, ny, height, width), lf.variance is not None, attrs, view, keep, produce)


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
    reduced by block means to at most PREVIEW_TILE_PX columns."""

    def __init__(self, nx: int, ny: int, height: int, width: int) -> None:
        self.step = max(1, math.ceil(width / PREVIEW_TILE_PX))
        self.tile = (height // self.step, width // self.step)
        th, tw = self.tile
        self.canvas = np.zeros((ny * (th + 1) - 1, nx * (tw + 1) - 1))

    def add(self, m: int, n: int, image: npt.NDArray[np.float32]) -> None:
        th, tw = self.tile
        k = self.step
        tile = image[:th * k, :tw * k].reshape(th, k, tw, k).mean(axis=(1, 3))
        self.canvas[n * (th + 1):n * (th + 1) + th, m * (tw + 1):m * (tw + 1) + tw] = tile

    def write(self, path: Path) -> None:
        atomic_write_bytes(path, _png(self.canvas))


class ViewPreview:
    """What a pinhole at (vx, vy) a distance dv behind S (on the sensor side) sees through S: for each position
    (x_P, y_Q) the ray that reaches the pinhole has slopes a = (vx − x_P)/dv, b = (vy − y_Q)/dv; the light field
    is sampled at the nearest direction (NaN where the ray lies outside the measured directions). Filled output
    row by output row."""

    def __init__(self, manifest: dict[str, Any], vx: float, vy: float, dv: float) -> None:
        if not dv > 0:
            raise InputError(f"the viewpoint distance must be positive, got {dv}")
        g, s = manifest["geometry"], manifest["sensor"]
        geometry = geometry_of(manifest)

        def nearest(pos: npt.NDArray[np.float64], v: float, dirs: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
            step = dirs[1] - dirs[0] if len(dirs) > 1 else 1.0
            index: npt.NDArray[np.int64] = np.rint(((v - pos) / dv - dirs[0]) / step).astype(np.int64)
            return index

        ni, nj = s["width_px"], s["height_px"]
        self.i = nearest(geometry.x0 + np.arange(g["nx"]) * geometry.h, vx, directions(ni, geometry.pitch_x,
                                                                                         geometry.d))
        self.j = nearest(geometry.y0 + np.arange(g["ny"]) * geometry.h, vy, directions(nj, geometry.pitch_y,
                                                                                         geometry.d))
        self.ni, self.nj = ni, nj
        self.image = np.full((g["ny"], g["nx"]), np.nan)

    def add(self, Q: int, values: npt.NDArray[np.float32], first: int = 0) -> None:
        """Output row Q, or its positions from P = first on: values[P − first, i, j] = L(x_P, y_Q, a_i, b_j)."""
        j = int(self.j[Q])
        if not 0 <= j < self.nj:
            return
        for k in range(values.shape[0]):
            i = int(self.i[first + k])
            if 0 <= i < self.ni:
                self.image[Q, first + k] = values[k, i, j]

    def write(self, path: Path) -> None:
        atomic_write_bytes(path, _png(self.image))
