# SPDX-License-Identifier: MIT
"""Near field out of a light field: the illuminance on any plane and the luminance image of a pinhole camera at
any pose, each with its standard deviation from the light field's variance (docs/photometry.md §4, §7).

The light field knows the light that crossed S (z = 0) downward, so every receiving point must lie below S
(z < 0): a point above it is on the source's side, where other light (and the source itself) is."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.photometry import _core
from filtercam.photometry.lightfield import SampledLightField

Vec3 = tuple[float, float, float]


def _unit(v: npt.ArrayLike, name: str) -> npt.NDArray[np.float64]:
    a = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if not (math.isfinite(n) and n > 0):
        raise InputError(f"{name} must be a non-zero 3-vector, not {v!r}")
    return a / n


def _frame(normal: npt.NDArray[np.float64], hint: npt.ArrayLike, name: str
           ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Unit axes (u, v) spanning the plane ⟂ normal, u the projection of `hint`."""
    h = _unit(hint, name)
    u = h - np.dot(h, normal) * normal
    if np.linalg.norm(u) < 1e-9:
        raise InputError(f"{name} {tuple(h)} is parallel to the normal; give an axis within the plane")
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def _check_downstream(points: npt.NDArray[np.float64], what: str) -> None:
    top = float(np.max(points[..., 2]))
    if top >= 0.0:
        raise InputError(f"{what} reaches z = {top:.6g} mm, behind the light field's sampling plane S (z = 0) on "
                         "the source's side, where the light field does not determine the light: place it below S "
                         "(z < 0)")


@dataclass(frozen=True)
class Plane:
    """A rectangle: centre (mm), unit normal of its receiving face, in-plane axis u, extent width × height (mm)
    along u and v = normal × u, sampled by nu × nv pixel centres (row j along v, column i along u)."""

    centre: Vec3
    normal: Vec3
    u_axis: Vec3
    width: float
    height: float
    nu: int
    nv: int

    def points(self) -> npt.NDArray[np.float64]:
        """Pixel-centre points (nv, nu, 3)."""
        n = _unit(self.normal, "the plane's normal")
        u, v = _frame(n, self.u_axis, "the plane's u axis")
        if not (self.width > 0 and self.height > 0 and self.nu >= 1 and self.nv >= 1):
            raise InputError("the plane needs a positive extent and at least one pixel per axis")
        s = (np.arange(self.nu) + 0.5 - 0.5 * self.nu) * self.width / self.nu
        t = (np.arange(self.nv) + 0.5 - 0.5 * self.nv) * self.height / self.nv
        c = np.asarray(self.centre, dtype=np.float64)
        return c + s[None, :, None] * u + t[:, None, None] * v


@dataclass(frozen=True)
class NearFieldImage:
    """An image of a photometric quantity with its standard deviation (None without variance)."""

    values: npt.NDArray[np.float64]
    sigma: npt.NDArray[np.float64] | None
    unit: str
    quantity: str
    extent: tuple[float, float, float, float]  # left, right, bottom, top in the image's own units
    extent_unit: str


def _conversion(lf: SampledLightField, efficacy: float | None, kind: str) -> tuple[float, str]:
    if efficacy is None:
        return 1.0, lf.units()[kind]
    if lf.quantity == "luminance" or not (math.isfinite(efficacy) and efficacy > 0):
        raise InputError("a luminous efficacy (lm/W > 0) applies only to a radiometric light field")
    return float(efficacy), {"illuminance": "lx", "sample": "cd/m^2"}[kind]


def illuminance(lf: SampledLightField, plane: Plane, oversample: int | None = None, efficacy: float | None = None,
                threads: int | None = None) -> NearFieldImage:
    """The illuminance on the plane's receiving face at its pixel centres (nv, nu), with its uncertainty."""
    pts = plane.points()
    _check_downstream(pts, "the plane")
    n = _unit(plane.normal, "the plane's normal")
    a_lo, a_hi, b_lo, b_hi = lf.slope_box()
    if all(a * n[0] + b * n[1] - n[2] >= 0 for a in (a_lo, a_hi) for b in (b_lo, b_hi)):
        raise InputError(f"the plane's receiving face (normal {tuple(np.round(n, 6))}) faces away from every "
                         "direction the light field holds: turn the normal toward S")
    q = oversample or _core.auto_oversample(lf, float(-np.max(pts[..., 2])))
    e, var = _core.illuminance(lf, pts.reshape(-1, 3), n, q, threads)
    k, unit = _conversion(lf, efficacy, "illuminance")
    shape = pts.shape[:2]
    half_w, half_h = 0.5 * plane.width, 0.5 * plane.height
    return NearFieldImage(k * e.reshape(shape), None if var is None else k * np.sqrt(var).reshape(shape), unit,
                          "illuminance", (-half_w, half_w, -half_h, half_h), "mm")


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole at `position` (mm, below S) looking at `look_at`, `up` giving the image's upward direction,
    horizontal field of view fov_deg, width × height square pixels (row 0 at the top)."""

    position: Vec3
    look_at: Vec3
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_deg: float = 40.0
    width: int = 256
    height: int = 256

    def view_directions(self) -> npt.NDArray[np.float64]:
        """Unit directions from the pinhole through each pixel centre (height, width, 3)."""
        p = np.asarray(self.position, dtype=np.float64)
        f = _unit(np.asarray(self.look_at, dtype=np.float64) - p, "the viewing direction (look_at − position)")
        right, _ = _frame(f, np.cross(f, _unit(self.up, "the camera's up vector")), "the camera's up vector")
        up = np.cross(right, f)
        if not (0 < self.fov_deg < 180 and self.width >= 1 and self.height >= 1):
            raise InputError("the camera needs 0 < fov < 180° and at least one pixel per axis")
        half = math.tan(math.radians(self.fov_deg) / 2)
        px = (np.arange(self.width) + 0.5) / self.width * 2 - 1
        py = 1 - (np.arange(self.height) + 0.5) / self.height * 2
        aspect = self.height / self.width
        d = f + px[None, :, None] * half * right + py[:, None, None] * half * aspect * up
        unit: npt.NDArray[np.float64] = d / np.linalg.norm(d, axis=-1, keepdims=True)
        return unit


def _lookup(lf: SampledLightField, coords: list[npt.NDArray[np.float64]]
            ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    """The quadrilinear interpolant (and its variance Σ w²σ²) at points (x, y, a, b): 16 taps, zero outside."""
    nx, ny, nb, na = lf.shape
    axes = [(lf.x0, lf.dx, nx), (lf.y0, lf.dy, ny), (lf.a0, lf.da, na), (lf.b0, lf.db, nb)]
    inside = np.ones(coords[0].shape, bool)
    lo, frac = [], []
    for c, (o, s, n) in zip(coords, axes):
        f = (c - o) / s
        inside &= (f >= -0.5) & (f <= n - 0.5)
        f = np.clip(np.nan_to_num(f), 0.0, n - 1.0)
        i0 = np.minimum(np.floor(f).astype(np.int64), max(n - 2, 0))
        lo.append(i0)
        frac.append(np.where(n > 1, f - i0, 0.0))
    value = np.zeros(coords[0].shape)
    var = None if lf.variance is None else np.zeros(coords[0].shape)
    for corner in range(16):
        idx, w = [], np.ones(coords[0].shape)
        for k, (n, i0, t) in enumerate(zip((nx, ny, na, nb), lo, frac)):
            up = (corner >> k) & 1
            idx.append(np.minimum(i0 + up, n - 1))
            w = w * (t if up else 1 - t)
        flat = ((idx[0] * ny + idx[1]) * nb + idx[3]) * na + idx[2]
        value += w * lf.values.ravel()[flat]
        if var is not None and lf.variance is not None:  # (both or neither: mypy sees two optionals)
            var += w * w * lf.variance.ravel()[flat]
    value = np.where(inside, value, 0.0)
    return value, None if var is None else np.where(inside, var, 0.0)


def luminance_image(lf: SampledLightField, camera: PinholeCamera, efficacy: float | None = None) -> NearFieldImage:
    """What the pinhole camera sees: at each pixel the radiance (luminance) of the ray through the pinhole along
    the pixel's centre direction (zero where the ray did not cross the measured part of S)."""
    p = np.asarray(camera.position, dtype=np.float64)
    _check_downstream(p[None, :], "the camera")
    v = camera.view_directions()
    up = v[..., 2] > 1e-12  # only rays arriving from above crossed S
    vz = np.where(up, v[..., 2], 1.0)
    t = -p[2] / vz
    x, y = p[0] + t * v[..., 0], p[1] + t * v[..., 1]
    a, b = -v[..., 0] / vz, -v[..., 1] / vz
    value, var = _lookup(lf, [x, y, a, b])
    value, var = np.where(up, value, 0.0), None if var is None else np.where(up, var, 0.0)
    k, unit = _conversion(lf, efficacy, "sample")
    half = camera.fov_deg / 2
    half_v = math.degrees(math.atan(math.tan(math.radians(half)) * camera.height / camera.width))
    return NearFieldImage(k * value, None if var is None else k * np.sqrt(var),
                          unit, "luminance" if unit == "cd/m^2" else "radiance", (-half, half, -half_v, half_v),
                          "deg")
