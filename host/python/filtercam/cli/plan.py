# SPDX-License-Identifier: MIT
"""`filtercam plan`: field of view, error bound, coverage grid and scan time of a Setup-3 scan (docs/planner.md)."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import click

from filtercam.errors import InputError

if TYPE_CHECKING:
    from filtercam.optics.planner import Plan, PlanResult
    from filtercam.optics.sensitivity import Prediction, Tolerances


def parse_numbers(text: str, what: str, count: int | None = None, sep: str = ",") -> list[float]:
    """'1,2,3' → [1.0, 2.0, 3.0]; InputError naming `what` otherwise."""
    try:
        values = [float(v) for v in text.lower().split(sep)]
    except ValueError:
        raise InputError(f"{what}: expected numbers separated by '{sep}', got {text!r}") from None
    if count is not None and len(values) not in (1, count):
        raise InputError(f"{what}: expected 1 or {count} values, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{what}: values must be finite, got {text!r}")
    return values * count if count is not None and len(values) == 1 else values


def sensor_table(sensor: str, pitch_um: str | None) -> dict[str, object]:
    """--sensor PRESET, or --sensor WxH with --pitch-um P[xQ], as a [sensor] table."""
    from filtercam.optics.planner import SENSOR_PRESETS

    if sensor.lower() in SENSOR_PRESETS:
        table: dict[str, object] = {"preset": sensor.lower()}
        if pitch_um is not None:
            px, py = parse_numbers(pitch_um, "--pitch-um", 2, "x")
            table.update(pitch_x_um=px, pitch_y_um=py)
        return table
    try:
        w_text, h_text = sensor.lower().split("x")
        w, h = int(w_text), int(h_text)
    except ValueError:
        raise InputError(f"--sensor: expected a preset ({', '.join(sorted(SENSOR_PRESETS))}) or WIDTHxHEIGHT "
                         f"in pixels, got {sensor!r}") from None
    if pitch_um is None:
        raise InputError("--pitch-um is required with --sensor WIDTHxHEIGHT")
    px, py = parse_numbers(pitch_um, "--pitch-um", 2, "x")
    return {"width_px": w, "height_px": h, "pitch_x_um": px, "pitch_y_um": py}


def dual_support_for(basis: str, dual: str, support: float | None) -> tuple[float, float]:
    """The dual's support in units of h: symmetric --support width, else from the bases library."""
    if support is not None:
        if not (math.isfinite(support) and support > 0):
            raise InputError(f"--support must be a positive width in units of h, got {support!r}")
        return -0.5 * support, 0.5 * support
    from filtercam.optics.dual_filters import resolve_dual

    return resolve_dual(basis, dual, None).support


def _fmt_time(seconds: float) -> str:
    h, rem = divmod(seconds, 3600.0)
    m, s = divmod(rem, 60.0)
    return f"{int(h)} h {int(m):02d} min {s:04.1f} s" if h else f"{int(m)} min {s:04.1f} s"


def human_report(plan: Plan, res: PlanResult) -> list[str]:
    """Lines of the human-readable plan report."""
    f, s = plan.filter, plan.sensor
    sx, sy = s.half_size_mm
    return [
        f"sensor        {s.width_px} x {s.height_px} px, pitch {s.pitch_x_um:g} x {s.pitch_y_um:g} um "
        f"({2 * sx:.2f} x {2 * sy:.2f} mm)",
        f"filter        {f.basis} / {f.dual}, support [{f.dual_support[0]:g}, {f.dual_support[1]:g}] h = "
        f"{res.filter_width_mm:g} mm, h = {f.spacing_mm:g} mm, d = {f.distance_mm:g} mm",
        f"field of view {res.fov_deg[0]:.2f} x {res.fov_deg[1]:.2f} deg (pixel directions), "
        f"theta_max {res.theta_max_deg:.2f} deg, acceptance +-{res.acceptance_deg[0]:.1f} x "
        f"+-{res.acceptance_deg[1]:.1f} deg",
        f"approx. error E_r centre {100 * res.error_bound_centre:.2f}%, at theta_max "
        f"{100 * res.error_bound_theta_max:.2f}%, worst {100 * res.error_bound_worst:.2f}% "
        f"(sharp worst case {100 * res.error_sharp_worst:.2f}%; approximate reconstruction only)",
        f"positions     {res.x.count} x {res.y.count} = {res.positions}: x {res.x.first_mm:g} .. {res.x.last_mm:g} mm, "
        f"y {res.y.first_mm:g} .. {res.y.last_mm:g} mm (step {f.spacing_mm:g} mm)",
        f"scan time     {_fmt_time(res.total_s)} for {plan.exposure.passes} pass(es): per pass moves "
        f"{res.move_s:.1f} s (fast axis {res.fast_axis}), settle {res.settle_s:.1f} s, exposure "
        f"{res.exposure_s:.1f} s, readout {res.readout_s:.1f} s",
        f"raw data      {res.data_bytes / 1e9:.2f} GB",
    ]


def sensitivity_report(rows: list[Prediction]) -> list[str]:
    """The tolerance table: tolerance given → predicted relative light-field error, and which one dominates."""
    from filtercam.optics.sensitivity import COMBINED

    lines = ["tolerances    predicted light-field error on the reference scene (docs/calibration.md §7):"]
    for r in rows:
        lines.append(f"  {r.parameter:<16} {r.tolerance:>8g} {r.unit:<4} -> {100 * r.relative_error:.3g}%")
    worst = max((r for r in rows if r.parameter not in COMBINED), key=lambda r: r.relative_error)
    lines.append(f"  dominant: {worst.parameter}")
    return lines


def predictions(the_plan: Plan, tol: Tolerances) -> list[Prediction]:
    """The tolerances' predicted light-field errors for the plan's filter (validated first)."""
    from filtercam.optics import sensitivity

    f = the_plan.filter
    sensitivity.check_tolerances(tol, f.spacing_mm, f.distance_mm)
    scene = sensitivity.reference_scene(f.basis, f.dual, f.dual_support, f.spacing_mm,  # type: ignore[arg-type]
                                        f.distance_mm)
    return sensitivity.predict(scene, tol)


def gantry_travel() -> dict[int, tuple[float, float]]:
    """Soft limits (mm) of axes 0 and 1 of the connected controller."""
    from filtercam.gantry import Gantry
    from filtercam.transport_choice import choose

    c = choose(None, None)
    with Gantry.open(serial=c.serial, transport=c.transport) as g:
        travel = {}
        for axis in (0, 1):
            cfg = g.axis_config(axis)
            if cfg is None:
                raise InputError(f"axis {axis} of the controller is not configured: `filtercam gantry axis configure`")
            travel[axis] = (cfg["travel_min_mm"], cfg["travel_max_mm"])
        return travel


@click.command("plan")
@click.option("--from", "from_file", type=click.Path(dir_okay=False, path_type=Path),
              help="Read the plan from a TOML file (other options are then not allowed).")
@click.option("--sensor", help="Sensor preset (imx477, imx219, ov5647, imx174) or WIDTHxHEIGHT in pixels.")
@click.option("--pitch-um", help="Pixel pitch in um (P or PxQ); required with WIDTHxHEIGHT.")
@click.option("--basis", help="Reconstruction basis: box, hat, bell, bspline2, bspline3.")
@click.option("--dual", default="compact", show_default=True, help="Dual filter: exact or compact.")
@click.option("--support", type=float, help="Width of the dual's support in units of h (default: from the dual).")
@click.option("--spacing", type=float, help="Position spacing h in mm.")
@click.option("--distance", type=float, help="Filter-to-sensor distance d in mm.")
@click.option("--source-size", help="Source width x height in mm, e.g. 100x60.")
@click.option("--source-distance", type=float, help="Distance from S to the source's near face in mm.")
@click.option("--source-depth", type=float, default=0.0, show_default=True, help="Source depth in mm.")
@click.option("--source-centre", default="0,0", show_default=True, help="Source centre X,Y on S in mm.")
@click.option("--speed", default="50", show_default=True, help="Gantry speed in mm/s (V or VX,VY).")
@click.option("--accel", default="200", show_default=True, help="Gantry acceleration in mm/s^2 (A or AX,AY).")
@click.option("--settle-ms", type=float, default=200.0, show_default=True, help="Settle time after each move.")
@click.option("--exposures", default="1000", show_default=True, help="Exposure bracket in us, e.g. 100,1000,10000.")
@click.option("--frames", type=int, default=1, show_default=True, help="Frames per exposure.")
@click.option("--readout-us", type=float, default=50000.0, show_default=True, help="Readout time per frame.")
@click.option("--passes", type=int, help="Mask passes per position (default: 1 for box, else 2).")
@click.option("--check-gantry", is_flag=True,
              help="Check the positions against the travel of the connected controller (found like `filtercam "
                   "gantry`: $FILTERCAM_TRANSPORT, the config file, else the only one).")
@click.option("--origin-mm", default=None, help="With --check-gantry: gantry coordinate X,Y of S's origin (mm).")
@click.option("--tol-d", type=float, help="Tolerance of the filter-sensor distance d in mm (prints the sensitivity).")
@click.option("--tol-offset", type=float, help="Tolerance of the filter's offset over the sensor in mm.")
@click.option("--tol-rotation", type=float, help="Tolerance of the filter's rotation over the sensor in mrad.")
@click.option("--tol-transmission", type=float,
              help="Tolerance of the printed transmission: peak error as a fraction of full transmission.")
@click.option("--out", "out_file", type=click.Path(dir_okay=False, path_type=Path), help="Write the plan as TOML.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.option("--check", "check_file", type=click.Path(dir_okay=False, path_type=Path),
              help="Validate a scan plan (TOML with a [scan] table) and print what the scan does (docs/scans.md).")
def plan(from_file: Path | None, sensor: str | None, pitch_um: str | None, basis: str | None, dual: str,
         support: float | None, spacing: float | None, distance: float | None, source_size: str | None,
         source_distance: float | None, source_depth: float, source_centre: str, speed: str, accel: str,
         settle_ms: float, exposures: str, frames: int, readout_us: float, passes: int | None, check_gantry: bool,
         origin_mm: str | None, tol_d: float | None, tol_offset: float | None, tol_rotation: float | None,
         tol_transmission: float | None, out_file: Path | None, as_json: bool, check_file: Path | None) -> None:
    """Plan a scan: FOV, theta_max, error bound, the positions covering the source, and the scan time."""
    from filtercam.optics import planner, planner_io

    if check_file is not None:
        from filtercam.scan.plan import check_lines, load

        for line in check_lines(load(check_file)):
            click.echo(line)
        return

    if from_file is not None:
        given = [n for n, v in (("--sensor", sensor), ("--basis", basis), ("--spacing", spacing),
                                ("--distance", distance), ("--source-size", source_size)) if v is not None]
        if given:
            raise InputError(f"--from cannot be combined with {', '.join(given)}")
        the_plan = planner_io.load_plan(from_file)
    else:
        missing = [n for n, v in (("--sensor", sensor), ("--basis", basis), ("--spacing", spacing),
                                  ("--distance", distance), ("--source-size", source_size),
                                  ("--source-distance", source_distance)) if v is None]
        if missing:
            raise InputError(f"missing option(s): {', '.join(missing)} (or give --from PLAN.toml)")
        assert sensor is not None and basis is not None and source_size is not None
        planner.check_names(basis, dual)
        width, height = parse_numbers(source_size, "--source-size", 2, "x")
        doc = {
            "sensor": sensor_table(sensor, pitch_um),
            "filter": {"basis": basis, "dual": dual, "dual_support": list(dual_support_for(basis, dual, support)),
                       "spacing_mm": spacing, "distance_mm": distance},
            "source": {"width_mm": width, "height_mm": height, "distance_mm": source_distance,
                       "depth_mm": source_depth, "centre_mm": parse_numbers(source_centre, "--source-centre", 2)},
            "gantry": {"speed_mm_s": parse_numbers(speed, "--speed", 2),
                       "accel_mm_s2": parse_numbers(accel, "--accel", 2), "settle_ms": settle_ms},
            "exposure": {"times_us": parse_numbers(exposures, "--exposures"), "frames": frames,
                         "readout_us": readout_us,
                         "passes": passes if passes is not None else planner.default_passes(basis)},
        }
        the_plan = planner_io.plan_from_dict(doc)
    from filtercam.optics.sensitivity import Tolerances

    tol = Tolerances(tol_d, tol_offset, None if tol_rotation is None else 1e-3 * tol_rotation, tol_transmission)
    sensitivity = predictions(the_plan, tol) if tol.given() else None  # validated before anything is written
    xy = None if origin_mm is None else parse_numbers(origin_mm, "--origin-mm", 2)
    origin = None if xy is None else (xy[0], xy[1])
    if origin is not None and not check_gantry:
        raise InputError("--origin-mm needs --check-gantry")
    if check_gantry:
        planner.check_travel(planner.evaluate(the_plan), gantry_travel(), origin)  # before anything is written
    if out_file is not None:
        written, result = planner_io.write_plan(out_file, the_plan)
    else:
        written, result = None, planner.evaluate(the_plan)
    if as_json:
        out = planner_io.plan_to_dict(the_plan, result)
        out["written"] = str(written) if written else None
        if sensitivity is not None:
            out["sensitivity"] = [{"parameter": r.parameter, "tolerance": r.tolerance, "unit": r.unit,
                                   "relative_error": r.relative_error} for r in sensitivity]
        click.echo(json.dumps(out, indent=2))
        return
    for line in human_report(the_plan, result) + (sensitivity_report(sensitivity) if sensitivity else []):
        click.echo(line)
    if written is not None:
        click.echo(f"wrote {written}")

