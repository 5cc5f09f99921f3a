# SPDX-License-Identifier: MIT
"""The sequencer: runs a scan plan into a data set (docs/scans.md).

Per position: move (every axis approaching from below over scan.approach_mm), settle (the controller's settle
time), fire the exposure bracket through the controller's trigger, capture, match every frame to its trigger event
(move id and pulse index; a missing or repeated pulse is retried, never accepted), write the OpenEXR file
(atomically) and journal it (fsynced). Writing runs on a second thread and overlaps the next move. abort() (or
Ctrl-C in the CLI) stops after the current position with a consistent data set; pause()/resume() hold between
positions. `resume=True` continues a data set: what the journal lists is kept, a file written but not yet
journaled when the host died is validated and adopted; nothing is measured twice.
"""
from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from filtercam import exr
from filtercam.errors import FiltercamError, InputError
from filtercam.gantry import Gantry
from filtercam.scan import dataset
from filtercam.scan.journal import Journal
from filtercam.scan.plan import Position, ScanPlan, parse
from filtercam.scan.simulated import SimulatedCamera

AXIS_X, AXIS_Y = 0, 1
STEPS_PER_MM = 80  # the simulated mechanics (fcsim_config_default): 1.8° motor, 16 microsteps, GT2, 20 teeth
TRIGGER_RETRIES = 3
CALIBRATION_ID = "sim-ideal-v1"  # the simulated sensor needs no correction: black 0, gain and PRNU exact


class ScanAborted(FiltercamError):
    """The scan stopped before its end (abort, Ctrl-C); the data set is consistent and resumable."""

    exit_code = 130


class FrameMatchError(FiltercamError):
    """Frames and trigger events did not match after every retry."""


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


def new_manifest(sp: ScanPlan, cam: SimulatedCamera, identity: dict[str, Any], config: dict[str, Any]
                 ) -> dict[str, Any]:
    g = sp.geometry()
    nx, ny = sp.grid
    f = sp.plan.filter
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
        "passes": [{"name": p, "sign": cam.passes[p].sign, "weight": cam.passes[p].weight,
                    "film_scale": cam.passes[p].scale} for p in sp.passes],
        "combine": "E_mn = (1/h^2) * sum_p sign_p * weight_p * E_p;  var = (1/h^4) * sum_p weight_p^2 * var_p",
        "positions": [{"key": p.key, "pass": p.pass_name, "m": p.m, "n": p.n, "x_mm": p.x_mm, "y_mm": p.y_mm,
                       "file": dataset.position_file(p.key)} for p in sp.positions()],
        "calibration": {"id": CALIBRATION_ID, "steps": list(sp.scan.calibration),
                        **({"head": {"file": sp.scan.head_calibration, "id": sp.head[1]}} if sp.head else {})},
        "camera": {"uri": sp.scan.camera, "gain_e_per_unit": cam.gain, "exposures_us": list(sp.plan.exposure.times_us),
                   "full_well_e": cam.noise.full_well_e, "read_noise_e": cam.noise.read_noise_e},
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
                 change_film: Callable[[str], None] | None = None) -> None:
        self.sp, self.folder, self.resume_run = sp, folder, resume
        self.progress, self.change_film = progress, change_film
        self._abort = threading.Event()
        self._running = threading.Event()
        self._running.set()
        self.warnings: list[str] = []
        self.measured = 0
        self.elapsed_s = 0.0
        self.write_s = 0.0  # writer thread: OpenEXR files and journal records (the demo reports it)
        self.camera: SimulatedCamera | None = None  # the camera of the last run()
        self.todo: list[Position] = []
        self._here: list[float] | None = None  # head position (gantry mm) after the last move
        self._link: dict[str, int] = {}  # the controller link's counters at the last visit

    @classmethod
    def resume(cls, folder: Path, **kw: Any) -> "Sequencer":
        m = dataset.read_manifest(folder)
        return cls(parse(m["plan"], f"the plan stored in {folder / dataset.MANIFEST}"), folder, resume=True, **kw)

    def abort(self) -> None:
        self._abort.set()
        self._running.set()

    def pause(self) -> None:
        self._running.clear()

    def unpause(self) -> None:
        self._running.set()

    def resume_command(self) -> str:
        return f"filtercam scan --resume {self.folder}"

    # -- the run ------------------------------------------------------------------------------------------------
    def run(self) -> None:
        _prepare_folder(self.sp, self.folder, self.resume_run)
        cam = self.camera = SimulatedCamera(self.sp)
        with Gantry.open(transport=self.sp.scan.controller) as g:
            config = self._configure(g)
            manifest = new_manifest(self.sp, cam, g.identity(), config)
            if self.resume_run and dataset.read_manifest(self.folder) != manifest:
                raise InputError(f"{self.folder}: the manifest does not match this run's setup (another "
                                 "software version or controller); resume with the same setup")
            if not self.resume_run:
                dataset.write_manifest(self.folder, manifest)  # first: a folder with a manifest is a data set
            with Journal(self.folder / dataset.JOURNAL) as journal:
                journal.append("resume" if self.resume_run else "start", plan_sha256=self.sp.sha256,
                               software=manifest["provenance"]["software"])
                self._run_journaled(g, cam, journal)

    def _run_journaled(self, g: Gantry, cam: SimulatedCamera, journal: Journal) -> None:
        state = dataset.replay(journal)
        if state.complete:
            return
        self._adopt_orphans(journal, state)
        self.todo = [p for p in self.sp.positions() if p.key not in state.done]
        g.home(axes=(AXIS_X, AXIS_Y))
        self._scan(g, cam, journal)

    def _configure(self, g: Gantry) -> dict[str, Any]:
        gs = self.sp.plan.gantry
        cfg = {}
        for axis in (AXIS_X, AXIS_Y):
            cfg["xy"[axis]] = dict(steps_per_mm=STEPS_PER_MM, travel_mm=(1.0, self.sp.scan.travel_mm[axis]),
                                   max_velocity_mm_s=gs.speed_mm_s[axis], max_accel_mm_s2=gs.accel_mm_s2[axis],
                                   home_fast_mm_s=20.0, home_slow_mm_s=2.0, home_backoff_mm=1.0,
                                   settle_us=int(round(gs.settle_ms * 1000)), flags=8)  # 8: limit switches
            g.configure_axis(axis, **cfg["xy"[axis]])  # type: ignore[arg-type]
        return {k: {n: list(v) if isinstance(v, tuple) else v for n, v in c.items()} for k, c in cfg.items()}

    def _adopt_orphans(self, journal: Journal, state: dataset.JournalState) -> None:
        """A file renamed into place but not journaled (the host died in between) is complete by construction
        (atomic rename): validate it fully and journal it instead of measuring the position again."""
        for stale in (self.folder / dataset.POSITIONS).glob("*/.*.tmp"):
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
            rec = {"key": p.key, "pass": p.pass_name, "m": p.m, "n": p.n, "file": dataset.position_file(p.key),
                   "sha256": dataset.sha256_file(path), "adopted": True}
            journal.append("position", **rec)
            state.done[p.key] = rec

    def _move(self, g: Gantry, pos: Position, width_us: list[int]) -> tuple[dict[str, Any], int]:
        """Move to `pos` approaching from below, fire the bracket; returns MOVE_DONE and the move id."""
        ox, oy = self.sp.scan.origin_mm
        head = self.sp.head
        dx, dy = head[0].commanded(pos.x_mm, pos.y_mm) if head else (pos.x_mm, pos.y_mm)
        target = {AXIS_X: ox + dx, AXIS_Y: oy + dy}  # the measured gantry's error corrected (calibration.md §5.5)
        if self._here is None:
            self._here = [float(v) for v in g.status().position_mm]
        here = self._here
        a = self.sp.scan.approach_mm
        if a > 0 and any(target[ax] < here[ax] for ax in target):
            g.move({ax: t - a if t < here[ax] else t for ax, t in target.items()})
        count = len(width_us)
        interval = max(width_us) + int(self.sp.plan.exposure.readout_us) if count > 1 else 0
        done = g.move(target, trigger=True, trigger_width_us=width_us[0], trigger_count=count,
                      trigger_interval_us=interval)
        self._here = [um / 1000.0 for um in done["position_um"]]
        return done, int(done["move_id"])

    def _triggers(self, g: Gantry, mid: int, count: int) -> list[int] | None:
        """The controller timestamps (µs) of pulses 0..count-1 of move `mid`; None if one is missing or repeated."""
        seen: dict[int, int] = {}
        deadline = time.monotonic() + 5.0
        while len(seen) < count and time.monotonic() < deadline:
            for ev in g.events(timeout=max(0.01, deadline - time.monotonic())):
                if ev.name == "FAULT":
                    raise FiltercamError(f"the controller faulted during the scan: {ev.fields}")
                if ev.name != "TRIGGER_FIRED" or int(ev.fields.get("move_id", -1)) != mid:
                    continue
                index = int(ev.fields["index"])
                if index in seen:
                    return None
                seen[index] = int(ev.device_us or 0)
                break
        return [seen[i] for i in range(count)] if sorted(seen) == list(range(count)) else None

    def _scan(self, g: Gantry, cam: SimulatedCamera, journal: Journal) -> None:
        exposures_us = [int(round(t)) for t in self.sp.plan.exposure.times_us]
        writes: queue.Queue[tuple[Position, Any] | None] = queue.Queue(maxsize=2)
        failure: list[BaseException] = []
        writer = threading.Thread(target=self._writer, args=(writes, journal, failure), daemon=True)
        writer.start()
        t0 = time.monotonic()
        current_pass = None
        try:
            for i, pos in enumerate(self.todo):
                self._running.wait()
                if self._abort.is_set() or failure:
                    break
                if pos.pass_name != current_pass:
                    self._change_film(g, pos.pass_name, journal, writes)
                    current_pass = pos.pass_name
                for attempt in range(TRIGGER_RETRIES + 1):
                    done, mid = self._move(g, pos, exposures_us)
                    stamps = self._triggers(g, mid, len(exposures_us))
                    if stamps is not None:
                        break
                    self._warn(f"{pos.key}: trigger events did not match the frames (attempt {attempt + 1}); "
                               "measuring the position again")
                else:
                    raise FrameMatchError(f"{pos.key}: no complete set of trigger events after "
                                          f"{TRIGGER_RETRIES + 1} attempts")
                link = g.stats()
                for counter in ("retransmissions", "events_lost"):
                    grown = link[counter] - self._link.get(counter, link[counter])
                    if grown > 0:
                        self._warn(f"{pos.key}: link {counter.replace('_', ' ')} +{grown}")
                self._link = link
                um = done["position_um"]
                x = um[AXIS_X] / 1000.0 - self.sp.scan.origin_mm[0]
                y = um[AXIS_Y] / 1000.0 - self.sp.scan.origin_mm[1]
                # the simulated camera's frame is rendered on the pipeline thread, like a camera delivering it
                # while the gantry already moves on
                writes.put((pos, (cam, (x, y), exposures_us, stamps, mid)))
                self.measured += 1
                if self.progress is not None:
                    el = time.monotonic() - t0
                    rate = (i + 1) / el if el > 0 else 0.0
                    left = len(self.todo) - i - 1
                    self.progress(Progress(i + 1, len(self.todo), rate, left / rate if rate else math.inf,
                                           list(self.warnings)))
        finally:
            writes.put(None)
            writer.join()
            self.elapsed_s = time.monotonic() - t0
        if failure:
            raise failure[0]
        if self._abort.is_set():
            journal.append("abort", measured=self.measured)
            raise ScanAborted(f"scan stopped after {self.measured} position(s) of this run; the data set is "
                              f"consistent. Resume with: {self.resume_command()}")
        journal.append("complete")

    def _change_film(self, g: Gantry, name: str, journal: Journal, writes: queue.Queue[Any]) -> None:
        index = self.sp.passes.index(name)
        if self.sp.scan.pass_change == "slide":
            bit = 1 << self.sp.scan.slide_output
            g.set_aux(bit, bit if index % 2 else 0)
        elif self.change_film is not None:
            writes.join()  # everything of the last film is on disk before the operator touches the head
            self.change_film(name)
        journal.append("pass", name=name)

    def _warn(self, text: str) -> None:
        self.warnings.append(text)

    def _writer(self, writes: queue.Queue[tuple[Position, Any] | None], journal: Journal,
                failure: list[BaseException]) -> None:
        while True:
            item = writes.get()
            try:
                if item is None:
                    return
                if not failure:
                    self._write(journal, *item)
            except BaseException as e:  # reported by the scanning thread, which stops
                failure.append(e)
                self._abort.set()
            finally:
                writes.task_done()

    def _write(self, journal: Journal, pos: Position, data: Any) -> None:
        cam, (x, y), exposures_us, stamps, mid = data
        image, variance = cam.read(pos, x, y)
        t0 = time.perf_counter()
        full = int(np.count_nonzero(image * cam.gain > cam.noise.full_well_e))
        if full:
            self._warn(f"{pos.key}: {full} pixel(s) beyond the full well (a real sensor saturates there)")
        rel = dataset.position_file(pos.key)
        path = self.folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        first = stamps[0]
        exr.write(path, [("E", "float", image), ("var", "float", variance)], [
            ("filtercam:index", "v2i", (pos.m, pos.n)),
            ("filtercam:pass", "string", pos.pass_name),
            ("filtercam:pass_index", "int", self.sp.passes.index(pos.pass_name)),
            ("filtercam:head_mm", "doublevector", [x, y]),
            ("filtercam:exposures_s", "doublevector", [t * 1e-6 for t in exposures_us]),
            ("filtercam:trigger_offsets_us", "int64vector", [s - first for s in stamps]),
            ("filtercam:camera", "string", self.sp.scan.camera),
            ("filtercam:calibration", "string", CALIBRATION_ID),
            ("filtercam:units", "string", "E: W/m^2 behind this film; var: (W/m^2)^2"),
        ])
        journal.append("position", key=pos.key, **{"pass": pos.pass_name}, m=pos.m, n=pos.n, file=rel,
                       sha256=dataset.sha256_file(path), move_id=mid, trigger_device_us=stamps)
        self.write_s += time.perf_counter() - t0

