# SPDX-License-Identifier: MIT
"""Plans as TOML (read with tomllib, written with tomli-w) and as plain dicts for --json.

File layout: tables [sensor], [filter], [source], [gantry], [exposure] hold the inputs (docs/planner.md lists every
key); [derived] holds the planner's results for humans and is ignored when a plan is read back."""
from __future__ import annotations

import math
import os
import tomllib
from dataclasses import asdict
from pathlib import Path
from typing import Any

import tomli_w

from filtercam.atomic import atomic_write_text
from filtercam.errors import InputError
from filtercam.optics.planner import (
    SENSOR_PRESETS,
    ExposureSpec,
    FilterSpec,
    GantrySpec,
    Plan,
    PlanResult,
    SensorSpec,
    SourceSpec,
    default_passes,
    evaluate,
    validate,
)

_KEYS: dict[str, set[str]] = {
    "sensor": {"preset", "width_px", "height_px", "pitch_um", "pitch_x_um", "pitch_y_um"},
    "filter": {"basis", "dual", "dual_support", "spacing_mm", "distance_mm"},
    "source": {"width_mm", "height_mm", "distance_mm", "depth_mm", "centre_mm"},
    "gantry": {"speed_mm_s", "accel_mm_s2", "settle_ms"},
    "exposure": {"times_us", "frames", "readout_us", "passes", "bits_per_pixel"},
}
_REQUIRED = {"sensor", "filter", "source"}


def _field(table: dict[str, Any], section: str, key: str, default: Any, want_int: bool) -> Any:
    """table[key] if it is a number (an integer when `want_int`), else `default`; InputError if wrong or missing."""
    if key not in table:
        if default is None:
            raise InputError(f"plan: missing {section}.{key}")
        return default
    v = table[key]
    kinds: tuple[type, ...] = (int,) if want_int else (int, float)
    if isinstance(v, bool) or not isinstance(v, kinds):
        raise InputError(f"plan: {section}.{key} must be {'an integer' if want_int else 'a number'}, got {v!r}")
    return v


def _num(table: dict[str, Any], section: str, key: str, default: float | None = None) -> float:
    return float(_field(table, section, key, default, want_int=False))


def _int(table: dict[str, Any], section: str, key: str, default: int | None = None) -> int:
    return int(_field(table, section, key, default, want_int=True))


def _str(table: dict[str, Any], section: str, key: str) -> str:
    v = table.get(key)
    if not isinstance(v, str) or not v:
        raise InputError(f"plan: {section}.{key} must be a non-empty string, got {v!r}")
    return v


def _pair(table: dict[str, Any], section: str, key: str, default: tuple[float, float]) -> tuple[float, float]:
    """A number (used for both axes) or a list of two numbers."""
    if key not in table:
        return default
    v = table[key]
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v), float(v)
    if (isinstance(v, list) and len(v) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
        return float(v[0]), float(v[1])
    raise InputError(f"plan: {section}.{key} must be a number or a list of two numbers, got {v!r}")


def sensor_from_table(t: dict[str, Any]) -> SensorSpec:
    """[sensor]: a preset name, or width_px/height_px with pitch_um (or pitch_x_um and pitch_y_um)."""
    if "preset" in t:
        name = _str(t, "sensor", "preset").lower()
        if name not in SENSOR_PRESETS:
            raise InputError(f"plan: unknown sensor preset {name!r} (known: {', '.join(sorted(SENSOR_PRESETS))})")
        w, hgt, pitch = SENSOR_PRESETS[name]
        defaults: dict[str, Any] = {"width_px": w, "height_px": hgt, "pitch_x_um": pitch, "pitch_y_um": pitch}
        t = {**defaults, **{k: v for k, v in t.items() if k != "preset"}}
    if "pitch_um" in t:
        p = _num(t, "sensor", "pitch_um")
        t = {**t, "pitch_x_um": t.get("pitch_x_um", p), "pitch_y_um": t.get("pitch_y_um", p)}
    return SensorSpec(_int(t, "sensor", "width_px"), _int(t, "sensor", "height_px"),
                      _num(t, "sensor", "pitch_x_um"), _num(t, "sensor", "pitch_y_um"))


def plan_from_dict(doc: dict[str, Any]) -> Plan:
    """Build and validate a Plan from the parsed TOML document."""
    for section in doc:
        if section != "derived" and section not in _KEYS:
            raise InputError(f"plan: unknown table [{section}]")
    for section in _REQUIRED:
        if not isinstance(doc.get(section), dict):
            raise InputError(f"plan: missing table [{section}]")
    for section, keys in _KEYS.items():
        table = doc.get(section, {})
        if not isinstance(table, dict):
            raise InputError(f"plan: [{section}] must be a table")
        unknown = sorted(set(table) - keys)
        if unknown:
            raise InputError(f"plan: unknown key(s) in [{section}]: {', '.join(unknown)}")
    f, s, g, e = doc["filter"], doc["source"], doc.get("gantry", {}), doc.get("exposure", {})
    support = _pair(f, "filter", "dual_support", (math.nan, math.nan))
    times = e.get("times_us", list(ExposureSpec.times_us))
    if not isinstance(times, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                               for x in times):
        raise InputError(f"plan: exposure.times_us must be a list of numbers, got {times!r}")
    gd, ed = GantrySpec(), ExposureSpec()
    plan = Plan(
        sensor=sensor_from_table(doc["sensor"]),
        filter=FilterSpec(_str(f, "filter", "basis"), _str(f, "filter", "dual"), support,
                          _num(f, "filter", "spacing_mm"), _num(f, "filter", "distance_mm")),
        source=SourceSpec(_num(s, "source", "width_mm"), _num(s, "source", "height_mm"),
                          _num(s, "source", "distance_mm"), _num(s, "source", "depth_mm", 0.0),
                          _pair(s, "source", "centre_mm", (0.0, 0.0))),
        gantry=GantrySpec(_pair(g, "gantry", "speed_mm_s", gd.speed_mm_s),
                          _pair(g, "gantry", "accel_mm_s2", gd.accel_mm_s2),
                          _num(g, "gantry", "settle_ms", gd.settle_ms)),
        exposure=ExposureSpec(tuple(float(x) for x in times), _int(e, "exposure", "frames", ed.frames),
                              _num(e, "exposure", "readout_us", ed.readout_us),
                              _int(e, "exposure", "passes", default_passes(_str(f, "filter", "basis"))),
                              _int(e, "exposure", "bits_per_pixel", ed.bits_per_pixel)),
    )
    validate(plan)
    return plan


def load_plan(path: str | os.PathLike[str]) -> Plan:
    """Read a plan TOML file; InputError for unreadable files, TOML syntax errors and invalid values."""
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise InputError(f"cannot read plan {path}: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"plan {path} is not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"plan {path} is not UTF-8 text (byte {exc.start}): save it as UTF-8") from exc
    return plan_from_dict(doc)


def plan_to_dict(plan: Plan, result: PlanResult | None = None) -> dict[str, Any]:
    """The plan's inputs (and, if given, its derived results) as TOML/JSON-ready tables."""
    doc: dict[str, Any] = {
        "sensor": asdict(plan.sensor),
        "filter": {**asdict(plan.filter), "dual_support": list(plan.filter.dual_support)},
        "source": {**asdict(plan.source), "centre_mm": list(plan.source.centre_mm)},
        "gantry": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(plan.gantry).items()},
        "exposure": {**asdict(plan.exposure), "times_us": list(plan.exposure.times_us)},
    }
    if result is not None:
        derived: dict[str, Any] = {k: v for k, v in asdict(result).items() if not isinstance(v, dict)}
        derived = {k: list(v) if isinstance(v, tuple) else v for k, v in derived.items()}
        derived["positions"] = result.positions
        derived["x"] = asdict(result.x)
        derived["y"] = asdict(result.y)
        doc["derived"] = derived
    return doc


def write_plan(path: str | os.PathLike[str], plan: Plan) -> tuple[Path, PlanResult]:
    """Evaluate and write a plan (inputs + [derived]) atomically."""
    result = evaluate(plan)
    header = ("filtercam scan plan (docs/planner.md). Inputs in [sensor] [filter] [source] [gantry] [exposure];\n"
              "[derived] is recomputed by `filtercam plan --from FILE` and ignored when read.")
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    return atomic_write_text(path, comment + "\n" + tomli_w.dumps(plan_to_dict(plan, result))), result
