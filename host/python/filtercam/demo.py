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
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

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
    """Geometry (mm) and choices of the demo scan."""

    grid: int = 9                 # head positions per axis
    h: float = 2.0                # position spacing on S
    d: float = 20.0               # filter-to-sensor distance
    width: int = 640              # sensor columns
    height: int = 480             # sensor rows
    pitch: float = 0.0075         # pixel pitch (a 4.8 x 3.6 mm sensor)
    basis: BasisName = "hat"      # measured through its compact dual of half-width 2h (piecewise linear on h/2)
    origin_mm: float = 50.0       # gantry coordinate of head (0, 0)
    source_z: float = 60.0        # height of the light source above S
    truth_heads: int = 9          # at most this many heads per axis (evenly spread) compared with the ground truth
    noise: SensorNoise = field(default_factory=SensorNoise)
    seed: int = 1

    def plan_text(self, scan: dict[str, str] | None = None) -> str:
        """The scan plan of the demo (docs/scans.md): its sensor, filter, source distance, grid and noise. `scan`:
        [scan] keys to set or replace (TOML values as text), e.g. {"order": '"raster"'}."""
        table = {"grid": f"[{self.grid}, {self.grid}]", "origin_mm": f"[{self.origin_mm:g}, {self.origin_mm:g}]",
                 "seed": str(self.seed), "full_well_e": f"{self.noise.full_well_e:g}",
                 "read_noise_e": f"{self.noise.read_noise_e:g}", **(scan or {})}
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
""" + "".join(f"{key} = {value}\n" for key, value in table.items())


@dataclass
class ErrorSums:
    """‖estimate − truth‖₂ / ‖truth‖₂ accumulated over light-field blocks, on the samples the reconstruction
    determined (not NaN)."""

    diff2: float = 0.0
    truth2: float = 0.0

    def add(self, estimate: npt.NDArray[np.float32], truth: npt.NDArray[np.float64]) -> None:
        ok = np.isfinite(estimate) & np.isfinite(truth)
        self.diff2 += float(np.sum((estimate[ok] - truth[ok]) ** 2))
        self.truth2 += float(np.sum(truth[ok] ** 2))

    @property
    def relative(self) -> float:
        return math.sqrt(self.diff2 / self.truth2) if self.truth2 > 0 else math.nan


@dataclass(frozen=True)
class DemoSummary:
    """What the demo measured; written as summary.json. The errors are over the light field at the truth heads
    (`truth_positions` of `positions`); times_s is the time split of this run (0 for a phase a reused data set
    skipped)."""

    positions: int
    truth_positions: int
    sensor: str
    basis: str
    exact_error: float
    approx_error: float
    exact_error_noise_free: float
    pinhole_error: float
    median_relative_sigma: float
    residual_mean: float          # (L − L̃)/σ of the exact reconstruction: mean 0 and variance 1 if σ is right
    residual_variance: float
    scan_seconds: float
    total_seconds: float
    times_s: dict[str, float]
    outputs: list[str]


def truth_heads(cfg: DemoConfig) -> list[tuple[int, int]]:
    """The heads (m, n) compared with the ground truth: truth_heads per axis, evenly spread, both ends included."""
    idx = sorted({int(round(v)) for v in np.linspace(0, cfg.grid - 1, min(cfg.truth_heads, cfg.grid))})
    return [(m, n) for m in idx for n in idx]


MAX_GRID = 25  # positions per axis: (MAX_GRID - 1)·h fits the simulated travel around origin_mm


MAX_SENSOR_PX = 4096  # per axis


def parse_size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT in pixels (InputError naming --sensor otherwise)."""
    w, sep, h = text.lower().partition("x")
    if not (sep and w.isdigit() and h.isdigit()):
        raise InputError(f"--sensor must be WIDTHxHEIGHT in pixels, e.g. 640x480, got {text!r}")
    return int(w), int(h)


def check_config(cfg: DemoConfig) -> None:
    """InputError for a configuration the demo cannot run (before anything is computed or written)."""
    if not 3 <= cfg.grid <= MAX_GRID:
        raise InputError(f"--grid must be 3 … {MAX_GRID} positions per axis, got {cfg.grid}")
    if not (2 <= cfg.width <= MAX_SENSOR_PX and 2 <= cfg.height <= MAX_SENSOR_PX):
        raise InputError(f"--sensor must be 2 … {MAX_SENSOR_PX} pixels per axis, got {cfg.width}x{cfg.height}")
    if not 1 <= cfg.truth_heads <= MAX_GRID:
        raise InputError(f"--truth-heads must be 1 … {MAX_GRID}, got {cfg.truth_heads}")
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


def _single_head(geom: ScanGeometry, x: float, y: float) -> ScanGeometry:
    """The geometry of a one-head scan at (x, y): with an interpolating basis (hat) the light field at a head is
    reconstructed from that head's image alone, bit-identical to the same head in the whole scan."""
    return ScanGeometry(h=geom.h, d=geom.d, pitch_x=geom.pitch_x, pitch_y=geom.pitch_y, x0=x, y0=y)


def _compare(data: Path, manifest: dict[str, Any], cfg: DemoConfig, cam: SimulatedCamera, exact: lightfield.Kept,
             approx: lightfield.Kept, progress: DemoProgress | None, times: dict[str, float]) -> dict[str, float]:
    """Errors of the exact and approximate reconstructions, of the noise-free scan and of pinhole cameras against
    the ground-truth L̃ at the truth heads, and the normalised residuals of the exact reconstruction."""
    geom = lightfield.geometry_of(manifest)
    first_pass = cam.pass_names[0]
    files = {(p["m"], p["n"]): p["file"] for p in manifest["positions"] if p["pass"] == first_pass}
    heads = truth_heads(cfg)
    sums = {k: ErrorSums() for k in ("exact", "approx", "clean", "pinhole")}
    r_sum = r_sq = 0.0
    r_count = 0
    # σ/|L̃| of every compared sample, float32: the median needs them all (one image per head)
    sigmas = np.empty((len(heads), cfg.height, cfg.width), np.float32)
    for k, (m, n) in enumerate(heads):  # head by head: progress, and Ctrl-C between heads
        # the head where the gantry put it (whole motor steps), as recorded in the data set
        x, y = exr.header(data / files[m, n]).attr("filtercam:head_mm", "doublevector")
        head = forward.Head(h=cfg.h, d=cfg.d, x=x, y=y)
        one = _single_head(geom, x, y)

        def light_field(images: npt.NDArray[np.float64]) -> npt.NDArray[np.float32]:
            lf = reconstruct(images[None, None], one, basis=cfg.basis, mode="exact", threads=1)
            head_values: npt.NDArray[np.float32] = lf.values[0, 0]
            return head_values

        t0 = time.perf_counter()
        # L̃ from its true coefficients (docs/theory.md §5: for the exact Ψ the coefficients are the pixel samples)
        truth = light_field(interruptible(forward.ground_truth, cam.scene, head, cam.dual, cam.sensor,
                                          order=RENDER["order"])).astype(np.float64)
        t1 = time.perf_counter()
        clean = light_field(interruptible(forward.irradiance, cam.scene, head, cam.dual, cam.sensor, **RENDER))
        pinhole = light_field(interruptible(forward.irradiance, cam.scene, head, forward.Filter.pinhole(),
                                            cam.sensor, **RENDER))
        times["ground truth"] += t1 - t0
        times["comparison renders"] += time.perf_counter() - t1
        values, variance = exact[m, n]
        sums["exact"].add(values, truth)
        sums["approx"].add(approx[m, n][0], truth)
        sums["clean"].add(clean, truth)
        sums["pinhole"].add(pinhole, truth)
        assert variance is not None
        sd = np.sqrt(variance.astype(np.float64))
        ok = np.isfinite(values) & (sd > 0)
        r = (values[ok] - truth[ok]) / sd[ok]
        r_sum, r_sq, r_count = r_sum + float(r.sum()), r_sq + float(np.sum(r * r)), r_count + r.size
        sigmas[k] = np.where(ok & (np.abs(truth) > 0), sd / np.abs(truth), np.nan)
        if progress is not None:
            progress("ground truth", k + 1, len(heads))
    mean = r_sum / r_count
    return {"exact": sums["exact"].relative, "approx": sums["approx"].relative, "clean": sums["clean"].relative,
            "pinhole": sums["pinhole"].relative, "sigma": float(np.nanmedian(sigmas)),
            "r_mean": mean, "r_var": r_sq / r_count - mean * mean, "heads": len(heads)}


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
    cam = seq.camera if seq.camera is not None else SimulatedCamera(sp)
    times = {"scan (wall)": t_scan, "forward model": cam.render_s, "HDR merge": seq.merge_s,
             "writing (EXR + journal)": seq.write_s, "reconstruction": 0.0, "ground truth": 0.0,
             "comparison renders": 0.0}
    manifest = dataset.read_manifest(data)
    g = manifest["geometry"]
    t0 = time.perf_counter()
    preview = lightfield.MosaicPreview(g["nx"], g["ny"], cfg.height, cfg.width)
    view = lightfield.ViewPreview(manifest, 0.0, 0.0, cfg.d)
    keep = truth_heads(cfg)
    exact = lightfield.write_lightfield(data / "lightfield_exact.exr", data, manifest, "exact", preview=preview,
                                        view=view, keep=keep)
    approx = lightfield.write_lightfield(data / "lightfield_approx.exr", data, manifest, "approx", keep=keep)
    preview.write(data / "preview_mosaic.png")
    view.write(data / "preview_view.png")
    times["reconstruction"] = time.perf_counter() - t0
    err = _compare(data, manifest, cfg, cam, exact, approx, progress, times)
    outputs = [f"{data.name}/lightfield_exact.exr", f"{data.name}/lightfield_approx.exr",
               f"{data.name}/preview_mosaic.png", f"{data.name}/preview_view.png", "summary.json"]
    summary = DemoSummary(
        positions=cfg.grid * cfg.grid, truth_positions=int(err["heads"]),
        sensor=f"{cfg.width}x{cfg.height} px, {cfg.pitch} mm, d = {cfg.d} mm", basis=cfg.basis,
        exact_error=err["exact"], approx_error=err["approx"], exact_error_noise_free=err["clean"],
        pinhole_error=err["pinhole"], median_relative_sigma=err["sigma"], residual_mean=err["r_mean"],
        residual_variance=err["r_var"], scan_seconds=t_scan, total_seconds=time.monotonic() - t_start,
        times_s={k: round(v, 2) for k, v in times.items()}, outputs=outputs)
    atomic_write_text(out_dir / "summary.json", json.dumps(asdict(summary), indent=2) + "\n")
    return summary


def summary_lines(s: DemoSummary) -> list[str]:
    """The human-readable report of a demo run."""
    return [
        f"scanned {s.positions} positions x 2 film passes ({s.sensor}, basis {s.basis}) in {s.scan_seconds:.1f} s",
        f"relative L2 error against the ground-truth projection L~ (light field at {s.truth_positions} of the "
        f"{s.positions} heads):",
        f"  exact reconstruction (Eq. 7), noise-free  {s.exact_error_noise_free:10.2e}",
        f"  exact reconstruction (Eq. 7), with noise  {s.exact_error:10.2e}"
        f"   (median propagated sigma {s.median_relative_sigma:.1e} of the signal)",
        f"  approximate (Eq. 11-12), with noise      {s.approx_error:10.2e}"
        "   (equal to the exact one at the nodes of an interpolating basis: docs/theory.md §6)",
        f"  pinhole cameras (point sampling)         {s.pinhole_error:10.2e}",
        f"normalised residuals (L - L~)/sigma of the exact reconstruction: mean {s.residual_mean:+.3f}, "
        f"variance {s.residual_variance:.3f}",
        "time: " + ", ".join(f"{k} {v:.1f} s" for k, v in s.times_s.items()),
        f"wrote {', '.join(s.outputs)} in {s.total_seconds:.1f} s",
    ]
