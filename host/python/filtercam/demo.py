# SPDX-License-Identifier: MIT
"""The README's main job: a simulated Setup-3 scan and its reconstruction, with no hardware.

The simulated gantry controller (the real firmware core, in-process) is configured, homed and driven over the grid
of filter positions; at each position it settles and fires the camera trigger. For every trigger the forward model
renders the image the bare sensor behind the dual filter records there, and a sensor model adds shot and read noise.
The scan is reconstructed exactly (paper Eq. 7) and approximately (Eq. 11–12) with the noise variance propagated,
and compared — together with a pinhole (point-sampled) scan of the same source — with the ground-truth projection L̃.
"""
from __future__ import annotations

import io
import json
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from filtercam.atomic import atomic_write_bytes, atomic_write_text
from filtercam.errors import InputError
from filtercam.gantry import Gantry
from filtercam.optics import bases, forward
from filtercam.optics.bases import BasisName
from filtercam.optics.reconstruct import LightField, ScanGeometry, reconstruct

AXIS_X, AXIS_Y = 0, 1
RENDER: dict[str, Any] = {"pixel": "average", "order": 4, "sub_order": 2}  # forward-model accuracy ~1e-3


@dataclass(frozen=True)
class SensorNoise:
    """A linear raw sensor: `full_well` electrons at the brightest pixel of the scan, Gaussian read noise."""

    full_well_e: float = 20000.0
    read_noise_e: float = 5.0


@dataclass(frozen=True)
class DemoConfig:
    """Geometry (mm) and choices of the demo scan; the defaults run in well under a minute."""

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

    def geometry(self) -> ScanGeometry:
        """The reconstruction geometry: head (0, 0) at the world origin of S, grid centred on the source."""
        x0 = -0.5 * (self.grid - 1) * self.h
        return ScanGeometry(h=self.h, d=self.d, pitch_x=self.pitch, pitch_y=self.pitch, x0=x0, y0=x0)


@dataclass(frozen=True)
class Capture:
    """One trigger: grid index, where the gantry says the head was, when the camera was triggered."""

    m: int
    n: int
    x_mm: float
    y_mm: float
    trigger_device_us: int
    trigger_host_us: int | None


def demo_scene(z: float) -> forward.Source:
    """A lamp with detail finer than the position spacing: a striped emitting panel (period 1.9 mm) and an LED."""
    stripes = np.tile(0.5 + 0.5 * np.sign(np.sin(np.arange(16) * 2 * np.pi / 3.0)), (2, 1))
    panel = forward.TexturedPanel(forward.Pose((0.0, 0.0, z)), width=10.0, height=6.0, texture=stripes, scale=200.0)
    led = forward.LED.from_flux(forward.Pose((2.0, -1.0, z - 5.0)), radius=0.5, exponent=3.0, flux_w=0.05)
    return panel + led


def demo_filter(basis: BasisName) -> forward.Filter:
    """The measurement filter Φ′: the compact dual of the basis (its mathematical normalisation, as simulated)."""
    dual, _ = bases.dual(basis, kind="compact", half_width=2.0, degree=1, refine=2)
    return forward.Filter.dual(dual)


def snake(grid: int) -> Iterator[tuple[int, int]]:
    """Boustrophedon order over the grid: the shortest travel, every row approached alternately."""
    for n in range(grid):
        for i in range(grid):
            yield (i if n % 2 == 0 else grid - 1 - i), n


def _configure(g: Gantry, travel_mm: float) -> None:
    for axis in (AXIS_X, AXIS_Y):
        g.configure_axis(axis, steps_per_mm=400, travel_mm=(1.0, travel_mm), max_velocity_mm_s=40,
                         max_accel_mm_s2=400, home_fast_mm_s=20, home_slow_mm_s=2, home_backoff_mm=1,
                         settle_us=20000, flags=8)  # 8: limit switches fitted


def _trigger_event(g: Gantry, timeout: float) -> tuple[int, int | None]:
    for ev in g.events(timeout=timeout):
        if ev.name == "TRIGGER_FIRED":
            return int(ev.device_us or 0), ev.host_us
        if ev.name == "FAULT":
            raise InputError(f"the simulated controller faulted during the scan: {ev.fields}")
    raise InputError("the simulated controller fired no camera trigger after a move")


def acquire(cfg: DemoConfig, on_capture: Callable[[Capture], None]) -> None:
    """Home the simulated gantry and visit every grid position with a settled, triggered move."""
    geom = cfg.geometry()
    with Gantry.open(transport="sim") as g:
        _configure(g, cfg.origin_mm * 2 + 10)
        g.home(axes=(AXIS_X, AXIS_Y))
        for m, n in snake(cfg.grid):
            target = {AXIS_X: cfg.origin_mm + geom.x0 + m * cfg.h, AXIS_Y: cfg.origin_mm + geom.y0 + n * cfg.h}
            done = g.move(target, trigger=True, trigger_width_us=1000)
            device_us, host_us = _trigger_event(g, timeout=5.0)
            pos = done["position_um"]
            on_capture(Capture(m, n, pos[AXIS_X] / 1000.0 - cfg.origin_mm, pos[AXIS_Y] / 1000.0 - cfg.origin_mm,
                               device_us, host_us))


def add_sensor_noise(images: npt.NDArray[np.float32], noise: SensorNoise, rng: np.random.Generator,
                     gain: float | None = None) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Shot (Poisson) and read noise at `gain` electrons per image unit (None: the gain that puts the brightest
    pixel of `images` at the full well); returns the noisy images and their per-pixel variance (what the HDR stage
    reports for a real sensor), in image units.

    A signed dual filter is measured as two non-negative passes (docs/masks.md); the simulation records the signed
    value directly, so its shot noise is drawn on |E| — the lower bound of the two-pass variance."""
    magnitude = np.abs(images).astype(np.float64)
    if gain is None:
        peak = float(np.max(magnitude))
        if not peak > 0:
            raise InputError("the simulated scan recorded no light")
        gain = noise.full_well_e / peak  # electrons per image unit
    electrons = rng.poisson(magnitude * gain) + rng.normal(0.0, noise.read_noise_e, images.shape)
    noisy = (np.sign(images) * electrons / gain).astype(np.float32)
    variance = ((magnitude * gain + noise.read_noise_e**2) / gain**2).astype(np.float32)
    return noisy, variance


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


def _save_lightfield(path: Path, lf: LightField, truth: npt.NDArray[np.float64], cfg: DemoConfig) -> None:
    buf = io.BytesIO()
    np.savez_compressed(buf, values=lf.values, variance=lf.variance if lf.variance is not None else np.empty(0),
                        ground_truth=truth.astype(np.float32), positions_x=lf.positions_x,
                        positions_y=lf.positions_y, directions_a=lf.directions_a, directions_b=lf.directions_b,
                        meta=json.dumps({"mode": lf.mode, "basis": lf.basis, "sensor_basis": lf.sensor_basis,
                                         "d_mm": lf.d, "h_mm": cfg.h, "convention": "docs/theory.md",
                                         "layout": "values[P, Q, j, i] = L(x_P, y_Q, a_i, b_j), W/(m^2 sr)"}))
    atomic_write_bytes(path, buf.getvalue())


def run_demo(out_dir: Path, cfg: DemoConfig = DemoConfig(), progress: Callable[[int, int], None] | None = None
             ) -> DemoSummary:
    """Scan, reconstruct, compare; write lightfield_exact.npz, lightfield_approx.npz and summary.json."""
    if not out_dir.is_dir():
        raise InputError(f"output directory does not exist: {out_dir} (create it first)")
    if cfg.grid < 3:
        raise InputError(f"the grid needs at least 3 positions per axis, not {cfg.grid}")
    t_start = time.monotonic()
    geom = cfg.geometry()
    scene = demo_scene(cfg.source_z)
    measuring = demo_filter(cfg.basis)
    sensor = forward.Sensor(cfg.width, cfg.height, cfg.pitch)
    shape = (cfg.grid, cfg.grid, cfg.height, cfg.width)
    clean = np.zeros(shape, np.float32)
    pinhole = np.zeros(shape, np.float32)
    total = cfg.grid * cfg.grid
    done = 0

    def on_capture(c: Capture) -> None:
        nonlocal done
        # The gantry lands on whole steps: render where it says the head is, not where it was asked to go.
        head = forward.Head(h=cfg.h, d=cfg.d, x=c.x_mm, y=c.y_mm)
        clean[c.m, c.n] = forward.irradiance(scene, head, measuring, sensor, **RENDER)
        pinhole[c.m, c.n] = forward.irradiance(scene, head, forward.Filter.pinhole(), sensor, **RENDER)
        done += 1
        if progress is not None:
            progress(done, total)

    acquire(cfg, on_capture)
    t_scan = time.monotonic() - t_start
    noisy, variance = add_sensor_noise(clean, cfg.noise, np.random.default_rng(cfg.seed))
    # L̃ from its true coefficients (docs/theory.md §5: for the exact Ψ the coefficients are the pixel samples)
    coefficients = forward.ground_truth_scan(scene, geom, cfg.grid, cfg.grid, measuring, sensor, order=RENDER["order"])
    truth = reconstruct(coefficients, geom, basis=cfg.basis, mode="exact").values.astype(np.float64)

    exact = reconstruct(noisy, geom, basis=cfg.basis, mode="exact", variance=variance)
    approx = reconstruct(noisy, geom, basis=cfg.basis, mode="approx")
    exact_clean = reconstruct(clean, geom, basis=cfg.basis, mode="exact")
    pin = reconstruct(pinhole, geom, basis=cfg.basis, mode="exact")

    sigma = np.sqrt(exact.variance) / np.abs(truth) if exact.variance is not None else np.array([np.nan])
    outputs = ["lightfield_exact.npz", "lightfield_approx.npz", "summary.json"]
    _save_lightfield(out_dir / outputs[0], exact, truth, cfg)
    _save_lightfield(out_dir / outputs[1], approx, truth, cfg)
    summary = DemoSummary(
        positions=total, sensor=f"{cfg.width}x{cfg.height} px, {cfg.pitch} mm, d = {cfg.d} mm",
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
