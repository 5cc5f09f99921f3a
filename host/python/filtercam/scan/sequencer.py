# SPDX-License-Identifier: MIT
"""The sequencer: runs a scan plan into a data set (docs/scans.md).

The thin driver of the C sequencer core (filtercam/sequencer.h, bound as _core.SequencerHandle): per position it
moves (every axis approaching from below over scan.approach_mm: the controller's one-sided approach), settles,
fires the exposure bracket through the controller's trigger, captures through the camera API, matches every frame
to its trigger pulse (controller time and sequence; a mismatch or a missing frame is fired again, never accepted),
merges the bracket (HDR, with the camera's calibration) and hands it to this module's writer on its worker thread,
which writes the OpenEXR file (atomically) and journals it (fsynced) while the next move runs. abort() (or Ctrl-C
in the CLI) stops after the current position with a consistent data set; pause()/unpause() hold between
positions. `resume=True` continues a data set: what the journal lists is kept, a file written but not yet
journaled when the host died is validated and adopted; nothing is measured twice.
"""
from __future__ import annotations

import math
import shlex
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from filtercam import exr
from filtercam.camera import Camera
from filtercam.errors import FiltercamError, InputError
from filtercam.gantry import Gantry
from filtercam.scan import dataset
from filtercam.scan.journal import Journal
from filtercam.scan.plan import Position, ScanPlan, parse
from filtercam.scan.simulated import SimulatedCamera, film_passes

AXIS_X, AXIS_Y = 0, 1
STEPS_PER_MM = 80  # the simulated mechanics (fcsim_config_default): 1.8° motor, 16 microsteps, GT2, 20 teeth
TRIGGER_RETRIES = 3


def _core() -> Any:
    from filtercam import _core

    return _core


class ScanAborted(FiltercamError):
    """The scan stopped before its end (abort, Ctrl-C); the data set is consistent and resumable."""

    exit_code = 130


@dataclass
class Progress:
    done: int
    total: int
    rate_per_s: float
    eta_s: float
    warnings: list[str] = field(default_factory=list)


def software_version() -> str:
    try:
        return version("filtercam")
    except PackageNotFoundError:
        return "unknown"


def new_manifest(sp: ScanPlan, cam: SimulatedCamera | None, identity: dict[str, Any], config: dict[str, Any],
                 calibration_id: str) -> dict[str, Any]:
    """The data set's manifest; `cam` is the simulated scene and sensor (None: a real camera)."""
    g = sp.geometry()
    nx, ny = sp.grid
    f = sp.plan.filter
    films = film_passes(f.basis)
    camera: dict[str, Any] = {"uri": sp.scan.camera, "exposures_us": list(sp.plan.exposure.times_us),
                              "trigger": "external" if cam is not None else sp.scan.camera_trigger,
                              "trigger_source": sp.scan.trigger_record()}
    if cam is not None:
        camera.update(sensor=cam.sensor_uri, gain_e_per_unit=cam.gain, full_well_e=cam.noise.full_well_e,
                      read_noise_e=cam.noise.read_noise_e)
    else:
        camera.update(calibration_file=sp.scan.camera_calibration)
    return {
        "format": dataset.FORMAT,
        "plan_sha256": sp.sha256,
        "plan": sp.text,
        "geometry": {"h_mm": g.h, "d_mm": g.d, "nx": nx, "ny": ny, "x0_mm": g.x0, "y0_mm": g.y0,
                     "pitch_x_mm": g.pitch_x, "pitch_y_mm": g.pitch_y,
                     "convention": "docs/theory.md: head (m, n) at (x0 + m h, y0 + n h) on S, sensor at z = -d"},
        "filter": {"basis": f.basis, "dual": f.dual, "support_h": list(f.dual_support)},
        "sensor": {"width_px": sp.plan.sensor.width_px, "height_px": sp.plan.sensor.height_px,
                   "pitch_x_um": sp.plan.sensor.pitch_x_um, "pitch_y_um": sp.plan.sensor.pitch_y_um},
        "passes": [{"name": p, "sign": films[p].sign, "weight": films[p].weight,
                    "film_scale": films[p].scale} for p in sp.passes],
        "combine": "E_mn = (1/h^2) * sum_p sign_p * weight_p * E_p;  var = (1/h^4) * sum_p weight_p^2 * var_p",
        "positions": [{"key": p.key, "pass": p.pass_name, "m": p.m, "n": p.n, "x_mm": p.x_mm, "y_mm": p.y_mm,
                       "file": dataset.position_file(p.key)} for p in sp.positions()],
        "calibration": {"id": calibration_id, "steps": list(sp.scan.calibration),
                        **({"dark": {"file": dataset.DARK_MAP, "frames": sp.scan.dark_frames,
                                     "light_off": sp.scan.light_off,
                                     "use": "dark_rate := (mean - black) / t at the bracket's one exposure t; "
                                            "var += (var / frames) / (gain flat t)^2"}}
                           if "dark" in sp.scan.calibration else {}),
                        **({"head": {"file": sp.scan.head_calibration, "id": sp.head[1]}} if sp.head else {})},
        "camera": camera,
        "provenance": {"software": software_version(),
                       "firmware": f"{identity['fw_major']}.{identity['fw_minor']}.{identity['fw_patch']} "
                                   f"(build {identity['build_id']:08x})",
                       "board_id": "-".join(f"{w:08x}" for w in identity["board_uid"]),
                       "board_type": identity["board_type"],
                       "protocol": f"{identity['proto_major']}.{identity['proto_minor']}",
                       "controller": sp.scan.controller, "controller_config": config},
    }


def _prepare_folder(sp: ScanPlan, folder: Path, resume: bool) -> None:
    """A new scan needs an empty (or absent) folder; a resumed one needs this plan's data set."""
    if resume:
        m = dataset.read_manifest(folder)
        if m["plan_sha256"] != sp.sha256:
            raise InputError(f"{folder} holds another scan (its plan differs); nothing was changed")
        return
    if (folder / dataset.MANIFEST).exists():
        m = dataset.read_manifest(folder)
        same = m.get("plan_sha256") == sp.sha256
        raise InputError(f"{folder} already holds {'this' if same else 'another'} scan; "
                         + (f"continue it with `filtercam scan --resume {folder}`" if same
                            else "choose an empty output folder"))
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create the output folder {folder}: {e.strerror}") from None
    for stale in folder.glob(".*.tmp"):
        stale.unlink()  # the manifest of a run that died before writing it
    if any(folder.iterdir()):
        raise InputError(f"the output folder {folder} is not empty and holds no scan; choose an empty folder")


class Sequencer:
    """One scan run (new or resumed) of `plan` into `folder`."""

    def __init__(self, sp: ScanPlan, folder: Path, *, resume: bool = False,
                 progress: Callable[[Progress], None] | None = None,
                 change_film: Callable[[str], None] | None = None,
                 operator: Callable[[str], None] | None = None) -> None:
        """`change_film(name)` asks for a film change (pass_change = "prompt"); `operator(message)` for anything
        else the operator must do (the light source off and on again for dark frames, light_off = "prompt")."""
        self.sp, self.folder, self.resume_run = sp, folder, resume
        self.progress, self.change_film, self.operator = progress, change_film, operator
        self._abort = threading.Event()
        self._running = threading.Event()
        self._running.set()
        self.warnings: list[str] = []
        self.measured = 0
        self.elapsed_s = 0.0
        self.write_s = 0.0  # writer thread: OpenEXR files and journal records (the demo reports it)
        self.merge_s = 0.0  # the C core's worker: HDR merges
        self.camera: SimulatedCamera | None = None  # the simulated scene of the last run()
        self.calibration_id = ""
        self._dark_variance: npt.NDArray[np.float64] | None = None  # the dark map's share of a merged variance
        self.todo: list[Position] = []
        self._handle: Any = None  # the C core while it runs
        self.gantry: Gantry | None = None  # the controller session while run() runs (e.g. for fault injection)
        self.camera_device: Camera | None = None  # the camera while run() runs (e.g. for fault injection)

    @classmethod
    def resume(cls, folder: Path, **kw: Any) -> "Sequencer":
        m = dataset.read_manifest(folder)
        return cls(parse(m["plan"], f"the plan stored in {folder / dataset.MANIFEST}"), folder, resume=True, **kw)

    def abort(self) -> None:
        self._abort.set()
        self._running.set()
        if self._handle is not None:
            self._handle.abort()

    def pause(self) -> None:
        self._running.clear()
        if self._handle is not None:
            self._handle.pause()

    def unpause(self) -> None:
        self._running.set()
        if self._handle is not None:
            self._handle.resume()

    def state(self) -> str:
        """The C core's state: "idle" (not running), "running", "paused", "draining" or "done"."""
        handle = self._handle
        return "idle" if handle is None else str(handle.progress()["state"])

    def resume_command(self) -> str:
        return f"filtercam scan --resume {shlex.quote(str(self.folder))}"

    # -- the run ------------------------------------------------------------------------------------------------
    def run(self) -> None:
        _prepare_folder(self.sp, self.folder, self.resume_run)
        sc = self.sp.scan
        cam = self.camera = SimulatedCamera(self.sp) if sc.camera == "sim:" else None
        if sc.gpio_trigger is not None:  # a missing or busy line is refused before the data set is begun
            _core().check_trigger_lines(sc.gpio_trigger.spec(), sc.gpio_strobe.spec() if sc.gpio_strobe else None)
        with (Gantry.open(transport=sc.controller) as g,
              Camera.open(cam.sensor_uri if cam is not None else sc.camera) as camera):
            self.gantry, self.camera_device = g, camera
            config = self._configure(g)
            # the simulated sensor's own calibration, or the real camera's file (its content id either way)
            calibration = (camera._h.sim_calibration() if cam is not None
                           else _core().Calibration.load(sc.camera_calibration))
            self.calibration_id = str(calibration.id)
            manifest = new_manifest(self.sp, cam, g.identity(), config, self.calibration_id)
            if self.resume_run and dataset.read_manifest(self.folder) != manifest:
                raise InputError(f"{self.folder}: the manifest does not match this run's setup (another "
                                 "software version or controller); resume with the same setup")
            if not self.resume_run:
                dataset.write_manifest(self.folder, manifest)  # first: a folder with a manifest is a data set
            with Journal(self.folder / dataset.JOURNAL) as journal:
                journal.append("resume" if self.resume_run else "start", plan_sha256=self.sp.sha256,
                               software=manifest["provenance"]["software"])
                self._run_journaled(g, cam, camera, calibration, journal)

    def _run_journaled(self, g: Gantry, cam: SimulatedCamera | None, camera: Camera, calibration: Any,
                       journal: Journal) -> None:
        state = dataset.replay(journal)
        if state.complete:
            return
        self._adopt_orphans(journal, state)
        self.todo = [p for p in self.sp.positions() if p.key not in state.done]
        g.home(axes=(AXIS_X, AXIS_Y))
        if "dark" in self.sp.scan.calibration and self.todo:
            self._dark_step(g, cam, camera, calibration, journal, state)
        self._scan(g, cam, camera, calibration, journal)

    def _configure(self, g: Gantry) -> dict[str, Any]:
        gs = self.sp.plan.gantry
        cfg = {}
        for axis in (AXIS_X, AXIS_Y):
            cfg["xy"[axis]] = dict(steps_per_mm=STEPS_PER_MM, travel_mm=(1.0, self.sp.scan.travel_mm[axis]),
                                   max_velocity_mm_s=gs.speed_mm_s[axis], max_accel_mm_s2=gs.accel_mm_s2[axis],
                                   home_fast_mm_s=20.0, home_slow_mm_s=2.0, home_backoff_mm=1.0,
                                   # the one-sided approach is the controller's: one MOVE per position that
                                   # overshoots without settling (a MOVE to an approach point would settle there)
                                   backlash_mm=self.sp.scan.approach_mm,
                                   settle_us=int(round(gs.settle_ms * 1000)), flags=8)  # 8: limit switches
            g.configure_axis(axis, **cfg["xy"[axis]])  # type: ignore[arg-type]
        return {k: {n: list(v) if isinstance(v, tuple) else v for n, v in c.items()} for k, c in cfg.items()}

    def _adopt_orphans(self, journal: Journal, state: dataset.JournalState) -> None:
        """A file renamed into place but not journaled (the host died in between) is complete by construction
        (atomic rename): validate it fully and journal it instead of measuring the position again."""
        for stale in [*(self.folder / dataset.POSITIONS).glob("*/.*.tmp"),
                      *(self.folder / dataset.RAW).glob("*/.*.tmp")]:
            stale.unlink()  # an atomic write the host did not finish: never renamed, never counted
        for p in self.sp.positions():
            path = self.folder / dataset.position_file(p.key)
            if p.key in state.done or not path.is_file():
                continue
            try:
                h = exr.header(path)
                ok = (tuple(h.attr("filtercam:index", "v2i")) == (p.m, p.n)
                      and h.attr("filtercam:pass", "string") == p.pass_name)
                exr.read(path, dataset.CHANNELS)
            except exr.ExrError:
                ok = False
            if not ok:
                path.unlink()  # not one of ours: measure again
                continue
            raw_path = self.folder / dataset.raw_file(p.key)
            if self.sp.scan.raw_frames and not raw_path.is_file():
                path.unlink()  # written before its image, so not ours: measure again
                continue
            raw = ({"raw_file": dataset.raw_file(p.key), "raw_sha256": dataset.sha256_file(raw_path)}
                   if self.sp.scan.raw_frames else {})
            rec = {"key": p.key, "pass": p.pass_name, "m": p.m, "n": p.n, "file": dataset.position_file(p.key),
                   "sha256": dataset.sha256_file(path), "adopted": True, **raw}
            journal.append("position", **rec)
            state.done[p.key] = rec

    def _scan(self, g: Gantry, cam: SimulatedCamera | None, camera: Camera, calibration: Any, journal: Journal
              ) -> None:
        """Hand the visits to the C sequencer core (filtercam/sequencer.h) and run it on a thread, so that this
        thread stays responsive (Ctrl-C); its callbacks store, journal and report."""
        sp = self.sp
        ox, oy = sp.scan.origin_mm
        targets = [self._target(p) for p in self.todo]
        if cam is not None:  # the simulated camera's frames: the scene rendered for the film in the head
            camera._h.sim_set_render(cam.render_hook((ox, oy), camera._h.sim_electrons_per_wm2()))
        t0 = time.monotonic()

        def store(r: dict[str, Any]) -> None:
            self._write(journal, cam, self.todo[r["index"]], r)

        def measured(index: int, written: int) -> None:
            self.measured += 1
            self.warnings.extend(self._handle.warnings() if self._handle is not None else [])
            if self.progress is not None:
                el = time.monotonic() - t0
                rate = self.measured / el if el > 0 else 0.0
                left = len(self.todo) - self.measured
                self.progress(Progress(self.measured, len(self.todo), rate, left / rate if rate else math.inf,
                                       list(self.warnings)))

        def film(index: int) -> None:
            name = sp.passes[index]
            if cam is not None:
                cam.film = name  # the simulated scene renders this film from now on
            if sp.scan.pass_change == "prompt" and self.change_film is not None:
                self.change_film(name)  # the C core drained the writer first: the last film's files are on disk
            journal.append("pass", name=name)

        handle = self._handle_for(g, camera, calibration, targets, store, film, measured, raw=sp.scan.raw_frames,
                                  slide=True)
        if not self._run_core(handle, t0):
            journal.append("abort", measured=self.measured)
            raise ScanAborted(f"scan stopped after {self.measured} position(s) of this run; the data set is "
                              f"consistent. Resume with: {self.resume_command()}")
        journal.append("complete")

    def _target(self, p: Position) -> tuple[int, int, int, float, float]:
        """The core's visit of p: (m, n, pass index, gantry x, y in mm), corrected by the head calibration."""
        sp, head = self.sp, self.sp.head
        dx, dy = head[0].commanded(p.x_mm, p.y_mm) if head else (p.x_mm, p.y_mm)  # calibration.md §5.5
        return p.m, p.n, sp.passes.index(p.pass_name), sp.scan.origin_mm[0] + dx, sp.scan.origin_mm[1] + dy

    def _light(self, g: Gantry, on: bool) -> None:
        """The light source on or off: the relay on aux output light_output (1 = on), or the operator."""
        sc = self.sp.scan
        if sc.light_off == "aux":
            g.set_aux(1 << sc.light_output, (1 << sc.light_output) if on else 0)
        elif self.operator is not None:
            self.operator("switch the light source on again, then continue" if on else
                          "switch the light source off (dark frames follow), then continue")

    def _dark_step(self, g: Gantry, cam: SimulatedCamera | None, camera: Camera, calibration: Any,
                   journal: Journal, state: dataset.JournalState) -> None:
        """calibration = ["dark"] (docs/scans.md, "Dark frames"): dark_frames brackets with the light source off, at
        the first visit, through the C core (trigger, matching) with raw frames; their per-pixel mean D̂ and sample
        variance s² form the dark map, written atomically and journaled (a resume reads it back instead of taking
        it again). The camera calibration keeps its black level b and takes the dark current measured now at the
        bracket's one exposure t, d := (D̂ − b)/t, so that the merge subtracts b + d·t = D̂ and its noise model holds
        the dark current's shot noise; `_write` adds the error of D̂ itself, s²/N in DN²."""
        sc, e = self.sp.scan, self.sp.plan.exposure
        path = self.folder / dataset.DARK_MAP
        if state.dark is None:
            n = sc.dark_frames
            total = np.zeros((calibration.height, calibration.width))
            squares = np.zeros_like(total)

            def store(r: dict[str, Any]) -> None:
                frame = np.asarray(r["raw"][0], dtype=np.float64)
                total[...] += frame
                squares[...] += frame * frame

            self._light(g, on=False)
            if cam is not None:  # the simulated source is off: no light reaches the sensor
                camera._h.sim_set_render(cam.dark_hook())
            handle = self._handle_for(g, camera, calibration, [self._target(self.todo[0])] * n, store, None, None,
                                      raw=True, slide=False)
            if not self._run_core(handle, time.monotonic()):
                journal.append("abort", measured=0)
                raise ScanAborted(f"scan stopped during the dark frames; nothing was measured yet. Resume with: "
                                  f"{self.resume_command()}")
            mean = total / n
            frame_var = np.maximum(squares - total * mean, 0.0) / (n - 1)
            path.parent.mkdir(parents=True, exist_ok=True)
            exr.write(path, [("mean", "float", mean.astype(np.float32)),
                             ("var", "float", frame_var.astype(np.float32))],
                      [("filtercam:exposures_s", "doublevector", [t * 1e-6 for t in e.times_us]),
                       ("filtercam:frames", "int", n), ("filtercam:light_off", "string", sc.light_off),
                       ("filtercam:units", "string", "mean: raw DN of a dark frame; var: a dark frame's variance, "
                                                     "DN^2")])
            journal.append("dark", file=dataset.DARK_MAP, sha256=dataset.sha256_file(path), frames=n)
        elif not path.is_file() or dataset.sha256_file(path) != state.dark["sha256"]:
            raise InputError(f"{path}: the dark map differs from the one journaled; the data set was changed")
        if state.dark is None or sc.light_off == "aux":  # a relay may have been reset with the controller
            self._light(g, on=True)
        mean, frame_var = (np.asarray(a, dtype=np.float64) for a in exr.read(path, [("mean", "float"),
                                                                                   ("var", "float")]))
        frames = int(state.dark["frames"]) if state.dark is not None else sc.dark_frames
        t_s = round(e.times_us[0]) * 1e-6  # as the core fires it
        calibration.dark_rate[...] = (mean - np.asarray(calibration.black, dtype=np.float64)) / t_s
        calibration.set_id()  # the content id of the calibration the positions are merged with
        self.calibration_id = str(calibration.id)
        unit = (calibration.gain * np.asarray(calibration.flat, dtype=np.float64) * t_s) ** 2  # DN² per (e⁻/s)²
        self._dark_variance = frame_var / frames / unit

    def _handle_for(self, g: Gantry, camera: Camera, calibration: Any,
                    targets: list[tuple[int, int, int, float, float]], store: Callable[[dict[str, Any]], None],
                    film: Callable[[int], None] | None, measured: Callable[[int, int], None] | None, *, raw: bool,
                    slide: bool) -> Any:
        """The C core over these visits with the plan's bracket and trigger; `slide`: the film change on the filter
        slide's aux output (False: none)."""
        sp = self.sp
        return _core().SequencerHandle(
            g._h.address, camera._h.address, calibration, targets,
            [float(round(t)) for t in sp.plan.exposure.times_us], store, film, measured, raw=raw,
            gpio_trigger=sp.scan.gpio_trigger.spec() if sp.scan.gpio_trigger else None,
            gpio_strobe=sp.scan.gpio_strobe.spec() if sp.scan.gpio_strobe else None,
            slide_output=sp.scan.slide_output if slide and sp.scan.pass_change == "slide" else -1,
            trigger="external" if self.camera is not None else sp.scan.camera_trigger,
            readout_us=int(round(sp.plan.exposure.readout_us)), retries=TRIGGER_RETRIES)

    def _run_core(self, handle: Any, t0: float) -> bool:
        """Run the C core on a thread of its own, so that this thread stays responsive (Ctrl-C aborts after the
        current position). True when every visit was measured, False when aborted; its error is raised with the
        command that resumes."""
        self._handle = handle
        if self._abort.is_set():
            handle.abort()
        if not self._running.is_set():
            handle.pause()
        outcome: dict[str, Any] = {}

        finished = threading.Event()

        def work() -> None:
            try:
                outcome["complete"] = handle.run()
            except BaseException as e:  # noqa: BLE001 - raised on this thread below
                outcome["error"] = e
            finally:
                finished.set()

        def wait_for_core() -> None:
            """Until the core's run has returned, whatever Ctrl-C comes meanwhile: the gantry and the camera must not
            be closed under it. An Event, not Thread.join: a join interrupted by KeyboardInterrupt can return early
            on a later call while the thread still runs (CPython 3.11), which freed the gantry under the core."""
            while True:
                try:
                    if finished.wait(0.1):  # short slices: a signal handler (Ctrl-C) runs between them
                        return
                except KeyboardInterrupt:
                    handle.abort()  # stop after the current position (its write included)

        threading.Thread(target=work, name="filtercam-sequencer", daemon=True).start()
        interrupted: BaseException | None = None
        try:
            try:
                while not finished.wait(0.1):
                    pass
            except BaseException as e:  # Ctrl-C (or another exception here): stop after the current position
                interrupted = e
                handle.abort()
                wait_for_core()
        finally:
            progress = handle.progress()
            self.write_s = float(progress["write_s"])
            self.merge_s = float(progress["merge_s"])
            self.elapsed_s = time.monotonic() - t0
            self.warnings.extend(handle.warnings())
            self._handle = None
        if interrupted is not None:
            raise interrupted
        if "error" in outcome:
            error = outcome["error"]
            if isinstance(error, FiltercamError):  # a device gone, a disk full: the run stopped, the data set did not
                error.args = (f"{error}. The scan stopped; the data set is consistent (every journaled position "
                              f"is complete). Resume with: {self.resume_command()}",)
            raise error
        return bool(outcome["complete"])

    def _write(self, journal: Journal, cam: SimulatedCamera | None, pos: Position, r: dict[str, Any]) -> None:
        """Store one merged position (on the C core's worker thread, with the GIL): irradiance behind the film (W/m²
        for the simulated camera; a real camera's merged e⁻/s of a unit-response pixel) and its variance,
        atomically, then its journal record (fsynced)."""
        scale = cam.merged_to_wm2 if cam is not None else 1.0
        image = (np.asarray(r["irradiance"], dtype=np.float64) * scale).astype(np.float32)
        variance = np.asarray(r["variance"], dtype=np.float64)
        if self._dark_variance is not None:
            variance = variance + self._dark_variance
        variance = (variance * scale**2).astype(np.float32)
        x = float(r["head_mm"][0]) - self.sp.scan.origin_mm[0]
        y = float(r["head_mm"][1]) - self.sp.scan.origin_mm[1]
        stamps = [int(s) for s in r["trigger_device_us"]]
        host_stamps = [int(s) for s in r["trigger_host_ns"]] if self.sp.scan.trigger == "gpio" else []
        offsets = ([(s - host_stamps[0]) // 1000 for s in host_stamps] if host_stamps
                   else [s - stamps[0] for s in stamps])
        rel = dataset.position_file(pos.key)
        path = self.folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        attrs: list[tuple[str, exr.AttrType, Any]] = [
            ("filtercam:index", "v2i", (pos.m, pos.n)),
            ("filtercam:pass", "string", pos.pass_name),
            ("filtercam:exposures_s", "doublevector", [t * 1e-6 for t in r["exposures_us"]]),
            ("filtercam:camera", "string", self.sp.scan.camera)]
        raw: dict[str, Any] = {}
        if r["raw"] is not None:  # before the image: an image on disk implies its raw frames are
            raw_rel = dataset.raw_file(pos.key)
            raw_path = self.folder / raw_rel
            raw_path.parent.mkdir(parents=True, exist_ok=True)
            exr.write(raw_path, [(f"raw{k}", "uint", np.asarray(f, dtype=np.uint32))
                                 for k, f in enumerate(r["raw"])],
                      [*attrs, ("filtercam:units", "string", "rawK: raw DN of frame K of the bracket")])
            raw = {"raw_file": raw_rel, "raw_sha256": dataset.sha256_file(raw_path)}
        exr.write(path, [("E", "float", image), ("var", "float", variance)], [
            *attrs,
            ("filtercam:pass_index", "int", self.sp.passes.index(pos.pass_name)),
            ("filtercam:head_mm", "doublevector", [x, y]),
            ("filtercam:trigger_offsets_us", "int64vector", offsets),
            ("filtercam:calibration", "string", self.calibration_id),
            ("filtercam:units", "string", "E: W/m^2 behind this film; var: (W/m^2)^2" if cam is not None
             else "E: e-/s of a unit-response pixel behind this film (the camera calibration's unit); var: its square"),
        ])
        journal.append("position", key=pos.key, **{"pass": pos.pass_name}, m=pos.m, n=pos.n, file=rel,
                       sha256=dataset.sha256_file(path), move_id=int(r["move_id"]), trigger_device_us=stamps,
                       **({"trigger_host_ns": host_stamps} if host_stamps else {}), attempts=int(r["attempts"]), **raw)
