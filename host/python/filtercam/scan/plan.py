# SPDX-License-Identifier: MIT
"""The scan plan: the planner's TOML (docs/planner.md) plus a [scan] table that says how to run it (docs/scans.md).

[scan] keys (all optional):
  grid        [nx, ny] positions, centred on the source (default: the planner's covering grid)
  order       "serpentine" | "raster"
  approach_mm every move ends in +x and +y over this distance (backlash-free positioning; the controller's
              one-sided approach, CONFIGURE_AXIS backlash_um, at most 10 mm); 0 disables
  split       "offset" | "posneg": the film passes realising the signed dual (docs/masks.md)
  pass_change "slide" (a filter slide on the controller's aux output) | "prompt" (the operator changes the film)
  slide_output aux output index of the slide, 0..3
  controller  "sim" (in-process simulator, virtual time) | "sim:realtime" | "usb" | "socket:PATH"
  calibration ["dark"]: before the first position, dark_frames brackets (default 16) with the light source off
              (light_off = "prompt": the operator switches it; "aux": a relay on aux output light_output, 1 = on),
              averaged into a dark map with its variance that sets the camera calibration's dark current for the
              merge (docs/scans.md, "Dark frames"); a bracket of one exposure
  dark_current_e_s  the simulated sensor's dark current (e-/s per pixel, default 0)
  camera      camera URI; "sim:" is the simulated camera of the in-process simulator ("sim" controllers only);
              "v4l2:…" / "libcamera:…" need camera_calibration
  camera_calibration  a camera calibration file (`filtercam camera calibrate`, docs/hdr.md) of a real camera
  camera_trigger      how a real camera follows the controller's trigger: "external" (each edge starts an exposure
              of the set length), "pulse-width" (the pulse is the exposure) or "free-run" (the camera is not told:
              a sensor hard-wired to the trigger line, a v4l2loopback fed per pulse)
  trigger     who fires the exposure brackets: "controller" (its trigger output, after each settled move) or
              "gpio" (the host, on the GPIO line gpio_trigger, after each settled move)
  gpio_trigger  {chip = "gpiochip0", line = "CAM_TRIGGER", active_low = false}: the host's trigger output line
              (filtercam/gpio.h TRIGGER role; chip a path, gpiochipN name or label, line its name); required with
              trigger = "gpio"
  gpio_strobe the camera's strobe input line, same form (optional): frames are then matched to its edges' kernel
              timestamps instead of the host's own pulse times
  sim_trigger_input  the line the simulated camera follows with trigger = "gpio" (same form; a test jig's line
              wired to gpio_trigger, sim/umockdev/run_gpio.py)
  calibration ["dark"] steps before the scan (none with the simulated camera, whose sensor is ideal)
  head_calibration  a geometry calibration file (`filtercam calibrate geometry`): moves corrected for the measured
              gantry, referenced by id in the manifest, its d, pitch and filter offset used by `reconstruct`; or a
              filter calibration (`filtercam calibrate filter`, which names the geometry file it was measured with):
              its film also corrects the reconstruction (Gram system, docs/calibration.md §2)
  output      the data set folder
  origin_mm   [x, y] gantry coordinates of the grid centre
  travel_mm   [x, y] axis travel (every position, approach included, must lie inside [1, travel])
  raw_frames  true: also keep every raw frame of each bracket in the data set (raw/<pass>/mMMM_nNNN.exr)
  seed        the simulator's noise seed
  full_well_e, read_noise_e  the simulated sensor's noise
"""
from __future__ import annotations

import functools
import hashlib
import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from filtercam.errors import InputError
from filtercam.optics import planner, planner_io
from filtercam.optics.planner import trapezoid_time
from filtercam.optics.reconstruct import ScanGeometry

if TYPE_CHECKING:
    from filtercam.optics.geometry_fit import HeadGeometry

ORDERS = ("serpentine", "raster")
SPLITS = ("offset", "posneg")
PASS_CHANGES = ("slide", "prompt")
CALIBRATIONS = ("dark",)
CAMERA_TRIGGERS = ("external", "pulse-width", "free-run")
TRIGGER_SOURCES = ("controller", "gpio")
LIGHT_OFF = ("prompt", "aux")
_SCAN_KEYS = {"grid", "order", "approach_mm", "split", "pass_change", "slide_output", "controller", "camera",
              "calibration", "output", "origin_mm", "travel_mm", "raw_frames", "seed", "full_well_e", "read_noise_e",
              "head_calibration", "camera_calibration", "camera_trigger", "trigger", "gpio_trigger", "gpio_strobe",
              "sim_trigger_input", "dark_frames", "light_off", "light_output", "dark_current_e_s"}
_LINE_KEYS = {"chip", "line", "active_low"}


@dataclass(frozen=True)
class GpioLine:
    """A GPIO line by chip (path, gpiochipN name or label) and line name (filtercam/gpio.h)."""

    chip: str
    line: str
    active_low: bool = False

    def spec(self) -> tuple[str, str, bool]:
        return self.chip, self.line, self.active_low

    def describe(self) -> str:
        return f"{self.line} on {self.chip}" + (" (active low)" if self.active_low else "")

    def record(self) -> dict[str, Any]:
        return {"chip": self.chip, "line": self.line, "active_low": self.active_low}


@dataclass(frozen=True)
class ScanSpec:
    grid: tuple[int, int] | None = None
    order: str = "serpentine"
    approach_mm: float = 0.5
    split: str = "offset"
    pass_change: str = "slide"
    slide_output: int = 0
    controller: str = "sim"
    camera: str = "sim:"
    calibration: tuple[str, ...] = ()
    output: str = "scan-output"
    origin_mm: tuple[float, float] = (60.0, 60.0)
    travel_mm: tuple[float, float] = (120.0, 120.0)
    raw_frames: bool = False
    seed: int = 1
    full_well_e: float = 20000.0
    read_noise_e: float = 5.0
    head_calibration: str = ""
    camera_calibration: str = ""
    camera_trigger: str = "external"
    trigger: str = "controller"
    gpio_trigger: GpioLine | None = None
    gpio_strobe: GpioLine | None = None
    sim_trigger_input: GpioLine | None = None

    dark_frames: int = 16
    light_off: str = "prompt"
    light_output: int = 1
    dark_current_e_s: float = 0.0

    def trigger_record(self) -> dict[str, Any]:
        """Where the brackets' trigger pulses come from (the manifest's camera.trigger_source)."""
        if self.trigger == "controller":
            return {"kind": "controller"}
        assert self.gpio_trigger is not None
        return {"kind": "gpio", "line": self.gpio_trigger.record(),
                "strobe": self.gpio_strobe.record() if self.gpio_strobe else None,
                "matched_by": "strobe edges" if self.gpio_strobe else "host pulse times"}


@dataclass(frozen=True)
class Position:
    """One visit: the pass, the grid index (m, n) and the filter centre (x, y) on S in mm (grid centre = 0)."""

    pass_name: str
    m: int
    n: int
    x_mm: float
    y_mm: float

    @property
    def key(self) -> str:
        return f"{self.pass_name}/m{self.m:03d}_n{self.n:03d}"


@dataclass(frozen=True)
class ScanPlan:
    plan: planner.Plan
    scan: ScanSpec
    text: str  # the TOML as given (stored in the manifest: the data set says what was asked for)

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    @property
    def grid(self) -> tuple[int, int]:
        if self.scan.grid is not None:
            return self.scan.grid
        res = planner.evaluate(self.plan)
        return res.x.count, res.y.count

    @property
    def passes(self) -> tuple[str, ...]:
        """The film passes in scan order (a box basis has a non-negative dual: one pass)."""
        if self.plan.filter.basis == "box":
            return ("positive",)
        return ("offset", "open") if self.scan.split == "offset" else ("positive", "negative")

    @functools.cached_property
    def head(self) -> tuple[HeadGeometry, str] | None:
        """The head geometry the moves are corrected for and the id of the head calibration (scan.head_calibration:
        a geometry calibration, or a filter calibration with or without the geometry it refers to — without, the
        nominal geometry), or None. A measured film of another filter than the plan's is refused."""
        if not self.scan.head_calibration:
            return None
        from filtercam.optics import geometry_fit
        from filtercam.optics.calibration_io import load_head

        path = Path(self.scan.head_calibration)
        cal = load_head(path)
        f = self.plan.filter
        cal.check_filter(path, f.basis, f.dual_support, f.spacing_mm)
        nominal = geometry_fit.HeadGeometry(f.distance_mm, self.plan.sensor.pitch_x_um * 1e-3)
        return cal.geometry or nominal, cal.id

    def geometry(self) -> ScanGeometry:
        nx, ny = self.grid
        h, s = self.plan.filter.spacing_mm, self.plan.sensor
        return ScanGeometry(h=h, d=self.plan.filter.distance_mm, pitch_x=s.pitch_x_um * 1e-3,
                            pitch_y=s.pitch_y_um * 1e-3, x0=-0.5 * (nx - 1) * h, y0=-0.5 * (ny - 1) * h)

    def positions(self) -> Iterator[Position]:
        """Every visit in the order the sequencer makes them: pass by pass, rows along x."""
        nx, ny = self.grid
        g = self.geometry()
        for p in self.passes:
            for n in range(ny):
                backwards = self.scan.order == "serpentine" and n % 2 == 1
                for i in range(nx):
                    m = nx - 1 - i if backwards else i
                    yield Position(p, m, n, g.x0 + m * g.h, g.y0 + n * g.h)


def _table(doc: dict[str, Any]) -> ScanSpec:
    t = doc.get("scan", {})
    if not isinstance(t, dict):
        raise InputError("plan: [scan] must be a table")
    unknown = sorted(set(t) - _SCAN_KEYS)
    if unknown:
        raise InputError(f"plan: unknown key(s) in [scan]: {', '.join(unknown)} "
                         f"(allowed: {', '.join(sorted(_SCAN_KEYS))})")
    d = ScanSpec()

    def choice(key: str, allowed: tuple[str, ...], default: str) -> str:
        v = t.get(key, default)
        if v not in allowed:
            raise InputError(f"plan: scan.{key} must be one of {', '.join(map(repr, allowed))}, got {v!r}")
        return str(v)

    def number(key: str, default: float, lo: float, hi: float) -> float:
        v = t.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            raise InputError(f"plan: scan.{key} must be a number in [{lo:g}, {hi:g}], got {v!r}")
        return float(v)

    def integer(key: str, default: int, lo: int, hi: int) -> int:
        v = t.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise InputError(f"plan: scan.{key} must be an integer in [{lo}, {hi}], got {v!r}")
        return v

    def string(key: str, default: str) -> str:
        v = t.get(key, default)
        if not isinstance(v, str) or not v:
            raise InputError(f"plan: scan.{key} must be a non-empty string, got {v!r}")
        return v

    grid = t.get("grid")
    if grid is not None and not (isinstance(grid, list) and len(grid) == 2 and
                                 all(isinstance(g, int) and not isinstance(g, bool) and 2 <= g <= 1000 for g in grid)):
        raise InputError(f"plan: scan.grid must be [nx, ny] with integers in [2, 1000], got {grid!r}")
    def pair(key: str, default: tuple[float, float]) -> tuple[float, float]:
        v = t.get(key, list(default))
        if not (isinstance(v, list) and len(v) == 2 and
                all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
            raise InputError(f"plan: scan.{key} must be [x, y] in mm, got {v!r}")
        return float(v[0]), float(v[1])

    def line(key: str) -> GpioLine | None:
        v = t.get(key)
        if v is None:
            return None
        if not isinstance(v, dict) or set(v) - _LINE_KEYS or not {"chip", "line"} <= set(v):
            raise InputError(f"plan: scan.{key} must be a table {{chip = \"gpiochip0\", line = \"NAME\"}} "
                             f"(optional active_low = true), got {v!r}")
        chip, name, low = v["chip"], v["line"], v.get("active_low", False)
        if not (isinstance(chip, str) and chip and isinstance(name, str) and name and isinstance(low, bool)):
            raise InputError(f"plan: scan.{key}: chip and line must be non-empty strings (the chip's path, "
                             f"gpiochipN name or label; the line's name, as gpioinfo shows it), active_low true or "
                             f"false, got {v!r}")
        return GpioLine(chip, name, low)

    trigger = choice("trigger", TRIGGER_SOURCES, d.trigger)
    lines = {k: line(k) for k in ("gpio_trigger", "gpio_strobe", "sim_trigger_input")}
    if trigger == "gpio" and lines["gpio_trigger"] is None:
        raise InputError("plan: scan.trigger = 'gpio' needs scan.gpio_trigger = {chip = \"…\", line = \"…\"}: the "
                         "host's trigger output line")
    if trigger == "controller":
        given = [k for k, v in lines.items() if v is not None]
        if given:
            raise InputError(f"plan: scan.{given[0]} is for the host GPIO trigger; set scan.trigger = 'gpio' "
                             "or remove the key")
    origin, travel = pair("origin_mm", d.origin_mm), pair("travel_mm", d.travel_mm)
    cal = t.get("calibration", list(d.calibration))
    if not isinstance(cal, list) or any(c not in CALIBRATIONS for c in cal):
        raise InputError(f"plan: scan.calibration must be a list of steps from {', '.join(map(repr, CALIBRATIONS))},"
                         f" got {cal!r}")
    raw = t.get("raw_frames", d.raw_frames)
    if not isinstance(raw, bool):
        raise InputError(f"plan: scan.raw_frames must be true or false, got {raw!r}")
    controller = string("controller", d.controller)
    if controller not in ("sim", "sim:realtime", "usb") and not controller.startswith("socket:"):
        raise InputError(f"plan: scan.controller must be 'sim', 'sim:realtime', 'usb' or 'socket:PATH', "
                         f"got {controller!r}")
    return ScanSpec(
        grid=(grid[0], grid[1]) if grid is not None else None, order=choice("order", ORDERS, d.order),
        approach_mm=number("approach_mm", d.approach_mm, 0.0, 10.0), split=choice("split", SPLITS, d.split),
        pass_change=choice("pass_change", PASS_CHANGES, d.pass_change),
        slide_output=integer("slide_output", d.slide_output, 0, 3), controller=controller,
        camera=string("camera", d.camera), calibration=tuple(cal), output=string("output", d.output),
        origin_mm=origin, travel_mm=travel, raw_frames=raw, seed=integer("seed", d.seed, 0, 2**31 - 1),
        full_well_e=number("full_well_e", d.full_well_e, 1.0, 1e9),
        read_noise_e=number("read_noise_e", d.read_noise_e, 0.0, 1e6),
        head_calibration=string("head_calibration", d.head_calibration) if "head_calibration" in t else "",
        camera_calibration=string("camera_calibration", "") if "camera_calibration" in t else "",
        camera_trigger=choice("camera_trigger", CAMERA_TRIGGERS, d.camera_trigger), trigger=trigger,
        gpio_trigger=lines["gpio_trigger"], gpio_strobe=lines["gpio_strobe"],
        sim_trigger_input=lines["sim_trigger_input"],
        dark_frames=integer("dark_frames", d.dark_frames, 2, 10000),
        light_off=choice("light_off", LIGHT_OFF, d.light_off),
        light_output=integer("light_output", d.light_output, 0, 3),
        dark_current_e_s=number("dark_current_e_s", d.dark_current_e_s, 0.0, 1e9))


def parse(text: str, origin: str = "plan") -> ScanPlan:
    """A scan plan from TOML text; InputError naming the bad key (and the allowed values) otherwise."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{origin} is not valid TOML: {e}") from None
    scan = _table(doc)
    base = planner_io.plan_from_dict({k: v for k, v in doc.items() if k != "scan"})
    sp = ScanPlan(base, scan, text)
    _ = sp.head  # a bad head calibration file is refused before anything moves
    if scan.camera == "sim:":
        if scan.controller not in ("sim", "sim:realtime"):
            raise InputError(f"plan: the simulated camera ('sim:') follows only the in-process simulated controller "
                             f"('sim' or 'sim:realtime'), got controller {scan.controller!r}")
        if scan.camera_calibration:
            raise InputError("plan: scan.camera_calibration is for a real camera; the simulated camera is "
                             "calibrated by its own sensor model — remove the key")
        if scan.trigger == "gpio" and scan.sim_trigger_input is None:
            raise InputError("plan: with scan.trigger = 'gpio' the simulated camera needs scan.sim_trigger_input = "
                             "{chip = \"…\", line = \"…\"}: the line wired to scan.gpio_trigger that it follows")
    elif scan.sim_trigger_input is not None:
        raise InputError("plan: scan.sim_trigger_input is the simulated camera's input; a real camera is wired to "
                         "scan.gpio_trigger — remove the key")
    elif not scan.camera.startswith(("v4l2:", "libcamera:")):
        raise InputError(f"plan: scan.camera must be 'sim:' or a 'v4l2:…' / 'libcamera:…' URI, got {scan.camera!r}")
    elif not scan.camera_calibration:
        raise InputError(f"plan: scan.camera {scan.camera!r} needs scan.camera_calibration = \"FILE.exr\" (a "
                         "calibration written by `filtercam camera calibrate`, docs/hdr.md): the scan merges raw "
                         "brackets with it")
    if scan.dark_current_e_s and scan.camera != "sim:":
        raise InputError("plan: scan.dark_current_e_s is the simulated sensor's; a real camera has its own — remove "
                         "the key")
    if "dark" in scan.calibration:
        if len(base.exposure.times_us) * base.exposure.frames != 1:
            raise InputError(f"plan: scan.calibration = ['dark'] needs a bracket of one exposure (exposure.times_us "
                             f"has {len(base.exposure.times_us)} x {base.exposure.frames} frame(s)): the dark map's "
                             "variance is propagated through a one-frame merge only")
        if scan.light_off == "aux" and scan.pass_change == "slide" and scan.light_output == scan.slide_output \
                and len(sp.passes) > 1:
            raise InputError(f"plan: scan.light_output {scan.light_output} is the filter slide's aux output "
                             "(scan.slide_output); give the light's relay another output 0..3")
    if scan.split == "posneg" and len(sp.passes) > 1:
        raise InputError("plan: scan.split = 'posneg' cannot be simulated yet (the forward model has no clipped "
                         "filter profile); use 'offset'")
    nx, ny = sp.grid
    if nx * ny > planner.MAX_POSITIONS:
        raise InputError(f"plan: {nx} x {ny} positions exceed the limit of {planner.MAX_POSITIONS}")
    g = sp.geometry()
    for axis, first, count in ((0, g.x0, nx), (1, g.y0, ny)):
        lo = scan.origin_mm[axis] + first - scan.approach_mm
        hi = scan.origin_mm[axis] - first
        if lo < 1.0 or hi > scan.travel_mm[axis]:
            raise InputError(f"plan: the positions along {'xy'[axis]} span {lo:g} .. {hi:g} mm of the gantry "
                             f"(scan.origin_mm, scan.grid, approach included), outside its travel 1 .. "
                             f"{scan.travel_mm[axis]:g} mm (scan.travel_mm)")
    return sp


def load(path: str | Path) -> ScanPlan:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"cannot read plan {path}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise InputError(f"plan {path} is not UTF-8 text") from None
    return parse(text, f"plan {path}")


def physical_minimum_s(sp: ScanPlan, todo: list[Position], start: tuple[float, float] | None = None) -> float:
    """Moves + settle + exposures + readout for the visits `todo`, starting at `start` (grid coordinates, mm; None:
    at the first visit): the time no sequencer can beat on this gantry (homing and film changes excluded). Both axes
    move at once (a move lasts as long as its slower axis); a visit that arrives moving in −x or −y first goes
    approach_mm beyond the target (the reversing axis stops there; nothing settles). A frame's readout comes before
    the next exposure; the last frame's overlaps the next move (its exposure is over when its pulse ends, and the
    head may leave then), and the scan's very last readout ends the scan."""
    g, e = sp.plan.gantry, sp.plan.exposure
    a = sp.scan.approach_mm

    def move_s(frm: tuple[float, float], to: tuple[float, float]) -> float:
        return max(trapezoid_time(abs(t - f), g.speed_mm_s[i], g.accel_mm_s2[i]) if t != f else 0.0
                   for i, (f, t) in enumerate(zip(frm, to)))

    total, here = 0.0, start
    for p in todo:
        target = (p.x_mm, p.y_mm)
        if here is not None:
            if a > 0 and any(t < f for f, t in zip(here, target)):
                pre = tuple(t - a if t < f else t for f, t in zip(here, target))
                total += move_s(here, (pre[0], pre[1])) + move_s((pre[0], pre[1]), target)
            else:
                total += move_s(here, target)
        here = target
        total += (g.settle_ms * 1e-3 + e.frames * sum(e.times_us) * 1e-6
                  + (e.frames * len(e.times_us) - 1) * e.readout_us * 1e-6)
    return total + (e.readout_us * 1e-6 if todo else 0.0)


def check_lines(sp: ScanPlan, folder: str | None = None) -> list[str]:
    """What `filtercam plan --check` prints: what the scan does, its data volume and how long it should take."""
    nx, ny = sp.grid
    visits = list(sp.positions())
    s, e, sc = sp.plan.sensor, sp.plan.exposure, sp.scan
    per_file = s.width_px * s.height_px * 2 * 4  # E and var, float32, before compression
    raw = len(visits) * e.frames * len(e.times_us) * s.width_px * s.height_px * e.bits_per_pixel // 8
    minimum = physical_minimum_s(sp, visits)
    change = (f"filter slide on aux output {sc.slide_output}" if sc.pass_change == "slide"
              else "operator prompt (the scan waits)")
    if sc.gpio_trigger is None:
        trigger = "the controller's trigger output, fired after each settled move; frames matched by controller time"
    else:
        trigger = (f"host GPIO line {sc.gpio_trigger.describe()}, pulsed after each settled move; frames matched by "
                   + (f"the strobe edges of {sc.gpio_strobe.describe()}" if sc.gpio_strobe
                      else "the host's pulse times")
                   + (f"; the simulated camera follows {sc.sim_trigger_input.describe()}"
                      if sc.sim_trigger_input else ""))
    return [
        f"grid          {nx} x {ny} positions, h = {sp.plan.filter.spacing_mm:g} mm, {sc.order} rows along x, "
        f"each move ends approaching from -x/-y over {sc.approach_mm:g} mm",
        f"passes        {', '.join(sp.passes)} ({sc.split} split of the {sp.plan.filter.basis} dual); film change by "
        f"{change}",
        f"per position  settle {sp.plan.gantry.settle_ms:g} ms, bracket {', '.join(f'{t:g}' for t in e.times_us)} us"
        f" x {e.frames} frame(s), readout {e.readout_us:g} us",
        f"devices       controller {sc.controller}, camera {sc.camera}, "
        f"calibration {', '.join(sc.calibration) or 'none'}",
        f"trigger       {trigger}",
        f"output        {folder or sc.output}: {len(visits)} OpenEXR files (E + variance, float, at most "
        f"{len(visits) * per_file / 1e6:.2f} MB before compression)"
        + (f" + raw frames {raw / 1e6:.2f} MB" if sc.raw_frames else ""),
        f"duration      at least {minimum:.1f} s (moves, settle, exposures and readout; homing and film changes "
        "not included)",
    ]
