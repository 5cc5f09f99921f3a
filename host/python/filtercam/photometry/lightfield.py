# SPDX-License-Identifier: MIT
"""The light field photometry works on: samples on position × direction with their variance and geometry.

``values[P, Q, j, i]`` is the radiance L(x_P, y_Q, a_i, b_j) of the ray crossing the sampling plane S (z = 0) at
(x_P, y_Q) mm travelling along (a_i, b_j, −1) — the output of :func:`filtercam.optics.reconstruct.reconstruct`
(docs/theory.md §1, §4). Between samples the radiance is their quadrilinear interpolant, constant in the outer
half cells and zero outside the sampled box (docs/photometry.md §1).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.optics.reconstruct import LightField

Quantity = Literal["radiance", "luminance"]
#: unit of a sample, of an intensity, of a flux and of an illuminance for each quantity
UNITS: dict[Quantity, dict[str, str]] = {
    "radiance": {"sample": "W/(m^2 sr)", "intensity": "W/sr", "flux": "W", "illuminance": "W/m^2"},
    "luminance": {"sample": "cd/m^2", "intensity": "cd", "flux": "lm", "illuminance": "lx"},
}


def _uniform_axis(coords: npt.ArrayLike, name: str) -> tuple[float, float]:
    """(origin, step) of equally spaced, increasing coordinates; InputError otherwise."""
    c = np.asarray(coords, dtype=np.float64)
    if c.ndim != 1 or c.size < 1 or not np.all(np.isfinite(c)):
        raise InputError(f"the light field's {name} coordinates must be a non-empty list of finite numbers")
    if c.size == 1:
        raise InputError(f"the light field has a single {name} sample: its spacing is undefined")
    steps = np.diff(c)
    step = float(np.mean(steps))
    if not step > 0 or np.max(np.abs(steps - step)) > 1e-6 * max(step, 1e-12) + 1e-12:
        raise InputError(f"the light field's {name} coordinates are not equally spaced and increasing "
                         f"(steps {steps.min():.6g} .. {steps.max():.6g}): inconsistent geometry")
    return float(c[0]), step


@dataclass(frozen=True)
class SampledLightField:
    """Samples of a light field on a regular grid: positions (x, y) on S in mm, directions as slopes (a, b).

    values, variance: float32 arrays (nx, ny, nb, na); variance None if the source gave none.
    quantity: "radiance" (W·m⁻²·sr⁻¹) or "luminance" (cd/m², a photometrically calibrated light field).
    basis, mode: the reconstruction's basis on S and mode (metadata); d_mm: filter–sensor distance."""

    values: npt.NDArray[np.float32]
    variance: npt.NDArray[np.float32] | None
    x0: float
    y0: float
    dx: float
    dy: float
    a0: float
    b0: float
    da: float
    db: float
    quantity: Quantity = "radiance"
    basis: str = "hat"
    mode: str = "exact"
    d_mm: float = float("nan")

    def __post_init__(self) -> None:
        v = self.values
        if not isinstance(v, np.ndarray) or v.ndim != 4 or v.dtype != np.float32 or not v.flags.c_contiguous:
            raise InputError("light-field values must be a C-contiguous float32 array (nx, ny, nb, na)")
        if min(v.shape) < 1:
            raise InputError(f"the light field is empty (shape {v.shape})")
        if self.variance is not None:
            w = self.variance
            if not isinstance(w, np.ndarray) or w.shape != v.shape or w.dtype != np.float32 or not w.flags.c_contiguous:
                raise InputError(f"the variance must be a C-contiguous float32 array of the values' shape {v.shape}, "
                                 f"not {getattr(w, 'shape', None)}: inconsistent light field")
            if not np.all(np.isfinite(w)) or np.any(w < 0):
                raise InputError("the light field's variance has negative or non-finite samples")
        if not np.all(np.isfinite(v)):
            raise InputError("the light field has undetermined (NaN) samples — reconstruct with an interpolating "
                             "basis or crop the scan's edge")
        for name in ("dx", "dy", "da", "db"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise InputError(f"light-field step {name} must be positive and finite")
        if self.quantity not in UNITS:
            raise InputError(f"quantity must be 'radiance' or 'luminance', not {self.quantity!r}")

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """(nx, ny, nb, na)."""
        nx, ny, nb, na = self.values.shape
        return nx, ny, nb, na

    def axis(self, name: Literal["x", "y", "a", "b"]) -> npt.NDArray[np.float64]:
        """Sample coordinates along one axis."""
        nx, ny, nb, na = self.shape
        o, s, n = {"x": (self.x0, self.dx, nx), "y": (self.y0, self.dy, ny), "a": (self.a0, self.da, na),
                   "b": (self.b0, self.db, nb)}[name]
        return o + s * np.arange(n)

    def grid(self) -> tuple[float, float, float, float, float, float, float, float]:
        """(x0, y0, a0, b0, dx, dy, da, db) — the form the C library takes."""
        return (self.x0, self.y0, self.a0, self.b0, self.dx, self.dy, self.da, self.db)

    def units(self) -> dict[str, str]:
        """The units of samples, intensities, fluxes and illuminances of this light field."""
        return UNITS[self.quantity]

    def require_variance(self, what: str) -> npt.NDArray[np.float32]:
        """The variance, or an InputError saying that `what` needs it."""
        if self.variance is None:
            raise InputError(f"the light field has no variance channel, which {what} needs for its uncertainty: "
                             "reconstruct with the images' variance (reconstruct(..., variance=...))")
        return self.variance

    def slope_box(self) -> tuple[float, float, float, float]:
        """(a_min, a_max, b_min, b_max): the measured directions (the outer half cells included)."""
        nx, ny, nb, na = self.shape
        return (self.a0 - 0.5 * self.da, self.a0 + (na - 0.5) * self.da,
                self.b0 - 0.5 * self.db, self.b0 + (nb - 0.5) * self.db)

    @classmethod
    def from_reconstruction(cls, lf: LightField, quantity: Quantity = "radiance") -> SampledLightField:
        """Wrap the output of :func:`filtercam.optics.reconstruct.reconstruct` (grids checked)."""
        x0, dx = _uniform_axis(lf.positions_x, "x position")
        y0, dy = _uniform_axis(lf.positions_y, "y position")
        a0, da = _uniform_axis(lf.directions_a, "a direction")
        b0, db = _uniform_axis(lf.directions_b, "b direction")
        shape = (len(lf.positions_x), len(lf.positions_y), len(lf.directions_b), len(lf.directions_a))
        if lf.values.shape != shape:
            raise InputError(f"light-field values have shape {lf.values.shape} but the coordinates give {shape}: "
                             "inconsistent geometry")
        var = None if lf.variance is None else np.ascontiguousarray(lf.variance, dtype=np.float32)
        return cls(np.ascontiguousarray(lf.values, dtype=np.float32), var, x0, y0, dx, dy, a0, b0, da, db,
                   quantity, lf.basis, lf.mode, float(lf.d))


def load(path: str | Path) -> SampledLightField:
    """Read a light field: the OpenEXR file of `filtercam reconstruct` / `filtercam demo` (docs/dataset.md, light
    field: channels L and var as a mosaic, the grid as attributes) or the demo's former .npz (values, variance,
    positions, directions, meta)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"light field not found: {p}")
    if p.suffix.lower() not in (".exr", ".npz"):
        raise InputError(f"{p}: not a light-field file (.exr from `filtercam reconstruct`, or a demo .npz)")
    lf = _read_exr(p) if p.suffix.lower() == ".exr" else _read_npz(p)
    if lf.variance is not None and lf.variance.shape != lf.values.shape:
        raise InputError(f"{p}: variance shape {lf.variance.shape} differs from values {lf.values.shape}")
    try:
        return SampledLightField.from_reconstruction(lf)
    except InputError as e:
        raise InputError(f"{p}: {e}") from e


def _read_exr(p: Path) -> LightField:
    """The light-field OpenEXR image: mosaic pixel (row Q·n_j + j, column P·n_i + i) = L(x_P, y_Q, a_i, b_j)."""
    from filtercam import exr

    try:
        head = exr.header(p)
        n_p, n_q = head.attr("filtercam:positions", "v2i")
        n_i, n_j = head.attr("filtercam:directions", "v2i")
        coords = {k: np.asarray(head.attr(f"filtercam:{k}", "doublevector"), dtype=np.float64)
                  for k in ("positions_x_mm", "positions_y_mm", "directions_a", "directions_b")}
        d_mm = float(head.attr("filtercam:d_mm", "double"))
        names = {k: str(head.attr(f"filtercam:{k}", "string")) for k in ("mode", "basis", "sensor_basis")}
    except exr.ExrError as e:
        raise InputError(f"{p}: not a filtercam light field: {e}") from e
    if (head.width, head.height) != (n_p * n_i, n_q * n_j):
        raise InputError(f"{p}: a {head.width} x {head.height} image cannot hold {n_p} x {n_q} positions of "
                         f"{n_i} x {n_j} directions: inconsistent geometry")
    for key, n in (("positions_x_mm", n_p), ("positions_y_mm", n_q), ("directions_a", n_i), ("directions_b", n_j)):
        if coords[key].shape != (n,):
            raise InputError(f"{p}: filtercam:{key} has {coords[key].size} values for {n} samples: inconsistent "
                             "geometry")
    channels: list[tuple[str, exr.ChannelType]] = [("L", "float")]
    if "var" in head.channels:
        channels.append(("var", "float"))
    try:
        planes = exr.read(p, channels)
    except exr.ExrError as e:
        raise InputError(f"{p}: {e}") from e

    def unmosaic(m: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        return np.ascontiguousarray(m.reshape(n_q, n_j, n_p, n_i).transpose(2, 0, 1, 3))

    return LightField(values=unmosaic(planes[0]), variance=unmosaic(planes[1]) if len(planes) > 1 else None,
                      positions_x=coords["positions_x_mm"], positions_y=coords["positions_y_mm"],
                      directions_a=coords["directions_a"], directions_b=coords["directions_b"],
                      mode=names["mode"], basis=names["basis"],  # type: ignore[arg-type]
                      sensor_basis=names["sensor_basis"], d=d_mm)  # type: ignore[arg-type]


def _read_npz(p: Path) -> LightField:
    """The demo's former .npz light field."""
    try:
        with np.load(p, allow_pickle=False) as z:
            missing = [k for k in ("values", "positions_x", "positions_y", "directions_a", "directions_b")
                       if k not in z.files]
            if missing:
                raise InputError(f"{p}: not a light field (missing {', '.join(missing)})")
            arrays = {k: np.asarray(z[k]) for k in z.files}
    except (OSError, ValueError) as e:
        raise InputError(f"{p}: cannot read the light field: {e}") from e
    meta = json.loads(str(arrays["meta"])) if "meta" in arrays else {}
    var = arrays.get("variance")
    return LightField(values=arrays["values"], variance=None if var is None or var.size == 0 else var,
                      positions_x=arrays["positions_x"], positions_y=arrays["positions_y"],
                      directions_a=arrays["directions_a"], directions_b=arrays["directions_b"],
                      mode=meta.get("mode", "exact"), basis=meta.get("basis", "hat"),
                      sensor_basis=meta.get("sensor_basis", "box"), d=float(meta.get("d_mm", float("nan"))))
