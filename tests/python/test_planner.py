# SPDX-License-Identifier: MIT
"""Planner: coverage against brute-force ray tracing, move-time profile, error bound, scan time, TOML I/O."""
from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from filtercam.errors import InputError
from filtercam.optics import error_analysis, planner_io
from filtercam.optics import planner as P

SENSOR = P.SensorSpec(640, 480, 5.0, 5.0)  # 3.2 x 2.4 mm
FILTER = P.FilterSpec("bell", "compact", (-2.0, 2.0), 4.0, 20.0)
SOURCE = P.SourceSpec(30.0, 10.0, 50.0, depth_mm=20.0, centre_mm=(5.0, -3.0))


def make_plan(**kw: object) -> P.Plan:
    args: dict = dict(sensor=SENSOR, filter=FILTER, source=SOURCE,
                      gantry=P.GantrySpec((40.0, 20.0), (100.0, 50.0), 150.0),
                      exposure=P.ExposureSpec((100.0, 1000.0, 10000.0), 2, 30000.0, 2, 12))
    args.update(kw)
    return P.Plan(**args)


def test_trapezoid_time() -> None:
    assert P.trapezoid_time(100.0, 50.0, 200.0) == pytest.approx(100 / 50 + 50 / 200)
    assert P.trapezoid_time(1.0, 50.0, 200.0) == pytest.approx(2 * math.sqrt(1 / 200))
    knee = 50.0**2 / 200.0  # both profiles agree where the triangle just reaches v_max
    assert P.trapezoid_time(knee, 50.0, 200.0) == pytest.approx(2 * 50 / 200)
    assert P.trapezoid_time(knee * (1 - 1e-9), 50.0, 200.0) == pytest.approx(2 * 50 / 200, rel=1e-6)
    assert P.trapezoid_time(0.0, 1.0, 1.0) == 0.0


def lit_positions(plan: P.Plan, axis: int, candidates: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Brute force: trace rays from points of the source box through filter points of a head at each candidate
    position and keep the positions where some ray lands on the sensor."""
    src, f = plan.source, plan.filter
    half_sensor = plan.sensor.half_size_mm[axis]
    extent = (src.width_mm, src.height_mm)[axis]
    c = src.centre_mm[axis]
    xs = np.concatenate([[c - extent / 2, c + extent / 2], rng.uniform(c - extent / 2, c + extent / 2, 20)])
    zs = np.concatenate([[src.distance_mm, src.distance_mm + src.depth_mm],
                         rng.uniform(src.distance_mm, src.distance_mm + src.depth_mm, 20)])
    xi = np.linspace(*f.support_mm, 41)
    X, Z, XI = np.meshgrid(xs, zs, xi, indexing="ij")
    lit = []
    for xm in candidates:
        q = xm + XI                               # filter point on S (z = 0)
        landing = q + (q - X) * f.distance_mm / Z  # the straight ray continued to z = -d
        lit.append(np.any(np.abs(landing - xm) < half_sensor))
    return candidates[np.array(lit)]


@pytest.mark.parametrize("axis", [0, 1])
def test_coverage_matches_ray_tracing(axis: int) -> None:
    plan = make_plan()
    res = P.evaluate(plan)
    cov = (res.x, res.y)[axis]
    h = plan.filter.spacing_mm
    step = h / 20.0
    candidates = np.arange(cov.needed_lo_mm - 3 * h, cov.needed_hi_mm + 3 * h, step)
    lit = lit_positions(plan, axis, candidates, np.random.default_rng(axis))
    # the lit interval is the planner's [needed_lo, needed_hi] (to the candidate step)
    assert lit.min() == pytest.approx(cov.needed_lo_mm, abs=1.01 * step)
    assert lit.max() == pytest.approx(cov.needed_hi_mm, abs=1.01 * step)
    # grid positions: all lit; the neighbours just outside the grid are not lit
    grid = cov.first_mm + h * np.arange(cov.count)
    assert cov.needed_lo_mm < grid[0] and grid[-1] < cov.needed_hi_mm
    assert grid[0] - h <= cov.needed_lo_mm and grid[-1] + h >= cov.needed_hi_mm
    assert len(lit_positions(plan, axis, np.array([grid[0] - h, grid[-1] + h]), np.random.default_rng(9))) == 0
    assert len(lit_positions(plan, axis, grid[[0, -1]], np.random.default_rng(9))) == 2
    # the grid is aligned to the source centre
    k = (grid - plan.source.centre_mm[axis]) / h
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)


def test_fov_theta_max_and_error_bound() -> None:
    plan = make_plan()
    res = P.evaluate(plan)
    sx, sy = SENSOR.half_size_mm
    assert (sx, sy) == pytest.approx((1.6, 1.2))
    assert res.fov_deg[0] == pytest.approx(2 * math.degrees(math.atan(1.6 / 20.0)))
    assert res.theta_max_deg == pytest.approx(math.degrees(math.atan(2.0 / 20.0)))
    assert res.acceptance_deg[0] == pytest.approx(math.degrees(math.atan((1.6 + 8.0) / 20.0)))
    assert res.filter_width_mm == pytest.approx(16.0)
    corner = error_analysis.bounds_at_points(sx, sy, 16.0, 20.0, "square").relative
    assert res.error_bound_theta_max == pytest.approx(float(corner))
    assert res.error_bound_centre == pytest.approx(error_analysis.theta0_closed_form_at_zero(16.0, 20.0, "square"))
    assert res.error_bound_worst >= res.error_bound_theta_max >= res.error_bound_centre
    # the sharp worst case (docs/theory.md §6) beside the paper's bound: equal on the axis, smaller off it
    sharp = error_analysis.bounds_at_points(np.linspace(0, sx, 65)[None, :], np.linspace(0, sy, 65)[:, None], 16.0,
                                            20.0, "square").relative_one_sided
    assert res.error_sharp_worst == pytest.approx(float(sharp.max()))
    assert res.error_sharp_worst < res.error_bound_worst


def test_scan_time_composition() -> None:
    plan = make_plan()
    res = P.evaluate(plan)
    nx, ny = res.x.count, res.y.count
    h, g = plan.filter.spacing_mm, plan.gantry
    t = lambda axis: P.trapezoid_time(h, g.speed_mm_s[axis], g.accel_mm_s2[axis])  # noqa: E731
    x_fast = ny * (nx - 1) * t(0) + (ny - 1) * t(1)
    y_fast = nx * (ny - 1) * t(1) + (nx - 1) * t(0)
    assert res.move_s == pytest.approx(min(x_fast, y_fast))
    assert res.fast_axis == ("x" if x_fast <= y_fast else "y")
    n = nx * ny
    assert res.settle_s == pytest.approx(n * 0.150)
    assert res.exposure_s == pytest.approx(n * 2 * 11100e-6)
    assert res.readout_s == pytest.approx(n * 2 * 3 * 30000e-6)
    assert res.total_s == pytest.approx(2 * (res.move_s + res.settle_s + res.exposure_s + res.readout_s))
    assert res.data_bytes == 2 * n * 2 * 3 * 640 * 480 * 12 // 8


def test_single_position_has_no_moves() -> None:
    # a box filter (support ±h/2) close to a tiny source: only the position under the source receives light
    box = replace(FILTER, basis="box", dual="exact", dual_support=(-0.5, 0.5), spacing_mm=100.0, distance_mm=50.0)
    res = P.evaluate(make_plan(source=P.SourceSpec(0.1, 0.1, 0.01), filter=box))
    assert (res.x.count, res.y.count) == (1, 1) and res.move_s == 0.0
    # any dual reaching ±2h lights at least the positions -2..2 around the source
    res = P.evaluate(make_plan(source=P.SourceSpec(0.1, 0.1, 0.01), filter=replace(box, dual_support=(-2.0, 2.0))))
    assert res.x.count == 5


def test_toml_round_trip(tmp_path: Path) -> None:
    plan = make_plan()
    path, res = planner_io.write_plan(tmp_path / "plan.toml", plan)
    doc = tomllib.loads(path.read_text())
    assert doc["derived"]["positions"] == res.positions
    assert doc["derived"]["x"]["count"] == res.x.count
    assert planner_io.load_plan(path) == plan
    doc["derived"]["positions"] = -5  # derived values are ignored on read
    assert planner_io.plan_from_dict(doc) == plan


def test_toml_preset_and_scalar_pairs() -> None:
    doc = {"sensor": {"preset": "imx477"}, "filter": {"basis": "hat", "dual": "exact", "dual_support": [-3, 3],
                                                      "spacing_mm": 5, "distance_mm": 25},
           "source": {"width_mm": 20, "height_mm": 20, "distance_mm": 100}, "gantry": {"speed_mm_s": 30}}
    plan = planner_io.plan_from_dict(doc)
    assert plan.sensor == P.SensorSpec(4056, 3040, 1.55, 1.55)
    assert plan.gantry.speed_mm_s == (30.0, 30.0)


@pytest.mark.parametrize(
    "mutate,message",
    [
        (lambda d: d["sensor"].update(width_px=0), "sensor.width_px"),
        (lambda d: d["sensor"].update(width_px=1.5), "sensor.width_px must be an integer"),
        (lambda d: d["sensor"].update(pich_um=2), "unknown key"),
        (lambda d: d["sensor"].update(preset="nope"), "unknown sensor preset"),
        (lambda d: d["filter"].pop("distance_mm"), "missing filter.distance_mm"),
        (lambda d: d["filter"].update(distance_mm=-1), "filter.distance_mm"),
        (lambda d: d["filter"].update(dual_support=[0.5, 2]), "dual_support"),
        (lambda d: d["filter"].update(spacing_mm="ten"), "must be a number"),
        (lambda d: d["source"].update(distance_mm=0), "source.distance_mm"),
        (lambda d: d["exposure"].update(times_us=[]), "at least one exposure"),
        (lambda d: d["exposure"].update(times_us=[100, -1]), "times_us[1]"),
        (lambda d: d.update(extra={}), "unknown table"),
        (lambda d: d.pop("source"), "missing table [source]"),
    ],
)
def test_invalid_plans(mutate, message: str) -> None:
    doc = planner_io.plan_to_dict(make_plan())
    mutate(doc)
    with pytest.raises(InputError, match=re_escape(message)):
        planner_io.plan_from_dict(doc)


def re_escape(s: str) -> str:
    import re

    return re.escape(s)


def test_load_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read plan"):
        planner_io.load_plan(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sensor\nwidth_px = 3\n")
    with pytest.raises(InputError, match="not valid TOML"):
        planner_io.load_plan(bad)


def test_too_many_positions() -> None:
    with pytest.raises(InputError, match="positions"):
        P.evaluate(make_plan(filter=replace(FILTER, spacing_mm=0.01)))


def test_travel_check_names_the_axis_and_what_fits() -> None:
    res = P.evaluate(make_plan())
    span_x = res.x.last_mm - res.x.first_mm
    P.check_travel(res, {0: (0.0, span_x), 1: (0.0, 1e6)})  # exactly the span: fits
    with pytest.raises(InputError, match=r"axis 0 travels only 0 … "):
        P.check_travel(res, {0: (0.0, span_x - 0.5), 1: (0.0, 1e6)})
    P.check_travel(res, {0: (0.0, span_x), 1: (0.0, 1e6)}, origin_mm=(-res.x.first_mm, 5e5))
    with pytest.raises(InputError, match="outside axis 0's travel"):
        P.check_travel(res, {0: (0.0, span_x), 1: (0.0, 1e6)}, origin_mm=(0.0, 5e5))
