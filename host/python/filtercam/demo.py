# SPDX-License-Identifier: MIT
"""The README's main job: a simulated Setup-3 scan and its reconstruction, with no hardware, through the same path
as a real scan (docs/scans.md).

The demo writes a scan plan, runs it with the sequencer on the in-process simulator (the real firmware core: the
gantry homes, visits every filter position of both film passes of the offset split and fires the camera trigger;
the simulated camera renders what the bare sensor records behind each film, with shot and read noise) into a data
set of OpenEXR files, reconstructs the light field from the data set exactly (paper Eq. 7) and approximately
(Eq. 11–12) with the noise variance propagated, writes it as OpenEXR with previews, and compares it — together with
a pinhole (point-sampled) scan and the noise-free measurement — with the ground-truth projection L̃.
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from filtercam import exr
from filtercam.atomic import atomic_write_text
from filtercam.errors import InputError
from filtercam.interruptible import interruptible
from filtercam.optics import forward
from filtercam.optics.bases import BasisName
from filtercam.optics.reconstruct import ScanGeometry, reconstruct
from filtercam.scan import dataset, lightfield
from filtercam.scan.plan import parse
from filtercam.scan.sequencer import Progress, Sequencer
from filtercam.scan.simulated import RENDER, SensorNoise, SimulatedCamera


@dataclass(frozen=True)
class DemoConfig:
    """Geometry (mm) and choices of the demo scan (the simulated sensor is small until the fast forward model of the
    scale work is merged)."""

    grid: int = 7                 # head positions per axis
    h: float = 2.0                # position spacing on S
    d: float = 20.0               # filter-to-sensor distance
    width: int = 32               # sensor columns
    height: int = 24              # sensor rows
    pitch: float = 0.15           # pixel pitch
    basis: BasisName = "hat"      # measured through its compact dual of half-width 2h (piecewise linear on h/2)
    origin_mm: float = 50.0       # gantry coordinate of head (0, 0)
    source_z: float = 60.0        # height of the light source above S
    noise: SensorNoise = field(default_factory=SensorNoise)
    seed: int = 1

    def plan_text(self) -> str:
        """The scan plan of the demo (docs/scans.md): its sensor, filter, source distance, grid and noise."""
        return f"""# filtercam demo: the simulated scan (filtercam demo writes this plan, then runs it)
[sensor]
width_px = {self.width}
height_px = {self.height}
pitch_um = {self.pitch * 1000:g}

[filter]
basis = "{self.basis}"
dual = "compact"
dual_support = [-2, 2]
spacing_mm = {self.h:g}
distance_mm = {self.d:g}

[source]
width_mm = 10
height_mm = 6
distance_mm = {self.source_z:g}

[gantry]
speed_mm_s = 40
accel_mm_s2 = 400
settle_ms = 20

[exposure]
times_us = [1000]
readout_us = 1000
passes = 2

[scan]
grid = [{self.grid}, {self.grid}]
origin_mm = [{self.origin_mm:g}, {self.origin_mm:g}]
seed = {self.seed}
full_well_e = {self.noise.full_well_e:g}
read_noise_e = {self.noise.read_noise_e:g}
"""


def relative_error(estimate: npt.NDArray[np.float32], truth: npt.NDArray[np.float64]) -> float:
    """‖estimate − truth‖₂ / ‖truth‖₂ over the samples the reconstruction determined (not NaN)."""
    ok = np.isfinite(estimate)
    return float(np.linalg.norm(estimate[ok] - truth[ok]) / np.linalg.norm(truth[ok]))


@dataclass(frozen=True)
class DemoSummary:
    """What the demo measured; written as summary.json."""

    positions: int
    sensor: str
    basis: str
    exact_error: float
    approx_error: float
    exact_error_noise_free: float
    pinhole_error: float
    median_relative_sigma: float
    scan_seconds: float
    total_seconds: float
    outputs: list[str]


def _clean_scans(folder: Path, manifest: dict[str, object], cfg: DemoConfig, cam: SimulatedCamera
                 ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """The noise-free dual-filter scan and the pinhole scan at the head positions the gantry reported."""
    shape = (cfg.grid, cfg.grid, cfg.height, cfg.width)
    clean = np.zeros(shape, np.float32)
    pinhole = np.zeros(shape, np.float32)
    first_pass = cam.pass_names[0]
    for pos in manifest["positions"]:  # type: ignore[attr-defined]
        if pos["pass"] != first_pass:
            continue
        x, y = exr.header(folder / pos["file"]).attr("filtercam:head_mm", "doublevector")
        head = forward.Head(h=cfg.h, d=cfg.d, x=x, y=y)
        clean[pos["m"], pos["n"]] = forward.irradiance(cam.scene, head, cam.dual, cam.sensor, **RENDER)
        pinhole[pos["m"], pos["n"]] = forward.irradiance(cam.scene, head, forward.Filter.pinhole(), cam.sensor,
                                                         **RENDER)
    return clean, pinhole


MAX_GRID = 25  # positions per axis: (MAX_GRID - 1)·h fits the simulated travel around origin_mm


def check_config(cfg: DemoConfig) -> None:
    """InputError for a configuration the demo cannot run (before anything is computed or written)."""
    if not 3 <= cfg.grid <= MAX_GRID:
        raise InputError(f"--grid must be 3 … {MAX_GRID} positions per axis, got {cfg.grid}")
    if not 0 <= cfg.seed < 2**63:
        raise InputError(f"--seed must be 0 … 2^63-1, got {cfg.seed}")


DemoProgress = Callable[[str, int, int], None]  # (phase, done, total)


def _own_entry(name: str) -> bool:
    """The entries a demo writes into its output folder (anything else belongs to someone else)."""
    return name in ("plan.toml", "summary.json") or name.startswith("dataset-") or name.startswith(".")


def prepare_output(out_dir: Path) -> None:
    """Create the output folder, or check that an existing one holds only what earlier demos wrote."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir} is a file, not a folder")
    foreign = sorted(p.name for p in out_dir.iterdir() if not _own_entry(p.name)) if out_dir.is_dir() else []
    if foreign:
        raise InputError(f"the output folder {out_dir} holds files this command did not write ({', '.join(foreign[:3])}"
                         f"{' …' if len(foreign) > 3 else ''}): choose another --out")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create the output folder {out_dir}: {e.strerror}") from e


def run_demo(out_dir: Path, cfg: DemoConfig = DemoConfig(), progress: DemoProgress | None = None) -> DemoSummary:
    """Plan, scan into a data set, reconstruct, compare. out_dir receives plan.toml, summary.json and the data set
    folder dataset-<plan hash> (an interrupted demo resumes it; a finished one is reused)."""
    check_config(cfg)
    prepare_output(out_dir)
    t_start = time.monotonic()
    text = cfg.plan_text()
    sp = parse(text, "the demo plan")
    atomic_write_text(out_dir / "plan.toml", text)
    data = out_dir / f"dataset-{sp.sha256[:12]}"
    report: Callable[[Progress], None] | None = (
        (lambda p: progress("scan", p.done, p.total)) if progress is not None else None)
    seq = (Sequencer.resume(data, progress=report) if (data / dataset.MANIFEST).exists()
           else Sequencer(sp, data, progress=report))
    seq.run()
    t_scan = time.monotonic() - t_start
    manifest = dataset.read_manifest(data)
    exact = lightfield.reconstruct_dataset(data, "exact")
    approx = lightfield.reconstruct_dataset(data, "approx")
    lightfield.write_lightfield(data / "lightfield_exact.exr", exact, manifest)
    lightfield.write_lightfield(data / "lightfield_approx.exr", approx, manifest)
    images, _ = lightfield.combined_images(data, manifest)
    lightfield.write_mosaic_png(data / "preview_mosaic.png", images)
    lightfield.write_view_png(data / "preview_view.png", lightfield.render_view(exact, 0.0, 0.0, cfg.d))

    cam = SimulatedCamera(sp)
    geom: ScanGeometry = lightfield.geometry_of(manifest)
    # L̃ from its true coefficients (docs/theory.md §5: for the exact Ψ the coefficients are the pixel samples)
    coefficients = np.zeros((cfg.grid, cfg.grid, cfg.height, cfg.width), np.float64)
    for k, (m, n) in enumerate(np.ndindex(cfg.grid, cfg.grid)):  # head by head: progress, and Ctrl-C between heads
        head = forward.Head(h=cfg.h, d=cfg.d, x=geom.x0 + m * cfg.h, y=geom.y0 + n * cfg.h)
        coefficients[m, n] = interruptible(forward.ground_truth, cam.scene, head, cam.dual, cam.sensor,
                                           order=RENDER["order"])
        if progress is not None:
            progress("ground truth", k + 1, cfg.grid * cfg.grid)
    truth = reconstruct(coefficients, geom, basis=cfg.basis, mode="exact").values.astype(np.float64)
    clean, pinhole = _clean_scans(data, manifest, cfg, cam)
    exact_clean = reconstruct(clean, geom, basis=cfg.basis, mode="exact")
    pin = reconstruct(pinhole, geom, basis=cfg.basis, mode="exact")

    sigma = np.sqrt(exact.variance) / np.abs(truth) if exact.variance is not None else np.array([np.nan])
    outputs = [f"{data.name}/lightfield_exact.exr", f"{data.name}/lightfield_approx.exr",
               f"{data.name}/preview_mosaic.png", f"{data.name}/preview_view.png", "summary.json"]
    summary = DemoSummary(
        positions=cfg.grid * cfg.grid, sensor=f"{cfg.width}x{cfg.height} px, {cfg.pitch} mm, d = {cfg.d} mm",
        basis=cfg.basis, exact_error=relative_error(exact.values, truth),
        approx_error=relative_error(approx.values, truth),
        exact_error_noise_free=relative_error(exact_clean.values, truth),
        pinhole_error=relative_error(pin.values, truth),
        median_relative_sigma=float(np.nanmedian(np.where(np.abs(truth) > 0, sigma, np.nan))),
        scan_seconds=t_scan, total_seconds=time.monotonic() - t_start, outputs=outputs)
    atomic_write_text(out_dir / "summary.json", json.dumps(asdict(summary), indent=2) + "\n")
    return summary


def summary_lines(s: DemoSummary) -> list[str]:
    """The human-readable report of a demo run."""
    return [
        f"scanned {s.positions} positions ({s.sensor}, basis {s.basis}) in {s.scan_seconds:.1f} s",
        "relative L2 error against the ground-truth projection L~:",
        f"  exact reconstruction (Eq. 7), noise-free  {s.exact_error_noise_free:10.2e}",
        f"  exact reconstruction (Eq. 7), with noise  {s.exact_error:10.2e}"
        f"   (median propagated sigma {s.median_relative_sigma:.1e} of the signal)",
        f"  approximate (Eq. 11-12), with noise      {s.approx_error:10.2e}"
        "   (equal to the exact one at the nodes of an interpolating basis: docs/theory.md §6)",
        f"  pinhole cameras (point sampling)         {s.pinhole_error:10.2e}",
        f"wrote {', '.join(s.outputs)} in {s.total_seconds:.1f} s",
    ]
