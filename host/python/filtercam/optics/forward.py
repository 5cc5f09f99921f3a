# SPDX-License-Identifier: MIT
"""The Setup-3 forward model: light sources, sensor irradiance behind a filter, ground-truth projection L̃.

Sources are immutable values that compose linearly — ``disk + 0.5 * panel - led`` is a :class:`SourceSum` (an
incoherent superposition without mutual occlusion). World frame (docs/theory.md): S is z = 0, sources lie in
z > 0, lengths in mm, radiance in W·m⁻²·sr⁻¹. The integration method and its accuracy: docs/forward-model.md.

Example::

    from filtercam.optics import bases, forward
    disk = forward.LambertianDisk(forward.Pose((0.0, 0.0, 50.0)), radius=5.0, exitance=1000.0)
    dual, _ = bases.dual("hat")
    img = forward.irradiance(disk, forward.Head(h=4.0, d=30.0), forward.Filter.dual(dual),
                             forward.Sensor(64, 48, 0.05), pixel="average")

The work is done by the C library (GIL released, multithreaded), except for emitters parallel to S, which take the
separable route of :mod:`filtercam.optics.separable` (numpy; docs/forward-model.md §8); sensor images are float64
arrays of shape (height, width) — row index ↔ t, column index ↔ s — or (nx, ny, height, width) for a scan, the
input layout of :func:`filtercam.optics.reconstruct.reconstruct`.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics import separable

if TYPE_CHECKING:
    from filtercam._core import Filter1D
    from filtercam.optics.reconstruct import ScanGeometry
else:
    Filter1D = Any
    ScanGeometry = Any

Interp = Literal["nearest", "linear"]
PixelMode = Literal["centre", "average"]
Scaling = Literal["dual", "transmission", "pinhole"]
GroundTruthMode = Literal["exact", "approx"]
Vec3 = tuple[float, float, float]

# (kind, parameters, data array or None, interpolation 0/1) — the form the C binding takes
_Leaf = tuple[str, list[float], "npt.NDArray[np.float64] | None", int]


def _core() -> Any:
    from filtercam import _core as core

    return core


def _vec3(v: Any, name: str) -> Vec3:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be three finite numbers, not {v!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


def _interp(name: str) -> int:
    if name not in ("nearest", "linear"):
        raise InputError(f"interpolation must be 'nearest' or 'linear', not {name!r}")
    return 1 if name == "linear" else 0


@dataclass(frozen=True)
class Pose:
    """Placement of a planar emitter: centre (mm, z > 0), emitting normal ((0, 0, −1) faces S), and the rotation
    (rad) of its local axes about the normal (unrotated and facing −z: e1 = +x, e2 = +y)."""

    centre: Vec3
    normal: Vec3 = (0.0, 0.0, -1.0)
    rotation: float = 0.0

    def params(self) -> list[float]:
        """centre, normal, rotation as 7 numbers."""
        return [*_vec3(self.centre, "centre"), *_vec3(self.normal, "normal"), float(self.rotation)]


class Source:
    """A light source; combine with ``+``, ``-`` and scalar ``*`` into a :class:`SourceSum`."""

    def terms(self) -> list[tuple[float, Source]]:
        """The weighted leaf sources of this source."""
        return [(1.0, self)]

    def _leaf(self) -> _Leaf:
        raise NotImplementedError

    def __add__(self, other: object) -> SourceSum:
        if isinstance(other, (int, float)) and other == 0:  # so that sum([...]) works
            return SourceSum(tuple(self.terms()))
        if not isinstance(other, Source):
            return NotImplemented
        return SourceSum(tuple(self.terms() + other.terms()))

    def __radd__(self, other: object) -> SourceSum:
        return self.__add__(other)

    def __mul__(self, k: object) -> SourceSum:
        if not isinstance(k, (int, float)) or not math.isfinite(k):
            return NotImplemented
        return SourceSum(tuple((float(k) * w, s) for w, s in self.terms()))

    __rmul__ = __mul__

    def __neg__(self) -> SourceSum:
        return self * -1.0

    def __sub__(self, other: object) -> SourceSum:
        if not isinstance(other, Source):
            return NotImplemented
        return self + (-other)

    def flat(self) -> tuple[list[_Leaf], list[float]]:
        """The leaves and weights as passed to the C library."""
        leaves, weights = [], []
        for w, s in self.terms():
            leaves.append(s._leaf())
            weights.append(w)
        return leaves, weights

    def radiance(self, x: npt.ArrayLike, y: npt.ArrayLike, a: npt.ArrayLike,
                 b: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Radiance (W·m⁻²·sr⁻¹) of the rays crossing S at (x, y) with slopes (a, b) (broadcast; point sources
        contribute 0 — their radiance is a delta)."""
        bx, by, ba, bb = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, a, b)))
        rays = np.ascontiguousarray(np.stack([bx.ravel(), by.ravel(), ba.ravel(), bb.ravel()], axis=1))
        leaves, weights = self.flat()
        return np.asarray(_core().source_radiance(leaves, weights, rays)).reshape(bx.shape)

    def flux(self) -> Flux:
        """Total emitted flux and the flux crossing S (W)."""
        leaves, weights = self.flat()
        total, through = _core().source_flux(leaves, weights)
        return Flux(float(total), float(through))


@dataclass(frozen=True)
class Flux:
    """Flux of a source in W: all it emits, and the part crossing S toward −z."""

    total_w: float
    through_s_w: float


@dataclass(frozen=True)
class PointSource(Source):
    """Isotropic point source at `position` (mm, z > 0) of intensity `intensity` W/sr."""

    position: Vec3
    intensity: float

    def _leaf(self) -> _Leaf:
        return ("point", [*_vec3(self.position, "position"), float(self.intensity)], None, 0)


@dataclass(frozen=True)
class LambertianDisk(Source):
    """Lambertian disk of radius `radius` mm and exitance `exitance` W/m² (radiance exitance/π on its front)."""

    pose: Pose
    radius: float
    exitance: float

    def _leaf(self) -> _Leaf:
        return ("disk", [*self.pose.params(), float(self.radius), float(self.exitance)], None, 0)


@dataclass(frozen=True)
class LambertianRect(Source):
    """Lambertian rectangle `width` × `height` mm along the pose's e1 × e2, exitance W/m²."""

    pose: Pose
    width: float
    height: float
    exitance: float

    def _leaf(self) -> _Leaf:
        return ("rect", [*self.pose.params(), float(self.width), float(self.height), float(self.exitance)], None, 0)


@dataclass(frozen=True, eq=False)
class TexturedPanel(Source):
    """Rectangle `width` × `height` mm whose radiance is ``scale·texture(α, β)``: texture[row, col] (row ∥ e2,
    col ∥ e1, texel (0, 0) at the (−α, −β) corner), 'nearest' (box) or 'linear' (bilinear between texel centres)."""

    pose: Pose
    width: float
    height: float
    texture: npt.NDArray[np.float64] = field(repr=False)
    scale: float = 1.0
    interp: Interp = "nearest"

    def _leaf(self) -> _Leaf:
        tex = np.ascontiguousarray(self.texture, dtype=np.float64)
        if tex.ndim != 2:
            raise InputError(f"texture must be 2-D (rows, cols), not shape {tex.shape}")
        p = [*self.pose.params(), float(self.width), float(self.height), float(self.scale)]
        return ("panel", p, tex, _interp(self.interp))


@dataclass(frozen=True)
class LED(Source):
    """Small disk of radius `radius` mm with radiance ∝ cos^(n−1)θ′, so that its intensity is I0·cosⁿθ′;
    normalised by the AXIAL intensity I0 = `axial_intensity` W/sr (see :meth:`from_flux`)."""

    pose: Pose
    radius: float
    exponent: float
    axial_intensity: float

    @classmethod
    def from_flux(cls, pose: Pose, radius: float, exponent: float, flux_w: float) -> LED:
        """The LED of total flux `flux_w` W: I0 = flux·(n + 1)/(2π)."""
        return cls(pose, radius, exponent, flux_w * (exponent + 1.0) / (2.0 * math.pi))

    def _leaf(self) -> _Leaf:
        p = [*self.pose.params(), float(self.radius), float(self.exponent), float(self.axial_intensity)]
        return ("led", p, None, 0)


@dataclass(frozen=True, eq=False)
class SampledLightField(Source):
    """Radiance samples data[ix, iy, ib, ia] at (x, y, a, b) = origin + index·step (x, y in mm on S; a, b slopes),
    interpolated ('nearest' or 'linear' = quadrilinear), zero outside the sampled box — the layout of
    :attr:`filtercam.optics.reconstruct.LightField.values`."""

    data: npt.NDArray[np.float64] = field(repr=False)
    origin: tuple[float, float, float, float]
    step: tuple[float, float, float, float]
    interp: Interp = "linear"

    def _leaf(self) -> _Leaf:
        d = np.ascontiguousarray(self.data, dtype=np.float64)
        if d.ndim != 4:
            raise InputError(f"light-field samples must be 4-D (nx, ny, nb, na), not shape {d.shape}")
        o, s = np.asarray(self.origin, dtype=np.float64), np.asarray(self.step, dtype=np.float64)
        if o.shape != (4,) or s.shape != (4,):
            raise InputError("origin and step must have 4 entries (x, y, a, b)")
        return ("lightfield", [*map(float, o), *map(float, s)], d, _interp(self.interp))


@dataclass(frozen=True)
class SourceSum(Source):
    """Σ wᵢ·sourceᵢ (built by ``+``, ``-``, ``*``)."""

    parts: tuple[tuple[float, Source], ...]

    def terms(self) -> list[tuple[float, Source]]:
        return [(w * v, leaf) for w, s in self.parts for v, leaf in s.terms()]


@dataclass(frozen=True)
class Head:
    """A head position: filter centre (x, y) on S (mm), position spacing h (the filter's scale) and the
    filter–sensor distance d (mm)."""

    h: float
    d: float
    x: float = 0.0
    y: float = 0.0


@dataclass(frozen=True)
class Sensor:
    """The sensor: width × height pixels (columns along s, rows along t) of pitch (mm), centred on the filter axis."""

    width: int
    height: int
    pitch_x: float
    pitch_y: float | None = None

    @property
    def pitch_t(self) -> float:
        """The pitch along t (rows)."""
        return self.pitch_x if self.pitch_y is None else self.pitch_y


@dataclass(frozen=True)
class Filter:
    """The filter of a head: 1D profiles on unit spacing (``profile`` along ξ/h, ``profile_y`` along η/h, None:
    the same) and their scaling — 'dual': Φ′_mn = Φ′(ξ/h)Φ′(η/h)/h² (E in W·m⁻²·mm⁻²); 'transmission': a film
    T = κ·Φ′(ξ/h)Φ′(η/h) ∈ [0, 1] (E in W·m⁻²); 'pinhole': Φ′ = δ at the centre (point sampling, E = G·L)."""

    profile: Filter1D | None
    profile_y: Filter1D | None = None
    scaling: Scaling = "dual"
    kappa: float = 1.0

    @classmethod
    def dual(cls, profile: Filter1D, profile_y: Filter1D | None = None) -> Filter:
        """The mathematical dual Φ′ (the paper's normalisation)."""
        return cls(profile, profile_y, "dual", 1.0)

    @classmethod
    def transmission(cls, profile: Filter1D, kappa: float = 1.0, profile_y: Filter1D | None = None) -> Filter:
        """A physical film of transmission κ·profile(ξ/h)·profile(η/h) (must lie in [0, 1])."""
        return cls(profile, profile_y, "transmission", kappa)

    @classmethod
    def pinhole(cls) -> Filter:
        """A pinhole at the filter centre (Φ′ = δ)."""
        return cls(None, None, "pinhole", 1.0)

    @classmethod
    def open(cls, width_mm: float, h: float) -> Filter:
        """An open square aperture `width_mm` wide (T = 1) for spacing h."""
        if not (width_mm > 0 and h > 0):
            raise InputError("an open aperture needs a positive width and spacing")
        return cls(_core().filter_open(0.5 * width_mm / h), None, "transmission", 1.0)


IMAGE_TOL = 1e-5  # default relative tolerance of interpolated images (docs/forward-model.md §8)


def _options(pixel: str, order: int, sub_order: int, tol: float, max_depth: int, threads: int | None,
             image_tol: float = IMAGE_TOL) -> tuple[Any, ...]:
    if pixel not in ("centre", "average"):
        raise InputError(f"pixel must be 'centre' or 'average', not {pixel!r}")
    if not image_tol >= 0.0:
        raise InputError(f"image_tol must be ≥ 0, not {image_tol}")
    n = threads if threads is not None else (os.cpu_count() or 1)
    return (int(order), pixel, int(sub_order), float(tol), int(max_depth), int(min(max(n, 1), 256)),
            float(image_tol))


def _call(source: Source, geometry: tuple[Any, ...], head: tuple[int, int] | None, flt: Filter,
          options: tuple[Any, ...], what: str) -> npt.NDArray[np.float64]:
    if not isinstance(source, Source):
        raise InputError(f"source must be a filtercam.optics.forward.Source, not {type(source).__name__}")
    leaves, weights = source.flat()
    return np.asarray(_core().forward_images(leaves, weights, geometry, head, flt.profile, flt.profile_y,
                                             flt.scaling, float(flt.kappa), options, what))


def _fast_split(source: Source, flt: Filter, sensor: Sensor, tol: float, image_tol: float, what: str
                ) -> tuple[list[tuple[float, Source]], list[tuple[float, Source]]]:
    """(leaves for the separable model, the rest): interpolated images (image_tol > 0, no adaptive tol) of
    panels and rectangles parallel to S behind a filter profile go the fast route (docs/forward-model.md §8)."""
    if not isinstance(source, Source):
        raise InputError(f"source must be a filtercam.optics.forward.Source, not {type(source).__name__}")
    pinhole_gt = flt.scaling == "pinhole" and what != "irradiance"  # refused by the C library
    if not (image_tol > 0.0 and tol == 0.0 and not pinhole_gt and sensor.width >= 1 and sensor.height >= 1):
        return [], source.terms()
    fast = [(w, s) for w, s in source.terms() if separable.supported(s, flt)]
    return fast, [(w, s) for w, s in source.terms() if not separable.supported(s, flt)]


def _image(source: Source, head: Head, flt: Filter, sensor: Sensor, options: tuple[Any, ...], tol: float,
           what: str) -> npt.NDArray[np.float64]:
    """One head's image: the separable leaves in numpy, the rest (if any) by the C library."""
    fast, rest = _fast_split(source, flt, sensor, tol, options[6], what)
    if fast:  # the C library validates the whole input on one pixel centre, so bad input fails the same way
        _call(source, _head_geometry(head, Sensor(1, 1, sensor.pitch_x, sensor.pitch_y)), (0, 0), flt,
              (2, "centre", *options[2:6], 0.0), "irradiance")
    parts = []
    for w, s in fast:
        try:
            parts.append((w, separable.image(s, head, flt, sensor, pixel=options[1], sub_order=options[2], what=what,
                                             threads=options[5])))
        except separable.Unsupported:
            rest.append((w, s))
    out = separable.product(parts) if parts else np.zeros((sensor.height, sensor.width))  # no fresh zeros to add to
    if rest:
        out += _call(SourceSum(tuple(rest)), _head_geometry(head, sensor), (0, 0), flt, options, what)
    return out


def _head_geometry(head: Head, sensor: Sensor) -> tuple[Any, ...]:
    return (float(head.h), float(head.d), float(head.x), float(head.y), 1, 1, float(sensor.pitch_x),
            float(sensor.pitch_t), int(sensor.width), int(sensor.height))


def irradiance(source: Source, head: Head, filter: Filter, sensor: Sensor, *, pixel: PixelMode = "centre",
               order: int = 6, sub_order: int = 3, tol: float = 0.0, max_depth: int = 12,
               threads: int | None = None, image_tol: float = IMAGE_TOL) -> npt.NDArray[np.float64]:
    """The sensor image E(s, t) (height, width) of one head: irradiance at each pixel centre or averaged over each
    pixel. order / sub_order: Gauss–Legendre nodes per smooth piece on the filter / per pixel axis; tol > 0:
    adaptive refinement to that relative tolerance (slow; for reference values). image_tol: interpolate between
    exactly computed pixels to that tolerance of the image's maximum, 0 = every pixel computed (§8). Accuracy:
    docs/forward-model.md §7."""
    opts = _options(pixel, order, sub_order, tol, max_depth, threads, image_tol)
    return _image(source, head, filter, sensor, opts, tol, "irradiance")


def irradiance_at(source: Source, head: Head, filter: Filter, s: float, t: float, *, order: int = 6) -> float:
    """E at the single sensor point (s, t) (mm, sensor-local)."""
    leaves, weights = source.flat()
    geom = _head_geometry(head, Sensor(1, 1, 1.0))
    opts = _options("centre", order, 3, 0.0, 12, 1)
    return float(_core().forward_at(leaves, weights, geom, 0, 0, filter.profile, filter.profile_y, filter.scaling,
                                    float(filter.kappa), opts, float(s), float(t)))


def ground_truth(source: Source, head: Head, filter: Filter, sensor: Sensor, *, mode: GroundTruthMode = "exact",
                 order: int = 6, tol: float = 0.0, threads: int | None = None,
                 image_tol: float = IMAGE_TOL) -> npt.NDArray[np.float64]:
    """Ground-truth coefficients L_mnkl (height, width) of the projection L̃ onto {Ψ} with the pixel box on M:
    'exact' Ψ = Φ·Φ/G (Eq. 5) or 'approx' Ψ = Φ·Φ (Sec. 3.3), computed independently of :func:`irradiance`."""
    if mode not in ("exact", "approx"):
        raise InputError(f"mode must be 'exact' or 'approx', not {mode!r}")
    opts = _options("average", order, 3, tol, 12, threads, image_tol)
    return _image(source, head, filter, sensor, opts, tol, f"gt_{mode}")


def _scan_geometry(geometry: ScanGeometry, nx: int, ny: int, sensor: Sensor) -> tuple[Any, ...]:
    return (float(geometry.h), float(geometry.d), float(geometry.x0), float(geometry.y0), int(nx), int(ny),
            float(geometry.pitch_x), float(geometry.pitch_y), int(sensor.width), int(sensor.height))


def irradiance_scan(source: Source, geometry: ScanGeometry, nx: int, ny: int, filter: Filter, sensor: Sensor, *,
                    pixel: PixelMode = "average", order: int = 6, sub_order: int = 3, tol: float = 0.0,
                    max_depth: int = 12, threads: int | None = None, image_tol: float = IMAGE_TOL
                    ) -> npt.NDArray[np.float64]:
    """Images of every head (nx, ny, height, width) of a scan (pixel pitch from `geometry`, size from `sensor`)."""
    opts = _options(pixel, order, sub_order, tol, max_depth, threads, image_tol)
    return _call(source, _scan_geometry(geometry, nx, ny, sensor), None, filter, opts, "irradiance")


def ground_truth_scan(source: Source, geometry: ScanGeometry, nx: int, ny: int, filter: Filter, sensor: Sensor, *,
                      mode: GroundTruthMode = "exact", order: int = 6, threads: int | None = None,
                      image_tol: float = IMAGE_TOL) -> npt.NDArray[np.float64]:
    """Ground-truth coefficients of every head (nx, ny, height, width)."""
    if mode not in ("exact", "approx"):
        raise InputError(f"mode must be 'exact' or 'approx', not {mode!r}")
    opts = _options("average", order, 3, 0.0, 12, threads, image_tol)
    return _call(source, _scan_geometry(geometry, nx, ny, sensor), None, filter, opts, f"gt_{mode}")
