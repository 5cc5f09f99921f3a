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
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt
from PIL import Image

from filtercam.atomic import atomic_write_text
from filtercam.errors import InputError
from filtercam.optics.bases import BASES, BasisName
from filtercam.optics.filter_scan import measure_transmission
from filtercam.optics.geometry_fit import (
    GEOMETRY_PARAMETERS,
    GeometryFit,
    HeadGeometry,
    Pinhole,
    PinholeScan,
    measure_pinhole_film,
    pinhole_intensities,
)
from filtercam.optics.imperfect import Film
from filtercam.optics.masks import QUANT_LEVELS, MaskPass
from filtercam.optics.measured_filter import film_gram, pass_defects, reconstruct_measured, rotated_gram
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


def _check_passes(names: Sequence[str], given: Collection[str], what: str) -> None:
    missing, unknown = [n for n in names if n not in given], [n for n in given if n not in names]
    if missing or unknown:
        raise InputError(f"the masks have passes {', '.join(names)}; "
                         + (f"no {what} given for {', '.join(missing)}" if missing else "")
                         + ("; " if missing and unknown else "")
                         + (f"no such pass: {', '.join(unknown)}" if unknown else ""))


def _filter_record(manifest_path: Path, masks: dict[str, Any], measured: dict[str, tuple[FloatArray, FloatArray]],
                   method: dict[str, Any], per_pass: dict[str, dict[str, Any]],
                   geometry_file: Path | None) -> dict[str, Any]:
    """The filter calibration record of the masks from each pass's measured transmission and σ on the design grid
    (`method`: how it was measured; `per_pass`: what each pass's measurement adds), with the biorthogonality
    defect, the Gram kernel, the geometry calibration it refers to and its content id."""
    pixel_mm, spacing = float(masks["pixel_mm"]), float(masks["spacing_mm"])
    basis = cast(BasisName, masks["basis"])
    passes, records = [], []
    for p in masks["passes"]:
        design = read_transmission_png(manifest_path.parent / p["files"]["png"])
        passes.append(MaskPass(p["name"], design, int(p["sign"]), float(p["weight"]), float(p["scale"])))
        t, sigma = measured[p["name"]]
        records.append({"name": p["name"], "sign": int(p["sign"]), "weight": float(p["weight"]),
                        **per_pass[p["name"]], "transmission": t.tolist(), "sigma": sigma.tolist()})
    shares = pass_defects(passes, {n: t for n, (t, _) in measured.items()}, pixel_mm, spacing, basis)
    for r in records:
        r["biorth_defect"] = shares[r["name"]]
    combined: npt.NDArray[np.float64] = np.asarray(
        np.sum([p.sign * p.weight * measured[p.name][0] for p in passes], axis=0), dtype=np.float64)
    gram = film_gram(Film(combined, pixel_mm, spacing), basis)
    record: dict[str, Any] = {
        "format": FORMAT, "kind": "filter", "masks": str(manifest_path), "basis": basis,
        "support_h": [float(v) for v in masks["support_h"]], "spacing_mm": spacing, "pixel_mm": pixel_mm,
        "pixels": int(masks["pixels"]), **method, "biorth_defect": gram.defect, "gram_half": gram.half,
        "gram_kernel": gram.kernel.tolist(), "passes": records}
    if geometry_file is not None:
        record["geometry"] = {"file": str(geometry_file), "id": load_geometry(geometry_file)[1]}
    record["id"] = content_id(record)
    return record


def calibrate_filter(manifest_path: Path, scans: dict[str, Path], dpi: float,
                     geometry_file: Path | None = None) -> dict[str, Any]:
    """The calibration record of the masks in `manifest_path` from one flatbed scan per pass (docs/calibration.md
    §3; `geometry_file`: the head's geometry calibration, which the record then refers to)."""
    masks = _load_masks(manifest_path)
    _check_passes([p["name"] for p in masks["passes"]], scans, "scan")
    n, pixel_mm = int(masks["pixels"]), float(masks["pixel_mm"])
    measured, per_pass = {}, {}
    for name, path in scans.items():
        got = measure_transmission(read_transmission_png(path), dpi, n, pixel_mm)
        measured[name] = (got.transmission, got.sigma)
        per_pass[name] = {"scan": str(path), "fiducial_rms_px": got.fiducial_rms_px}
    return _filter_record(manifest_path, masks, measured, {"method": "flatbed", "scan_dpi": dpi}, per_pass,
                          geometry_file)


def calibrate_filter_pinhole(manifest_path: Path, scans: dict[str, list[tuple[float, Path]]],
                             open_scans: list[tuple[float, Path]], geometry_file: Path) -> dict[str, Any]:
    """The calibration record of the masks from pinhole scans through the head (docs/calibration.md §5.7): per
    pass the data sets of its source heights (that pass's images, or a one-pass data set's), the film-removed
    (open) data sets for the pinhole's intensity at every height (their first pass), and the geometry calibration
    (its geometry registers the film to the sensor, its fitted source is the pinhole's position: the pinhole must
    not have moved since the geometry scans)."""
    masks = _load_masks(manifest_path)
    _check_passes([p["name"] for p in masks["passes"]], scans, "pinhole scan")
    n, pixel_mm = int(masks["pixels"]), float(masks["pixel_mm"])
    geometry, _ = load_geometry(geometry_file)
    source = Pinhole(*(float(v) for v in _read(geometry_file, "geometry")["source_mm"]))
    open_scan, _ = scan_from_datasets(open_scans, film_pass="")
    intensity = dict(zip(open_scan.dz, pinhole_intensities(open_scan, geometry, source)))
    measured, per_pass = {}, {}
    for name, heights in scans.items():
        scan, _ = scan_from_datasets(heights, film_pass=name)
        missing = [dz for dz in scan.dz if dz not in intensity]
        if missing:
            raise InputError(f"pass {name}: no --open data set at source height offset {missing[0]:g} mm (the "
                             "pinhole's intensity at every height is measured with the film removed)")
        got = measure_pinhole_film(scan, (n, n), pixel_mm, geometry, source, [intensity[dz] for dz in scan.dz])
        unseen = int(np.sum(~np.isfinite(got.transmission)))
        if unseen:
            raise InputError(f"pass {name}: {unseen} of {n * n} film cells were seen by no sensor point; scan a "
                             "larger grid of positions or raise the pinhole so that its shadow covers the film")
        measured[name] = (got.transmission, got.sigma)
        per_pass[name] = {"scans": [{"dz_mm": dz, "dataset": str(folder)} for dz, folder in heights]}
    method = {"method": "pinhole", "open_scans": [{"dz_mm": dz, "dataset": str(folder)} for dz, folder in open_scans],
              "source_mm": [source.x, source.y, source.z]}
    return _filter_record(manifest_path, masks, measured, method, per_pass, geometry_file)


def write_calibration(record: dict[str, Any], out: Path) -> Path:
    """Write atomically (temporary file, fsync, rename)."""
    return atomic_write_text(out, json.dumps(record, indent=1) + "\n")


def _read(path: Path, kind: str | None) -> dict[str, Any]:
    """The record of a calibration file of `kind` (None: geometry or filter)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read the calibration file {path}: {e}") from e
    kinds = (kind,) if kind else ("geometry", "filter")
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("kind") not in kinds:
        raise InputError(f"{path} is not a {' or '.join(kinds)} calibration ({FORMAT})")
    return data


def load_film(path: Path) -> Film:
    """The measured film Σ_p σ_p w_p T̃_p of a filter calibration file (verified against its id, if it has one)."""
    data = _read(path, "filter")
    if "id" in data and data["id"] != content_id(data):
        raise InputError(f"{path}: its id does not match its content (the file was edited after calibration)")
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


def _film_pass(folder: Path, manifest: dict[str, Any], wanted: str) -> str:
    """The pass of a pinhole data set that shows film pass `wanted` ("": the film removed — any pass shows it)."""
    names = [str(p["name"]) for p in manifest["passes"]]
    if wanted in names or (not wanted and names):
        return wanted or names[0]
    if len(names) == 1:
        return names[0]
    raise InputError(f"{folder}: the data set has passes {', '.join(names)}, none of them {wanted!r}: name a data set "
                     f"scanned with pass {wanted} in the head, or one with a single pass")


def scan_from_datasets(scans: Sequence[tuple[float, Path]],
                       film_pass: str | None = None) -> tuple[PinholeScan, HeadGeometry]:
    """The pinhole calibration scan of data sets (filtercam-dataset/1; one per source height offset; passes
    combined with their variance, or with `film_pass` the images of that film pass alone, _film_pass), and the
    nominal geometry their manifests state. All must share grid and sensor."""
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
        only = None if film_pass is None else _film_pass(folder, manifest, film_pass)
        e, v = lightfield.combined_images(folder, manifest, only=only)
        images.append(e.astype(np.float64))
        variances.append(v.astype(np.float64))
    assert first is not None
    h, d, _, _, x0, y0, pitch = first[:7]
    scan = PinholeScan(np.asarray(images), np.asarray(variances), float(h), tuple(dz for dz, _ in scans),
                       float(x0), float(y0))
    return scan, HeadGeometry(float(d), float(pitch))


@dataclass(frozen=True)
class HeadCalibration:
    """What a head calibration file (the plan's `head_calibration`, the manifest's `calibration.head`) gives: the
    measured geometry (None: the nominal one), the measured film (None: the designed one) with the basis, support
    and spacing it was designed for, and the file's id."""

    geometry: HeadGeometry | None
    film: Film | None
    basis: str | None
    support_h: tuple[float, float] | None
    id: str

    def check_filter(self, path: Path, basis: str, support_h: Sequence[float], spacing_mm: float) -> None:
        """InputError unless the measured film is one of the filter the plan (or data set) uses."""
        if self.film is None:
            return
        stated = (float(support_h[0]), float(support_h[1]))
        support_differs = (self.support_h is not None and all(map(math.isfinite, stated))  # a plan may leave
                           and not np.allclose(self.support_h, stated, rtol=1e-9))  # the support to the planner
        if self.basis != basis or not math.isclose(self.film.spacing_mm, spacing_mm, rel_tol=1e-9) or support_differs:
            raise InputError(f"{path} measured the film of basis {self.basis}, dual support "
                             f"{list(self.support_h or ())} h, spacing {self.film.spacing_mm:g} mm; the plan's "
                             f"filter is basis {basis}, support {list(support_h)} h, spacing {spacing_mm:g} mm: "
                             "calibrate the film this plan uses")


def load_head(path: Path) -> HeadCalibration:
    """A head calibration file: a geometry calibration, or a filter calibration (with the geometry calibration it
    refers to, if any), each verified against its id."""
    path = Path(path)
    data = _read(path, None)
    if data["kind"] == "geometry":
        geometry, cal_id = load_geometry(path)
        return HeadCalibration(geometry, None, None, None, cal_id)
    if "id" not in data:
        raise InputError(f"{path} has no id (written by an older filtercam): run `filtercam calibrate filter` again")
    film = load_film(path)
    measured: HeadGeometry | None = None
    if "geometry" in data:
        ref = data["geometry"]
        measured, geometry_id = load_geometry(Path(ref["file"]))
        if geometry_id != ref["id"]:
            raise InputError(f"{path} was measured with geometry calibration {ref['id']}, but {ref['file']} now holds "
                             f"{geometry_id}: restore that file or measure the film again")
    support = data.get("support_h")
    return HeadCalibration(measured, film, str(data["basis"]),
                           (float(support[0]), float(support[1])) if support else None, str(data["id"]))


def _pixel_grid(nominal: ScanGeometry, measured: ScanGeometry, shape: tuple[int, ...]) -> ScanGeometry:
    """The geometry the Gram system is solved on: which pixels of neighbouring heads see one world point is fixed
    by the nominal h = q·pitch; a measured pitch may differ from it only by a small fraction of a pixel across a
    sensor (docs/calibration.md §5.5)."""
    for axis, size in (("x", shape[3]), ("y", shape[2])):
        p_nom, p_meas = getattr(nominal, f"pitch_{axis}"), getattr(measured, f"pitch_{axis}")
        drift = size * abs(p_meas - p_nom) / p_nom
        if drift > 0.05:
            raise InputError(f"the measured pitch {p_meas:.6g} mm differs from the nominal {p_nom:.6g} mm by "
                             f"{drift:.2f} pixel across the sensor: the heads' pixels no longer meet at common world "
                             "points, which the Gram correction needs; check the head calibration and the plan")
    return replace(measured, pitch_x=nominal.pitch_x, pitch_y=nominal.pitch_y)


def reconstruct_calibrated(images: npt.ArrayLike, variance: npt.ArrayLike | None, nominal: ScanGeometry,
                           head: dict[str, str], filter_spec: dict[str, Any], mode: Mode) -> LightField:
    """Reconstruct a data set whose manifest names a head calibration (`head` = {file, id}; `filter_spec`: the
    manifest's filter). A measured geometry (the moves were corrected for its gantry): its d and pitch replace the
    nominal ones, and its filter offset δ relabels the output — positions x + δ (the filter centres), directions
    (s − δ)/d (docs/calibration.md §5.5). A measured film: the Gram system (§2), with the film rotated by the
    measured rotation (§5.8), the variance through it (§2.4); exact mode only."""
    path = Path(head["file"])
    cal = load_head(path)
    if cal.id != head["id"]:
        raise InputError(f"the data set was scanned with head calibration {head['id']}, but {head['file']} now holds "
                         f"{cal.id}: restore the file the scan used")
    basis = cast(BasisName, filter_spec["basis"])
    cal.check_filter(path, basis, filter_spec["support_h"], nominal.h)
    g = cal.geometry
    measured = nominal if g is None else replace(nominal, d=g.d, pitch_x=g.pitch, pitch_y=g.pitch)
    if cal.film is None:
        lf = reconstruct(images, measured, basis=basis, mode=mode, variance=variance if mode == "exact" else None)
    else:
        if mode != "exact":
            raise InputError(f"{path} is a measured film: its Gram correction is derived for the exact "
                             "reconstruction (docs/calibration.md §2); use --mode exact")
        gram = rotated_gram(cal.film, 0.0 if g is None else g.rotation, basis)
        lf = reconstruct_measured(images, measured, gram, variance=variance,
                                  pixel_grid=_pixel_grid(nominal, measured, np.shape(images)))
    if g is None:
        return lf
    return replace(lf, positions_x=lf.positions_x + g.offset_x, positions_y=lf.positions_y + g.offset_y,
                   directions_a=lf.directions_a - g.offset_x / g.d, directions_b=lf.directions_b - g.offset_y / g.d)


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
