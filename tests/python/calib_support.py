# SPDX-License-Identifier: MIT
"""Data sets (filtercam-dataset/1) of images rendered by the simulator's imperfect heads, for the calibration tests:
passes of sign 1 and weight h², so a one-pass data set's combined image is the pass's image."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from filtercam import exr
from filtercam.scan import dataset
from filtercam.scan.journal import Journal


def write_dataset(folder: Path, images: np.ndarray, variance: np.ndarray, *, h: float, d: float, pitch: float,
                  x0: float = 0.0, y0: float = 0.0, filter_spec: dict[str, Any] | None = None,
                  head: dict[str, str] | None = None) -> None:
    """A complete one-pass data set of the nx × ny images (m, n, rows, cols) with their variance; `head` = {file,
    id}: the head calibration the manifest references (as a scan planned with head_calibration writes it)."""
    write_passes(folder, {"open": (images, variance)}, h=h, d=d, pitch=pitch, x0=x0, y0=y0, filter_spec=filter_spec,
                 head=head)


def write_passes(folder: Path, passes: dict[str, tuple[np.ndarray, np.ndarray]], *, h: float, d: float,
                 pitch: float, x0: float = 0.0, y0: float = 0.0, filter_spec: dict[str, Any] | None = None,
                 head: dict[str, str] | None = None) -> None:
    """write_dataset() with several passes (each of sign 1 and weight h²): name → (images, variance)."""
    nx, ny, rows, cols = next(iter(passes.values()))[0].shape
    positions = [{"key": f"{name}/m{m:03d}_n{n:03d}", "pass": name, "m": m, "n": n, "x_mm": x0 + m * h,
                  "y_mm": y0 + n * h, "file": dataset.position_file(f"{name}/m{m:03d}_n{n:03d}")}
                 for name in passes for m in range(nx) for n in range(ny)]
    for name in passes:
        (folder / "positions" / name).mkdir(parents=True)
    calibration: dict[str, Any] = {"id": "sim-ideal-v1", "steps": []}
    if head is not None:
        calibration["head"] = head
    dataset.write_manifest(folder, {
        "format": dataset.FORMAT, "plan": "", "plan_sha256": "0" * 64,
        "geometry": {"h_mm": h, "d_mm": d, "nx": nx, "ny": ny, "x0_mm": x0, "y0_mm": y0, "pitch_x_mm": pitch,
                     "pitch_y_mm": pitch},
        "filter": filter_spec or {"basis": "hat", "dual": "compact", "support_h": [-1.75, 1.75]},
        "sensor": {"width_px": cols, "height_px": rows, "pitch_x_um": pitch * 1e3, "pitch_y_um": pitch * 1e3},
        "passes": [{"name": name, "sign": 1, "weight": h**2, "film_scale": 1.0} for name in passes],
        "positions": positions, "calibration": calibration})
    with Journal(folder / dataset.JOURNAL) as journal:
        journal.append("start", plan_sha256="0" * 64, software="test")
        for p in positions:
            path = folder / p["file"]
            images, variance = passes[p["pass"]]
            exr.write(path, [("E", "float", images[p["m"], p["n"]].astype(np.float32)),
                             ("var", "float", variance[p["m"], p["n"]].astype(np.float32))],
                      [("filtercam:index", "v2i", (p["m"], p["n"])), ("filtercam:pass", "string", p["pass"])])
            journal.append("position", key=p["key"], m=p["m"], n=p["n"], file=p["file"], **{"pass": p["pass"]},
                           sha256=dataset.sha256_file(path))
        journal.append("complete")
