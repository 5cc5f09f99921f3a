# SPDX-License-Identifier: MIT
"""The simulated camera behind the simulated filter: what the bare sensor records at a head position in each film
pass, rendered by the forward model with shot and read noise (the demo's scene and dual filter).

Offset split (docs/masks.md): Φ′⊗Φ′ = (Φ′⊗Φ′ + c·χ) − c·χ, c = −min Φ′⊗Φ′, χ the support's indicator (an open
square, so both films are sums of separable filters and the forward model renders them by linearity):
  film "offset": T = κ(Φ′⊗Φ′ + cχ), reading E_offset = κ(h²·E_dual + c·E_open), weight 1/κ, sign +1;
  film "open":   T = χ,               reading E_open,                           weight c,   sign −1;
and E_mn = (1/h²)·Σ_p σ_p w_p E_p. The noise of a reading is drawn from a generator seeded by (seed, pass, m, n):
a position measured again (after a resume) gives the same bits."""
from __future__ import annotations

import hashlib
import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics import bases, forward
from filtercam.optics.bases import BasisName
from filtercam.scan.plan import ScanPlan

if TYPE_CHECKING:
    from filtercam._core import Filter1D
else:
    Filter1D = Any

RENDER: dict[str, Any] = {"pixel": "average", "order": 4, "sub_order": 2}  # forward-model accuracy ~1e-3


@dataclass(frozen=True)
class SensorNoise:
    """A linear raw sensor: `full_well` electrons at the brightest pixel of the scan, Gaussian read noise."""

    full_well_e: float = 20000.0
    read_noise_e: float = 5.0


STRIPE_PERIOD_MM = 1.9  # finer than the demo's spacing h = 2 mm: pinhole cameras alias it


def demo_scene(z: float) -> forward.Source:
    """A lamp with detail finer than the position spacing: a panel of five emitting stripes 0.95 mm wide with period
    1.9 mm, 6 mm long (Lambertian rectangles, which the fast forward model renders at 640 x 480 px in about a
    second: bench/optics/bench_forward.py), and an LED in front of it."""
    panel: forward.Source = forward.SourceSum(tuple(
        (1.0, forward.LambertianRect(forward.Pose((k * STRIPE_PERIOD_MM, 0.0, z)), 0.5 * STRIPE_PERIOD_MM, 6.0,
                                     200.0)) for k in range(-2, 3)))
    led = forward.LED.from_flux(forward.Pose((2.0, -1.0, z - 5.0)), radius=0.5, exponent=3.0, flux_w=0.05)
    return panel + led


def demo_filter(basis: BasisName) -> forward.Filter:
    """The measurement filter Φ′: the compact dual of the basis (its mathematical normalisation, as simulated)."""
    dual, _ = bases.dual(basis, kind="compact", half_width=2.0, degree=1, refine=2)
    return forward.Filter.dual(dual)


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


@dataclass(frozen=True)
class PassInfo:
    name: str
    sign: int
    weight: float
    scale: float  # κ of the film


def offset_split(profile: Filter1D) -> tuple[float, float]:
    """(c, κ) of the offset split of Φ′⊗Φ′ for a 1D dual profile (extremes on its knots and a dense sampling)."""
    knots = np.asarray(profile.breakpoints(), dtype=np.float64)
    xs = np.unique(np.concatenate([knots, np.linspace(knots[0], knots[-1], 64 * len(knots))]))
    v = np.asarray(profile.eval(xs), dtype=np.float64)
    prod = np.outer(v, v)
    c = float(max(0.0, -prod.min()))
    kappa = 1.0 / float((prod + c).max())
    return c, kappa


def film_passes(basis: str) -> dict[str, PassInfo]:
    """The films of the basis's compact dual (the offset split; "positive" for a non-negative dual): their signs,
    combination weights and transmission scales — what `filtercam filters design` prints for that basis."""
    profile = demo_filter(basis).profile  # type: ignore[arg-type]
    assert profile is not None
    c, kappa = offset_split(profile)
    return {"offset": PassInfo("offset", +1, 1.0 / kappa, kappa), "open": PassInfo("open", -1, c, 1.0),
            "positive": PassInfo("positive", +1, 1.0, 1.0)}


class SimulatedCamera:
    """The simulated scene and sensor of a scan: `sensor_uri` opens the C simulated camera (an ideal linear sensor:
    no PRNU or defects, dark current scan.dark_current_e_s (default none); shot and read noise, 16-bit ADC), whose
    frames `render_hook` renders (noise-free, the separable forward model) for the film in place. `gain` (electrons
    per W/m² at the bracket's longest exposure) is fixed for the whole scan; `merged_to_wm2` turns a merged
    irradiance (e⁻/s) back into W/m²."""

    def __init__(self, sp: ScanPlan) -> None:
        f, s = sp.plan.filter, sp.plan.sensor
        if f.basis not in ("hat", "bell", "bspline2", "bspline3", "box"):
            raise InputError(f"the simulator cannot render basis {f.basis!r}")
        self.h, self.d = f.spacing_mm, f.distance_mm
        self.scene = demo_scene(sp.plan.source.distance_mm)
        self.dual = demo_filter(f.basis)  # type: ignore[arg-type]
        profile = self.dual.profile
        assert profile is not None
        knots = np.asarray(profile.breakpoints())
        self.open = forward.Filter.open(float(knots[-1] - knots[0]) * self.h, self.h)
        self.sensor = forward.Sensor(s.width_px, s.height_px, s.pitch_x_um * 1e-3, s.pitch_y_um * 1e-3)
        self.c, self.kappa = offset_split(profile)
        self.noise = SensorNoise(sp.scan.full_well_e, sp.scan.read_noise_e)
        self.seed = sp.scan.seed
        self.pass_names = sp.passes
        self.passes = film_passes(f.basis)
        centre = [self.clean(p, 0.0, 0.0) for p in sp.passes]
        peak = max(float(np.max(np.abs(e))) for e in centre)
        if not peak > 0:
            raise InputError("the simulated source sends no light through the filter at the grid centre")
        self.gain = 0.5 * self.noise.full_well_e / peak  # headroom: other positions see more light
        self.t_ref_s = max(sp.plan.exposure.times_us) * 1e-6
        self.merged_to_wm2 = self.t_ref_s / self.gain
        pitch_um = math.sqrt(s.pitch_x_um * s.pitch_y_um)  # the C sensor's pixels are square: the same area
        dn_per_e = min(1.0, 60000.0 / self.noise.full_well_e)  # the full well inside the 16-bit ADC
        self.sensor_uri = (f"sim:?width={s.width_px}&height={s.height_px}&pitch_um={pitch_um:.17g}&qe=1"
                           f"&full_well={self.noise.full_well_e:.17g}&read_noise={self.noise.read_noise_e:.17g}"
                           f"&k={dn_per_e:.17g}&bits=16&prnu=0&dsnu=0&dark={sp.scan.dark_current_e_s:.17g}&hot=0&dead=0"
                           f"&seed={self.seed}")
        line = sp.scan.sim_trigger_input  # with the host GPIO trigger: the line the camera follows (docs/camera.md)
        if line is not None:
            self.sensor_uri += f"&gpio_chip={line.chip}&gpio_line={line.line}"
        self.film = self.pass_names[0]  # the film in the head (the sequencer's film change sets it)
        self.render_s = 0.0  # time spent in the forward model (the demo reports it)
        self._cache: tuple[tuple[str, float, float], npt.NDArray[np.float64]] | None = None

    def _render(self, flt: forward.Filter, x: float, y: float) -> npt.NDArray[np.float64]:
        head = forward.Head(h=self.h, d=self.d, x=x, y=y)
        return np.asarray(forward.irradiance(self.scene, head, flt, self.sensor, **RENDER), dtype=np.float64)

    def clean(self, pass_name: str, x: float, y: float) -> npt.NDArray[np.float64]:
        """The noise-free reading (W/m²) of one film at the filter centre (x, y)."""
        if pass_name == "open":
            return self._render(self.open, x, y)
        dual = self._render(self.dual, x, y) * self.h**2
        if pass_name == "positive":  # a non-negative dual (box): the film is Φ′ itself
            return dual
        return self.kappa * (dual + self.c * self._render(self.open, x, y))

    def render_hook(self, origin_mm: tuple[float, float], electrons_per_wm2: float
                    ) -> Callable[[float, float, float], tuple[npt.NDArray[np.float64], int]]:
        """The C camera's render hook: (gantry x, y in mm, exposure µs) → (the film's noise-free irradiance, scaled
        so that the sensor collects `gain` electrons per W/m² at the longest exposure; the noise index). The image
        is rendered once per head position and film (a bracket reuses it); the noise index is a key of (seed,
        film, head position in µm, exposure), so a frame measured again after a resume gets the same noise."""
        to_sensor = self.gain / (electrons_per_wm2 * self.t_ref_s)

        def render(x_mm: float, y_mm: float, exposure_us: float) -> tuple[npt.NDArray[np.float64], int]:
            x, y = x_mm - origin_mm[0], y_mm - origin_mm[1]
            where = (self.film, x, y)
            if self._cache is None or self._cache[0] != where:
                t0 = time.perf_counter()
                self._cache = (where, self.clean(self.film, x, y) * to_sensor)
                self.render_s += time.perf_counter() - t0
            key = hashlib.blake2b(repr((self.seed, self.film, round(x * 1000), round(y * 1000),
                                        round(exposure_us))).encode(), digest_size=7).digest()
            return self._cache[1], int.from_bytes(key, "little")

        return render

    def dark_hook(self) -> Callable[[float, float, float], tuple[npt.NDArray[np.float64], int]]:
        """The render hook while the light source is off: no light; the noise index is a key of (seed, the frame's
        number in the dark step), so dark frames taken again after an interruption are the same."""
        dark = np.zeros((self.sensor.height, self.sensor.width))
        frames = itertools.count()

        def render(x_mm: float, y_mm: float, exposure_us: float) -> tuple[npt.NDArray[np.float64], int]:
            key = hashlib.blake2b(repr((self.seed, "dark", next(frames))).encode(), digest_size=7).digest()
            return dark, int.from_bytes(key, "little")

        return render
