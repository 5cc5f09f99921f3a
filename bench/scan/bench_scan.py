#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Scan overhead and memory.

1. Overhead: a scan on the simulator in real-time mode (controller "sim:realtime": the firmware core's moves,
   settle and trigger pulses take their physical time) against (a) the physical minimum (moves incl. the same-side
   approach moves, settle, exposures and readout, from the plan: filtercam.scan.plan.physical_minimum_s) and
   (b) a baseline run in the same process: the same moves and trigger bursts on the same simulated gantry with no
   capture, matching, writing or journaling. Best of N and interleaved (scan, baseline, scan, baseline, ...).
2. Memory: peak RSS (the VmHWM of a child process) of a scan and of the reconstruction of its data set
   for four grids: base x base, then 4x the positions as 2base x 2base, as base x 4base and as 4base x base (the
   light field is written tile by tile from sweeps of tiles, so its memory follows neither nx nor ny). The
   simulated scene is replaced by a
   uniform one, so that the camera chain and the data path (sequencer, OpenEXR files, journal, reconstruction),
   not the forward model, is what runs and what is measured.

Run:  .venv/bin/python bench/scan/bench_scan.py [--repeat 3] [--grid 4] [--sensor 320x240] [--part overhead|memory]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from filtercam.gantry import Gantry
from filtercam.scan.plan import parse, physical_minimum_s
from filtercam.scan.sequencer import AXIS_X, AXIS_Y, Sequencer

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "python"))
from scan_support import plan_text  # noqa: E402  (the tests' plan template)


def bare_gantry_s(text: str) -> float:
    """The baseline: the scan's moves (one MOVE per position; the axes configured as the scan configures them, so
    the controller makes the same one-sided approach) and trigger bursts, each burst's TRIGGER_FIRED events awaited,
    nothing else (timed like Sequencer.elapsed_s)."""
    sp = parse(text)
    seq = Sequencer(sp, Path("/nonexistent"))
    ox, oy = sp.scan.origin_mm
    exposures = [int(round(t)) for t in sp.plan.exposure.times_us]
    with Gantry.open(transport=sp.scan.controller) as g:
        seq._configure(g)
        g.home(axes=(AXIS_X, AXIS_Y))
        t0 = time.monotonic()
        for pos in sp.positions():
            target = {AXIS_X: ox + pos.x_mm, AXIS_Y: oy + pos.y_mm}
            interval = exposures[0] + int(sp.plan.exposure.readout_us) if len(exposures) > 1 else 0
            done = g.move(target, trigger=True, trigger_width_us=exposures[0], trigger_count=len(exposures),
                          trigger_interval_us=interval)
            fired = 0
            while fired < len(exposures):
                ev = g.next_event(timeout=5.0)
                if ev is None:
                    raise SystemExit("the baseline's trigger events did not arrive")
                fired += ev.name == "TRIGGER_FIRED" and int(ev.fields.get("move_id", -1)) == int(done["move_id"])
        return time.monotonic() - t0


def scan_s(text: str) -> float:
    with tempfile.TemporaryDirectory() as d:
        seq = Sequencer(parse(text), Path(d) / "scan")
        seq.run()
        for w in seq.warnings:  # a retried bracket costs its frame timeout: say so beside the figure
            print(f"  scan warning: {w}")
        return seq.elapsed_s


def child(what: str, folder: Path, plan: str | None) -> None:
    """In the measured child: scan with a uniform scene, or reconstruct and write the light field."""
    import numpy as np

    from filtercam.scan import dataset, lightfield
    from filtercam.scan.simulated import SimulatedCamera

    if what == "scan":
        assert plan is not None

        # a uniform scene: the C camera chain (sensor noise, matching, merge) and the data path run, not the
        # forward model
        SimulatedCamera.clean = lambda self, p, x, y: np.ones(  # type: ignore[method-assign]
            (self.sensor.height, self.sensor.width))
        Sequencer(parse(Path(plan).read_text()), folder).run()
    else:
        lightfield.write_lightfield(folder / "lightfield_exact.exr", folder, dataset.read_manifest(folder))


def child_rss_mb(args: list[str]) -> float:
    """The child's peak RSS: its own VmHWM, printed last (getrusage's ru_maxrss of a child also counts this
    process's RSS at the fork)."""
    p = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{args} failed: {p.stderr}")
    return int(p.stdout.split()[-1]) / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--grid", type=int, default=4)
    ap.add_argument("--sensor", default="320x240")
    ap.add_argument("--part", choices=("all", "overhead", "memory"), default="all")
    ap.add_argument("--child", nargs=2, metavar=("WHAT", "DIR"), help=argparse.SUPPRESS)
    ap.add_argument("--plan", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], Path(args.child[1]), args.plan)
        print(next(int(ln.split()[1]) for ln in open("/proc/self/status") if ln.startswith("VmHWM:")))  # kB
        return
    w, h = (int(v) for v in args.sensor.split("x"))

    if args.part != "memory":
        overhead(args.grid, args.repeat)
    if args.part != "overhead":
        memory(args.grid, w, h)


def overhead(grid: int, repeat: int) -> None:
    rt = plan_text(width=8, height=6, grid=grid, extra='controller = "sim:realtime"')
    sp = parse(rt)
    visits = list(sp.positions())
    home = (1.0 - sp.scan.origin_mm[0], 1.0 - sp.scan.origin_mm[1])  # the head after homing (gantry 1 mm, 1 mm)
    minimum = physical_minimum_s(sp, visits, start=home)
    scans, bares = [], []
    for _ in range(repeat):  # interleaved
        scans.append(scan_s(rt))
        bares.append(bare_gantry_s(rt))
    print(f"real-time scan, {len(visits)} visits ({grid} x {grid} x {len(sp.passes)} passes), 8 x 6 px")
    print(f"  physical minimum            {minimum:8.3f} s")
    print(f"  bare gantry (baseline)      best {min(bares):8.3f} s   all {', '.join(f'{t:.3f}' for t in bares)}")
    print(f"  scan                        best {min(scans):8.3f} s   all {', '.join(f'{t:.3f}' for t in scans)}")
    print(f"  scan / physical minimum     best {min(scans) / minimum:8.4f}")
    print(f"  scan / bare gantry          best {min(scans) / min(bares):8.4f}   interleaved pairs "
          f"{', '.join(f'{s / b:.4f}' for s, b in zip(scans, bares))}")


def memory(base: int, w: int, h: int) -> None:
    with tempfile.TemporaryDirectory() as d:
        # 4x the positions in each direction and in both: the reconstruction sweeps tiles of positions, so its
        # memory follows neither nx nor ny
        for nx, ny in ((base, base), (2 * base, 2 * base), (base, 4 * base), (4 * base, base)):
            plan = Path(d) / f"plan{nx}x{ny}.toml"
            plan.write_text(plan_text(width=w, height=h, pitch=150 * 8 / w, extra=f"grid = [{nx}, {ny}]"))
            out = Path(d) / f"scan{nx}x{ny}"
            scan_mb = child_rss_mb(["--child", "scan", str(out), "--plan", str(plan)])
            rec_mb = child_rss_mb(["--child", "reconstruct", str(out)])
            print(f"peak RSS, {nx} x {ny} positions x 2 passes, {w} x {h} px (uniform scene): scan "
                  f"{scan_mb:7.1f} MB, reconstruct {rec_mb:7.1f} MB")


if __name__ == "__main__":
    main()
