# SPDX-License-Identifier: MIT
"""The light-field error a head's build tolerances cause, to first order, for a plan's basis, dual, h and d
(docs/calibration.md §7).

Four tolerances: the filter–sensor distance d (the reconstruction labels a ray s/d that truly has slope s/(d+δd) and
divides by the wrong geometric term G), the film's offset over the sensor and its rotation (the film Φ̃′ is the
design displaced, so its Gram kernel A (§2.1) is no longer δ), and the printed transmission (a dot gain whose peak
transmission error is the tolerance, and a clear film transmitting 1 − tolerance: again Gram defects). Each is
evaluated on a small REFERENCE SCENE that scales with h and d (reference_scene): the figures are relative to that
scene's light field, not to the user's source.

Example::

    scene = reference_scene("hat", "compact", (-1.75, 1.75), h=1.0, d=20.0)
    for row in predict(scene, Tolerances(d_mm=0.1, offset_mm=0.02, rotation_rad=2e-3, transmission=0.03)):
        print(row.parameter, row.tolerance, row.relative_error)
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics import forward, masks
from filtercam.optics.bases import BasisName
from filtercam.optics.dual_filters import resolve_dual
from filtercam.optics.imperfect import Film, PrintDefects, design_film, printed_filter
from filtercam.optics.measured_filter import GramKernel, film_gram, mix
from filtercam.optics.reconstruct import ScanGeometry, reconstruct

FloatArray = npt.NDArray[np.float64]

PIXELS_PER_SPACING = 2  # the reference sensor: pitch h/2
FILM_PIXELS_PER_SPACING = 4  # the reference film: design pixel h/4 ...
FILM_PIXELS_MIN = 8  # ... or finer, so that the film has the 8 pixels design_masks needs (the box: h/8)
BAND = 4  # evaluated directions: the BAND × BAND pixels of the centre head at least K·q from its sensor's edge
REACH_LIMIT = 6  # the reference grid is (2K+1)² heads: wider duals (the exact ones) would take minutes
SLOPE_STEP = 1e-4  # central-difference step of the reference radiance in slope (the texture is smooth on 1e-2)


@dataclass(frozen=True)
class Tolerances:
    """Build tolerances (None: not asked): d (mm), film offset (mm), film rotation (rad), printed transmission
    (peak error as a fraction of full transmission)."""

    d_mm: float | None = None
    offset_mm: float | None = None
    rotation_rad: float | None = None
    transmission: float | None = None

    def given(self) -> bool:
        return any(v is not None for v in (self.d_mm, self.offset_mm, self.rotation_rad, self.transmission))


def check_tolerances(tol: Tolerances, h: float, d: float) -> None:
    """InputError naming the option unless every given tolerance is a small positive number (first order)."""
    limits = (("--tol-d", tol.d_mm, 0.1 * d, f"a tenth of d ({0.1 * d:g} mm)", 1.0, "mm"),
              ("--tol-offset", tol.offset_mm, h, f"the spacing h ({h:g} mm)", 1.0, "mm"),
              ("--tol-rotation", tol.rotation_rad, 0.1, "100 mrad", 1e3, "mrad"),
              ("--tol-transmission", tol.transmission, 0.25, "0.25 (a dot gain beyond is not a print)", 1.0, ""))
    for option, value, limit, what, unit_scale, unit in limits:
        if value is None:
            continue
        shown = f"{value * unit_scale:g}{(' ' + unit) if unit else ''}"
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{option} must be a positive finite number, got {shown}")
        if value >= limit:
            raise InputError(f"{option} {shown} is not a small tolerance: the first-order prediction needs it "
                             f"below {what}")


@dataclass(frozen=True)
class ReferenceScene:
    """The scene the tolerances are evaluated on: a Gaussian-textured panel (width and distance 2d, texture σ 0.22 of
    its width, centred at (0.4h, −0.3h)) seen by (2K+1)² heads of the plan's film (design pixel h/4) with a sensor of
    pitch h/2 and 2Kq + BAND pixels; the light field is compared at the centre head's BAND × BAND middle
    directions, where every neighbour it needs is in the grid (K: the designed Gram kernel's reach)."""

    basis: BasisName
    masks: masks.MaskSet
    film: Film
    gram: GramKernel
    source: forward.TexturedPanel
    geometry: ScanGeometry
    sensor: forward.Sensor
    heads: int

    @property
    def evaluated(self) -> tuple[int, slice]:
        """The centre head's index (both axes) and the evaluated pixel rows = columns."""
        lo = self.gram.reach * PIXELS_PER_SPACING
        return self.heads // 2, slice(lo, lo + BAND)

    def slopes(self) -> FloatArray:
        """The slopes of the sensor's pixel centres (the same along both axes: the sensor is square)."""
        n, g = self.sensor.width, self.geometry
        return (np.arange(n) + 0.5 - 0.5 * n) * g.pitch_x / g.d

    def radiance(self, da: float = 0.0, db: float = 0.0) -> FloatArray:
        """The true light field L[m, n, row, col] at every head's rays (slopes offset by da, db)."""
        g, a = self.geometry, self.slopes()
        x = g.x0 + np.arange(self.heads) * g.h
        y = g.y0 + np.arange(self.heads) * g.h
        return self.source.radiance(x[:, None, None, None], y[None, :, None, None], a[None, None, None, :] + da,
                                    a[None, None, :, None] + db)

    def at_evaluated(self, lf: FloatArray) -> FloatArray:
        c, band = self.evaluated
        return np.asarray(lf[c, c, band, band], dtype=np.float64)

    def relative(self, delta_lf: FloatArray) -> float:
        """rms of a light-field change over the evaluated rays, relative to the rms of the true light field there."""
        truth = self.at_evaluated(self.radiance())
        return float(np.sqrt(np.mean(self.at_evaluated(delta_lf) ** 2)) / np.sqrt(np.mean(truth**2)))


def reference_scene(basis: BasisName, dual: str, dual_support: tuple[float, float], h: float,
                    d: float) -> ReferenceScene:
    """The reference scene of a plan's filter (basis, dual and its support in units of h, spacing h, distance d)."""
    width = dual_support[1] - dual_support[0]
    if basis == "box":  # the box is its own dual (the compact design of it is the exact one)
        dual = "exact"
    df = resolve_dual(basis, dual, width if dual == "compact" else None)
    per_h = max(FILM_PIXELS_PER_SPACING, math.ceil(FILM_PIXELS_MIN / (df.support[1] - df.support[0])))
    ms = masks.design_masks(df.phi, df.support, basis=basis, dual=df.label, spacing_mm=h, pixel_mm=h / per_h,
                            split="posneg", breakpoints=df.breakpoints)
    film = design_film(ms)
    gram = film_gram(film, basis)
    if gram.reach > REACH_LIMIT:
        raise InputError(f"the sensitivity is evaluated for filters reaching at most {REACH_LIMIT} h beside the "
                         f"basis; the {dual} dual of the {basis} reaches {gram.reach} h: plan it with --dual compact")
    heads = 2 * gram.reach + 1
    pitch = h / PIXELS_PER_SPACING
    pixels = 2 * gram.reach * PIXELS_PER_SPACING + BAND
    u = (np.arange(64) + 0.5) / 64 - 0.5
    texture = np.exp(-(u[None, :] ** 2 + u[:, None] ** 2) / (2 * 0.22**2))
    source = forward.TexturedPanel(forward.Pose((0.4 * h, -0.3 * h, 2.0 * d)), 2.0 * d, 2.0 * d, texture,
                                   scale=100.0, interp="linear")
    geometry = ScanGeometry(h=h, d=d, pitch_x=pitch, pitch_y=pitch, x0=-gram.reach * h, y0=-gram.reach * h)
    return ReferenceScene(basis, ms, film, gram, source, geometry, forward.Sensor(pixels, pixels, pitch), heads)


@dataclass(frozen=True)
class Prediction:
    """One row of the table: the parameter, its tolerance (in `unit`) and the predicted relative light-field error."""

    parameter: str
    tolerance: float
    unit: str
    relative_error: float


def d_error(scene: ReferenceScene, delta_d: float) -> FloatArray:
    """First-order change of the reconstructed light field when the true d is d + δd and the reconstruction assumes
    d: δL = −(δd/d)·[2(1 − |a|²)/(1 + |a|²)·L + a·∇_a L] (docs/calibration.md §7.1)."""
    a = scene.slopes()
    aa, bb = a[None, None, None, :], a[None, None, :, None]
    r2 = aa**2 + bb**2
    lf = scene.radiance()
    grad_a = (scene.radiance(da=SLOPE_STEP) - scene.radiance(da=-SLOPE_STEP)) / (2 * SLOPE_STEP)
    grad_b = (scene.radiance(db=SLOPE_STEP) - scene.radiance(db=-SLOPE_STEP)) / (2 * SLOPE_STEP)
    eps = delta_d / scene.geometry.d
    return np.asarray(-eps * (2.0 * (1.0 - r2) / (1.0 + r2) * lf + aa * grad_a + bb * grad_b), dtype=np.float64)


def ideal_images(scene: ReferenceScene) -> FloatArray:
    """The images the ideal heads record of the reference scene, to the order the prediction needs: the light field
    at each pixel's central ray times the geometric term the reconstruction divides by (1 / reconstruct(1))."""
    ones = np.ones((scene.heads, scene.heads, scene.sensor.height, scene.sensor.width))
    inverse_g = reconstruct(ones, scene.geometry, basis=scene.basis, edge="zero").values.astype(np.float64)
    c = scene.heads // 2  # the centre head's 1/G has every neighbour; it is the same at every head
    return np.asarray(scene.radiance() / inverse_g[c, c][None, None], dtype=np.float64)


def film_error(scene: ReferenceScene, film: Film, images: FloatArray) -> FloatArray:
    """The change of the reconstructed light field when the head has `film` instead of the design: the ideal images
    mixed by the Gram defect δA = A(film) − A(design) (§2.1, exact: the images are linear in the film), then
    reconstructed as if ideal."""
    gram = film_gram(film, scene.basis)
    defect = GramKernel(gram.kernel - scene.gram.kernel, scene.gram.half, scene.basis)
    delta_e = mix(images, scene.geometry, defect)
    return np.asarray(reconstruct(delta_e, scene.geometry, basis=scene.basis).values, dtype=np.float64)


def perturbed_film(scene: ReferenceScene, defects: PrintDefects) -> Film:
    """The plan's film printed (every pass) with `defects`."""
    return printed_filter(scene.masks, [defects] * len(scene.masks.passes))


def tolerance_defects(tol: Tolerances) -> list[tuple[str, float, str, PrintDefects]]:
    """The film tolerances as print defects: offset along x, rotation counter-clockwise, transmission twice: as the
    dot gain whose peak transmission error (at 50 % tone) is the tolerance, and as a clear film that transmits
    1 − tolerance (every tone scaled)."""
    rows = []
    if tol.offset_mm is not None:
        rows.append(("filter offset", tol.offset_mm, "mm", PrintDefects(shift_mm=(tol.offset_mm, 0.0))))
    if tol.rotation_rad is not None:
        rows.append(("filter rotation", 1e3 * tol.rotation_rad, "mrad", PrintDefects(rotation=tol.rotation_rad)))
    if tol.transmission is not None:  # a mid-tone error (no effect on clear or opaque film) and a level error
        rows.append(("transm. tone", tol.transmission, "", PrintDefects(dot_gain=tol.transmission)))
        rows.append(("transm. level", tol.transmission, "", PrintDefects(t_clear=1.0 - tol.transmission)))
    return rows


COMBINED = ("combined indep.", "combined worst")


def _combined(parameters: dict[str, tuple[float, FloatArray]], scene: ReferenceScene) -> list[Prediction]:
    """Several tolerances at once (docs/calibration.md §7.5): the first-order errors δL_i add, so for independent
    zero-mean errors whose standard deviations are the tolerances the expected rms is the quadrature sum √Σ e_i²
    (the cross terms ⟨δL_i, δL_j⟩ average out), and the worst case with every |error| ≤ its tolerance is the
    largest ‖Σ s_i δL_i‖ over the signs s_i = ±1 (a convex function peaks at a vertex of the box)."""
    if len(parameters) < 2:
        return []
    errors = [e for e, _ in parameters.values()]
    fields = [f for _, f in parameters.values()]
    worst = max(scene.relative(fields[0] + sum(s * f for s, f in zip(signs, fields[1:])))
                for signs in itertools.product((1.0, -1.0), repeat=len(fields) - 1))
    return [Prediction(COMBINED[0], float(len(parameters)), "tol", math.sqrt(sum(e**2 for e in errors))),
            Prediction(COMBINED[1], float(len(parameters)), "tol", worst)]


def predict(scene: ReferenceScene, tol: Tolerances) -> list[Prediction]:
    """The predicted relative light-field error of each given tolerance on the reference scene and, when several
    are given, of all of them together (independent and worst case; the transmission enters with the worse of its
    two models)."""
    rows = []
    parameters: dict[str, tuple[float, FloatArray]] = {}  # per tolerance: its error and its field δL
    if tol.d_mm is not None:
        delta = d_error(scene, tol.d_mm)
        rows.append(Prediction("distance d", tol.d_mm, "mm", scene.relative(delta)))
        parameters["d"] = (rows[-1].relative_error, delta)
    film_rows = tolerance_defects(tol)
    if film_rows:
        images = ideal_images(scene)
        for name, value, unit, defects in film_rows:
            delta = film_error(scene, perturbed_film(scene, defects), images)
            rows.append(Prediction(name, value, unit, scene.relative(delta)))
            key = "transmission" if name.startswith("transm.") else name
            if key not in parameters or parameters[key][0] < rows[-1].relative_error:
                parameters[key] = (rows[-1].relative_error, delta)
    return rows + _combined(parameters, scene)
