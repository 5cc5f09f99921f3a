# SPDX-License-Identifier: MIT
"""Calibration files (JSON, format "filtercam-calibration/1"). Kind "filter": the measured transmission of every
mask pass on its design grid with uncertainty, and the biorthogonality defect — docs/calibration.md §4. Kind
"geometry": the head's fitted geometry with its covariance — docs/calibration.md §5.5.

Written by `filtercam calibrate filter | geometry`; :func:`load_film` gives the measured :class:`Film` that
:func:`filtercam.optics.measured_filter.film_gram` turns into the Gram kernel used by the reconstruction;
:func:`load_geometry` the measured :class:`HeadGeometry` and the file's id (which a data set's manifest names).
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt
from PIL import Image

from filtercam.atomic import atomic_write_text
from filtercam.errors import InputError
from filtercam.optics.bases import BASES, BasisName
from filtercam.optics.filter_scan import measure_transmission
from filtercam.optics.geometry_fit import GEOMETRY_PARAMETERS, GeometryFit, HeadGeometry, PinholeScan
from filtercam.optics.imperfect import Film
from filtercam.optics.masks import QUANT_LEVELS, MaskPass
from filtercam.optics.measured_filter import film_gram, pass_defects
from filtercam.optics.reconstruct import LightField, Mode, ScanGeometry, reconstruct

FORMAT = "filtercam-calibration/1"
MASKS_FORMAT = "filtercam-masks/1"
FloatArray = npt.NDArray[np.float64]


def read_transmission_png(path: Path) -> FloatArray:
    """A greyscale image as transmission: float (TIFF) as is, 16-bit levels / 65535, 8-bit / 255. Integer scans
    clip the noise at 0 and 1, which biases the mean of nearly opaque or clear pixels: prefer float."""
    try:
        with Image.open(path) as im:
            mode = im.mode
            arr = np.asarray(im)
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read image {path}: {e}") from e
    if arr.ndim != 2:
        raise InputError(f"{path} is not a greyscale image (mode {mode}); scan in greyscale transmission")
    if np.issubdtype(arr.dtype, np.floating):  # a flat-fielded scan (32-bit float TIFF): already transmission
        return arr.astype(np.float64)
    full = 255.0 if arr.dtype == np.uint8 else float(QUANT_LEVELS)
    return arr.astype(np.float64) / full


def _load_masks(manifest_path: Path) -> dict[str, Any]:
    try:
        data = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read the mask manifest {manifest_path}: {e}") from e
    if not isinstance(data, dict) or data.get("format") != MASKS_FORMAT:
        raise InputError(f"{manifest_path} is not a mask manifest ({MASKS_FORMAT}) written by `filtercam filters "
                         "design`")
    if data.get("basis") not in BASES:
        raise InputError(f"{manifest_path}: unknown basis {data.get('basis')!r}")
    return data


def calibrate_filter(manifest_path: Path, scans: dict[str, Path], dpi: float) -> dict[str, Any]:
    """The calibration record of the masks in `manifest_path` from one flatbed scan per pass."""
    masks = _load_masks(manifest_path)
    names = [p["name"] for p in masks["passes"]]
    missing, unknown = [n for n in names if n not in scans], [n for n in scans if n not in names]
    if missing or unknown:
        raise InputError(f"the masks have passes {', '.join(names)}; "
                         + (f"no scan given for {', '.join(missing)}" if missing else "")
                         + ("; " if missing and unknown else "")
                         + (f"no such pass: {', '.join(unknown)}" if unknown else ""))
    n, pixel_mm, spacing = int(masks["pixels"]), float(masks["pixel_mm"]), float(masks["spacing_mm"])
    basis = cast(BasisName, masks["basis"])
    passes, measured, records = [], {}, []
    for p in masks["passes"]:
        design = read_transmission_png(manifest_path.parent / p["files"]["png"])
        passes.append(MaskPass(p["name"], design, int(p["sign"]), float(p["weight"]), float(p["scale"])))
        got = measure_transmission(read_transmission_png(scans[p["name"]]), dpi, n, pixel_mm)
        measured[p["name"]] = got.transmission
        records.append({"name": p["name"], "sign": int(p["sign"]), "weight": float(p["weight"]),
                        "scan": str(scans[p["name"]]), "fiducial_rms_px": got.fiducial_rms_px,
                        "transmission": got.transmission.tolist(), "sigma": got.sigma.tolist()})
    shares = pass_defects(passes, measured, pixel_mm, spacing, basis)
    for r in records:
        r["biorth_defect"] = shares[r["name"]]
    combined: npt.NDArray[np.float64] = np.asarray(
        np.sum([p.sign * p.weight * measured[p.name] for p in passes], axis=0), dtype=np.float64)
    film = Film(combined, pixel_mm, spacing)
    gram = film_gram(film, basis)
    return {"format": FORMAT, "kind": "filter", "masks": str(manifest_path), "basis": basis,
            "spacing_mm": spacing, "pixel_mm": pixel_mm, "pixels": n, "scan_dpi": dpi,
            "biorth_defect": gram.defect, "gram_half": gram.half, "gram_kernel": gram.kernel.tolist(),
            "passes": records}


def write_calibration(record: dict[str, Any], out: Path) -> Path:
    """Write atomically (temporary file, fsync, rename)."""
    return atomic_write_text(out, json.dumps(record, indent=1) + "\n")


def _read(path: Path, kind: str) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read the calibration file {path}: {e}") from e
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("kind") != kind:
        raise InputError(f"{path} is not a {kind} calibration ({FORMAT}, kind {kind!r})")
    return data


def load_film(path: Path) -> Film:
    """The measured film Σ_p σ_p w_p T̃_p of a filter calibration file."""
    data = _read(path, "filter")
    total = sum(p["sign"] * p["weight"] * np.asarray(p["transmission"], dtype=np.float64) for p in data["passes"])
    return Film(np.asarray(total, dtype=np.float64), float(data["pixel_mm"]), float(data["spacing_mm"]))


def content_id(record: dict[str, Any]) -> str:
    """"sha256:" + the SHA-256 of the record's canonical JSON without its id: the same measurement, the same id."""
    body = {k: v for k, v in record.items() if k != "id"}
    return "sha256:" + hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def geometry_record(fit: GeometryFit, film_file: Path, scans: Sequence[tuple[float, Path]]) -> dict[str, Any]:
    """The geometry calibration record of a fit (`scans`: the height offset and data set of each height)."""
    n = len(GEOMETRY_PARAMETERS)
    record: dict[str, Any] = {
        "format": FORMAT, "kind": "geometry", "film": str(film_file),
        "scans": [{"dz_mm": dz, "dataset": str(folder)} for dz, folder in scans],
        "parameters": list(GEOMETRY_PARAMETERS),
        "units": "d, pitch, offset_x, offset_y: mm; rotation, skew: rad; scale_x, scale_y: 1",
        "geometry": dict(zip(GEOMETRY_PARAMETERS, (float(v) for v in fit.geometry.vector()))),
        "sigma": dict(fit.sigma), "covariance": fit.covariance[:n, :n].tolist(),
        "source_mm": [fit.pinhole.x, fit.pinhole.y, fit.pinhole.z],
        "chi2_per_dof": fit.chi2 / fit.dof, "dof": fit.dof}
    record["id"] = content_id(record)
    return record


def scan_from_datasets(scans: Sequence[tuple[float, Path]]) -> tuple[PinholeScan, HeadGeometry]:
    """The pinhole calibration scan of data sets (filtercam-dataset/1; one per source height offset, the first 0; passes
    combined with their variance), and the nominal geometry their manifests state. All must share grid and sensor."""
    from filtercam.scan import dataset, lightfield

    images, variances, first = [], [], None
    for dz, folder in scans:
        manifest = dataset.read_manifest(folder)
        g = manifest["geometry"]
        shape = (g["h_mm"], g["d_mm"], g["nx"], g["ny"], g["x0_mm"], g["y0_mm"], g["pitch_x_mm"], g["pitch_y_mm"],
                 manifest["sensor"]["width_px"], manifest["sensor"]["height_px"])
        if first is None:
            first = shape
        elif shape != first:
            raise InputError(f"{folder}: its grid or sensor differs from the first data set's (the heights of one "
                             "calibration must be scanned with the same plan apart from the source height)")
        if g["pitch_x_mm"] != g["pitch_y_mm"]:
            raise InputError(f"{folder}: the geometry fit assumes square pixels, the manifest has pitch "
                             f"{g['pitch_x_mm']} x {g['pitch_y_mm']} mm")
        e, v = lightfield.combined_images(folder, manifest)
        images.append(e.astype(np.float64))
        variances.append(v.astype(np.float64))
    assert first is not None
    h, d, _, _, x0, y0, pitch = first[:7]
    scan = PinholeScan(np.asarray(images), np.asarray(variances), float(h), tuple(dz for dz, _ in scans),
                       float(x0), float(y0))
    return scan, HeadGeometry(float(d), float(pitch))


def reconstruct_calibrated(images: npt.ArrayLike, variance: npt.ArrayLike | None, nominal: ScanGeometry,
                           head: dict[str, str], basis: BasisName, mode: Mode) -> LightField:
    """Reconstruct a data set whose manifest names a geometry calibration (`head` = {file, id}; the moves were
    corrected for its gantry): its d and pitch replace the nominal ones, and its filter offset δ relabels the
    output — positions x + δ (the filter centres), directions (s − δ)/d (docs/calibration.md §5.5)."""
    geometry, cal_id = load_geometry(Path(head["file"]))
    if cal_id != head["id"]:
        raise InputError(f"the data set was scanned with head calibration {head['id']}, but {head['file']} now holds "
                         f"{cal_id}: restore the file the scan used")
    measured = replace(nominal, d=geometry.d, pitch_x=geometry.pitch, pitch_y=geometry.pitch)
    lf = reconstruct(images, measured, basis=basis, mode=mode, variance=variance if mode == "exact" else None)
    return replace(lf, positions_x=lf.positions_x + geometry.offset_x, positions_y=lf.positions_y + geometry.offset_y,
                   directions_a=lf.directions_a - geometry.offset_x / geometry.d,
                   directions_b=lf.directions_b - geometry.offset_y / geometry.d)


def load_geometry(path: Path) -> tuple[HeadGeometry, str]:
    """The measured geometry of a geometry calibration file, and the file's id (verified against its content)."""
    data = _read(path, "geometry")
    try:
        geometry = HeadGeometry.from_vector([float(data["geometry"][n]) for n in GEOMETRY_PARAMETERS])
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"{path}: the geometry lacks a parameter or is not numeric ({e})") from e
    if data.get("id") != content_id(data):
        raise InputError(f"{path}: its id does not match its content (the file was edited after calibration)")
    return geometry, str(data["id"])
