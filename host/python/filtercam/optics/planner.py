# SPDX-License-Identifier: MIT
"""Scan planner: field of view, approximation-error bound, the grid of head positions that covers a source, and the
predicted scan time. Derivations in docs/planner.md; geometry conventions in docs/theory.md §1."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from filtercam.errors import InputError
from filtercam.optics.bases import BASES
from filtercam.optics.error_analysis import bounds_at_points

# name: (columns, rows, pixel pitch in µm)
SENSOR_PRESETS: dict[str, tuple[int, int, float]] = {
    "imx477": (4056, 3040, 1.55),  # Raspberry Pi HQ camera
    "imx219": (3280, 2464, 1.12),  # Raspberry Pi camera v2
    "ov5647": (2592, 1944, 1.4),   # Raspberry Pi camera v1
    "imx174": (1936, 1216, 5.86),  # machine-vision global shutter
}
MAX_POSITIONS = 1_000_000
DUALS = ("exact", "compact")


def check_names(basis: object, dual: object) -> None:
    """InputError unless `basis` and `dual` name a basis and a dual kind the project implements."""
    if basis not in BASES:
        raise InputError(f"unknown basis {basis!r}: choose one of {', '.join(BASES)}")
    if dual not in DUALS:
        raise InputError(f"unknown dual {dual!r}: choose one of {', '.join(DUALS)}")


def default_passes(basis: str) -> int:
    """Mask passes a scan needs: the box's dual is the box itself (non-negative, one film); every other basis has a
    signed dual, realised as two non-negative passes (docs/masks.md)."""
    return 1 if basis == "box" else 2


@dataclass(frozen=True)
class SensorSpec:
    """The bare sensor (measurement plane M)."""

    width_px: int
    height_px: int
    pitch_x_um: float
    pitch_y_um: float

    @property
    def half_size_mm(self) -> tuple[float, float]:
        """Half width (along s) and half height (along t) of the active area."""
        return 0.5e-3 * self.width_px * self.pitch_x_um, 0.5e-3 * self.height_px * self.pitch_y_um


@dataclass(frozen=True)
class FilterSpec:
    """Basis, dual and the filter geometry: spacing h, filter-to-sensor distance d, dual support in units of h."""

    basis: str
    dual: str
    dual_support: tuple[float, float]
    spacing_mm: float
    distance_mm: float

    @property
    def support_mm(self) -> tuple[float, float]:
        """The dual filter's support [ξ_lo, ξ_hi] in filter-local mm."""
        return self.dual_support[0] * self.spacing_mm, self.dual_support[1] * self.spacing_mm


@dataclass(frozen=True)
class SourceSpec:
    """The source's bounding box: width × height (x × y) centred at `centre_mm`, from `distance_mm` above S to
    `distance_mm + depth_mm`."""

    width_mm: float
    height_mm: float
    distance_mm: float
    depth_mm: float = 0.0
    centre_mm: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class GantrySpec:
    """Per-axis maximum speed and acceleration (trapezoidal profile) and the settle time after each move."""

    speed_mm_s: tuple[float, float] = (50.0, 50.0)
    accel_mm_s2: tuple[float, float] = (200.0, 200.0)
    settle_ms: float = 200.0


@dataclass(frozen=True)
class ExposureSpec:
    """Exposures per position: an HDR bracket, `frames` frames each, `readout_us` per frame; `passes` mask passes
    (each a full scan); `bits_per_pixel` for the raw data volume."""

    times_us: tuple[float, ...] = (1000.0,)
    frames: int = 1
    readout_us: float = 50_000.0
    passes: int = 1
    bits_per_pixel: int = 16


@dataclass(frozen=True)
class Plan:
    """All inputs of a plan."""

    sensor: SensorSpec
    filter: FilterSpec
    source: SourceSpec
    gantry: GantrySpec = GantrySpec()
    exposure: ExposureSpec = ExposureSpec()


@dataclass(frozen=True)
class AxisCoverage:
    """Head positions along one axis: x_k = first_mm + k·h for k = 0..count−1, and the interval they must cover."""

    count: int
    first_mm: float
    last_mm: float
    needed_lo_mm: float
    needed_hi_mm: float


@dataclass(frozen=True)
class PlanResult:
    """What the planner derives from a Plan."""

    fov_deg: tuple[float, float]         # full angle of the pixel directions (a = s/d) along x and y
    acceptance_deg: tuple[float, float]  # half angle of all rays reaching the sensor through the filter
    theta_max_deg: float                 # direction of the sensor corner
    filter_width_mm: float
    error_bound_centre: float            # E_r at the centre pixel (2D square support)
    error_bound_theta_max: float         # E_r at the sensor corner (θ_max)
    error_bound_worst: float             # max E_r over the sensor
    error_sharp_worst: float             # max over the sensor of the sharp (one-sided) worst case, theory.md §6
    x: AxisCoverage
    y: AxisCoverage
    fast_axis: str
    move_s: float
    settle_s: float
    exposure_s: float
    readout_s: float
    pass_s: float
    total_s: float
    data_bytes: int

    @property
    def positions(self) -> int:
        """Head positions per pass."""
        return self.x.count * self.y.count


def trapezoid_time(distance_mm: float, speed_mm_s: float, accel_mm_s2: float) -> float:
    """Duration [s] of a rest-to-rest move with a trapezoidal (or, if short, triangular) velocity profile."""
    dist = abs(distance_mm)
    if dist == 0.0:
        return 0.0
    if dist >= speed_mm_s**2 / accel_mm_s2:
        return dist / speed_mm_s + speed_mm_s / accel_mm_s2
    return 2.0 * math.sqrt(dist / accel_mm_s2)


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a positive finite number, got {value!r}")


def _non_negative(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0):
        raise InputError(f"{name} must be a non-negative finite number, got {value!r}")


def _positive_int(name: str, value: int, limit: int = 1 << 20) -> None:
    if not (isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= limit):
        raise InputError(f"{name} must be an integer in [1, {limit}], got {value!r}")


def validate(plan: Plan) -> None:
    """Raise InputError naming the first invalid field."""
    s, f, src, g, e = plan.sensor, plan.filter, plan.source, plan.gantry, plan.exposure
    check_names(f.basis, f.dual)
    if e.passes < default_passes(f.basis):
        raise InputError(f"exposure.passes = {e.passes}, but the {f.dual} dual of the {f.basis} basis is signed and "
                         f"needs {default_passes(f.basis)} mask passes (docs/masks.md)")
    _positive_int("sensor.width_px", s.width_px)
    _positive_int("sensor.height_px", s.height_px)
    _positive("sensor.pitch_x_um", s.pitch_x_um)
    _positive("sensor.pitch_y_um", s.pitch_y_um)
    lo, hi = f.dual_support
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < 0.0 < hi):
        raise InputError(f"filter.dual_support must be an interval [lo, hi] around 0 (units of h), got {[lo, hi]}")
    _positive("filter.spacing_mm", f.spacing_mm)
    _positive("filter.distance_mm", f.distance_mm)
    _positive("source.width_mm", src.width_mm)
    _positive("source.height_mm", src.height_mm)
    _positive("source.distance_mm", src.distance_mm)
    _non_negative("source.depth_mm", src.depth_mm)
    for i, c in enumerate(src.centre_mm):
        if not math.isfinite(c):
            raise InputError(f"source.centre_mm[{i}] must be finite, got {c!r}")
    for axis in range(2):
        _positive(f"gantry.speed_mm_s[{axis}]", g.speed_mm_s[axis])
        _positive(f"gantry.accel_mm_s2[{axis}]", g.accel_mm_s2[axis])
    _non_negative("gantry.settle_ms", g.settle_ms)
    if not e.times_us:
        raise InputError("exposure.times_us must list at least one exposure time")
    for i, t in enumerate(e.times_us):
        _positive(f"exposure.times_us[{i}]", t)
    _positive_int("exposure.frames", e.frames, 10_000)
    _non_negative("exposure.readout_us", e.readout_us)
    _positive_int("exposure.passes", e.passes, 16)
    _positive_int("exposure.bits_per_pixel", e.bits_per_pixel, 64)


def axis_coverage(centre: float, extent: float, z_near: float, z_far: float, sensor_half: float,
                  support_mm: tuple[float, float], d: float, h: float) -> AxisCoverage:
    """Positions x_m = centre + k·h that receive light: a source point (X, Z) reaches local sensor point s
    through filter point ξ iff x_m = X + s·Z/d − ξ·(1 + Z/d); extremes at the source box's corners (docs/planner.md)."""
    xi_lo, xi_hi = support_mm
    lo = min(centre - 0.5 * extent - sensor_half * z / d - xi_hi * (1.0 + z / d) for z in (z_near, z_far))
    hi = max(centre + 0.5 * extent + sensor_half * z / d - xi_lo * (1.0 + z / d) for z in (z_near, z_far))
    k_lo = math.floor((lo - centre) / h) + 1  # strictly inside: a position on the boundary receives no light
    k_hi = math.ceil((hi - centre) / h) - 1
    count = k_hi - k_lo + 1
    return AxisCoverage(count, centre + k_lo * h, centre + k_hi * h, lo, hi)


def _error_bounds(plan: Plan) -> tuple[float, float, float, float, float]:
    """(filter width, E_r at centre, E_r at the corner, max E_r over the sensor, max of the sharp one-sided worst
    case over the sensor) for the square support."""
    f = plan.filter
    half = max(-f.support_mm[0], f.support_mm[1])
    sx, sy = plan.sensor.half_size_mm
    u = np.linspace(0.0, 1.0, 65)
    ss, tt = np.meshgrid(u * sx, u * sy)
    b = bounds_at_points(ss, tt, 2.0 * half, f.distance_mm, "square")
    er = b.relative
    return 2.0 * half, float(er[0, 0]), float(er[-1, -1]), float(er.max()), float(b.relative_one_sided.max())


def evaluate(plan: Plan) -> PlanResult:
    """Derive FOV, error bounds, coverage grid and scan time (see PlanResult)."""
    validate(plan)
    f, src, g, e = plan.filter, plan.source, plan.gantry, plan.exposure
    d, h = f.distance_mm, f.spacing_mm
    sx, sy = plan.sensor.half_size_mm
    z_near, z_far = src.distance_mm, src.distance_mm + src.depth_mm
    cov = [axis_coverage(src.centre_mm[i], (src.width_mm, src.height_mm)[i], z_near, z_far, (sx, sy)[i],
                         f.support_mm, d, h) for i in range(2)]
    positions = cov[0].count * cov[1].count
    if positions > MAX_POSITIONS:
        raise InputError(f"the plan needs {cov[0].count} x {cov[1].count} = {positions} positions "
                         f"(> {MAX_POSITIONS}); increase the spacing or reduce the source")
    half_w = max(-f.support_mm[0], f.support_mm[1])
    width, er_c, er_corner, er_worst, sharp_worst = _error_bounds(plan)
    # serpentine scan: along the fast axis within a row, one step of h on the slow axis between rows
    orders = []
    for fast, slow in ((0, 1), (1, 0)):
        n_fast, n_slow = cov[fast].count, cov[slow].count
        t = (n_slow * (n_fast - 1) * trapezoid_time(h, g.speed_mm_s[fast], g.accel_mm_s2[fast])
             + (n_slow - 1) * trapezoid_time(h, g.speed_mm_s[slow], g.accel_mm_s2[slow]))
        orders.append((t, "xy"[fast]))
    move_s, fast_axis = min(orders)
    settle_s = positions * g.settle_ms * 1e-3
    exposure_s = positions * e.frames * sum(e.times_us) * 1e-6
    readout_s = positions * e.frames * len(e.times_us) * e.readout_us * 1e-6
    pass_s = move_s + settle_s + exposure_s + readout_s
    frames_total = e.passes * positions * e.frames * len(e.times_us)
    data = frames_total * plan.sensor.width_px * plan.sensor.height_px * e.bits_per_pixel // 8
    return PlanResult(
        fov_deg=(2.0 * math.degrees(math.atan(sx / d)), 2.0 * math.degrees(math.atan(sy / d))),
        acceptance_deg=(math.degrees(math.atan((sx + half_w) / d)), math.degrees(math.atan((sy + half_w) / d))),
        theta_max_deg=math.degrees(math.atan(math.hypot(sx, sy) / d)),
        filter_width_mm=width, error_bound_centre=er_c, error_bound_theta_max=er_corner, error_bound_worst=er_worst,
        error_sharp_worst=sharp_worst,
        x=cov[0], y=cov[1], fast_axis=fast_axis, move_s=move_s, settle_s=settle_s, exposure_s=exposure_s,
        readout_s=readout_s, pass_s=pass_s, total_s=e.passes * pass_s, data_bytes=data,
    )


def check_travel(result: PlanResult, travel_mm: dict[int, tuple[float, float]],
                 origin_mm: tuple[float, float] | None = None) -> None:
    """InputError unless the gantry can reach every head position of the plan: axis 0 carries x, axis 1 y, each
    with its soft limits travel_mm[axis] = (min, max). Without `origin_mm` (the gantry coordinate of S's origin)
    only the span is checked, which no origin can fix; with it, every position itself."""
    for axis, cov, name in ((0, result.x, "x"), (1, result.y, "y")):
        lo, hi = travel_mm[axis]
        span = cov.last_mm - cov.first_mm
        if span > hi - lo + 1e-9:
            raise InputError(f"the plan's {name} positions span {cov.first_mm:g} … {cov.last_mm:g} mm ({span:g} mm), "
                             f"but axis {axis} travels only {lo:g} … {hi:g} mm ({hi - lo:g} mm): increase the spacing "
                             "or reduce the source or the filter distance")
        if origin_mm is not None:
            first, last = origin_mm[axis] + cov.first_mm, origin_mm[axis] + cov.last_mm
            if first < lo - 1e-9 or last > hi + 1e-9:
                raise InputError(f"with S's origin at {origin_mm[axis]:g} mm, the {name} positions lie at {first:g} … "
                                 f"{last:g} mm, outside axis {axis}'s travel {lo:g} … {hi:g} mm: move the origin to "
                                 f"{lo - cov.first_mm:g} … {hi - cov.last_mm:g} mm")
