#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Streaming reconstruction at scale: peak memory for two scan sizes, and a big data set end to end on disk.

Run:  .venv/bin/python bench/optics/bench_stream.py rss [--nx 8] [--ny 8] [--width 320] [--height 240] [--tile 8]
      .venv/bin/python bench/optics/bench_stream.py big --dir DIR [--nx 64] [--ny 64] [--width 1456] [--height 1088]

rss: store-to-store reconstructions (raw float32 files) of nx × ny, 4nx × ny, nx × 4ny and 4nx × 4ny positions, each
in a fresh process, by rows (filtercam.optics.distributed.reconstruct_rows: whole head rows, memory grows with ny)
and by tiles of --tile × --tile output positions (reconstruct_tiled: memory independent of both); prints each
process's peak RSS (the child's own VmHWM) against its data-set size, and the peak RSS of the whole-array call on
the smallest scan (images loaded, output allocated) for comparison. The data sets are written to --dir (default: a
temporary folder) and deleted.

big: writes a synthetic data set of nx·ny images to DIR (timed: the disk's sequential write bandwidth), reads a
1 GiB stretch of it back uncached (posix_fadvise DONTNEED first; the disk's sequential read bandwidth), then
reconstructs it store to store with the time split into reading head rows, computing (push + pop) and writing
output rows, each against those bandwidths; deletes everything afterwards. Needs 2 × the data-set size free.
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from filtercam.optics.distributed import Job
from filtercam.optics.reconstruct import ScanGeometry
from filtercam.optics.store import RawHeadRows, RawLightFieldRows

GEOM = ScanGeometry(h=5.0, d=30.0, pitch_x=0.00345, pitch_y=0.00345)  # IMX296-like 3.45 µm pixels, h = 5 mm


def write_dataset(path: str, nx: int, ny: int, h: int, w: int) -> float:
    """Write a synthetic (nx, ny, h, w) float32 data set (each head row a fresh draw); seconds, fsync included."""
    rng = np.random.default_rng(1)
    block = rng.uniform(0.5, 1.5, size=(ny, h, w)).astype(np.float32)
    t0 = time.perf_counter()
    with open(path, "wb") as f:
        for m in range(nx):
            (block + np.float32(m * 1e-3)).tofile(f)
        f.flush()
        os.fsync(f.fileno())
    return time.perf_counter() - t0


CHILD = """
import resource, sys, numpy as np
sys.path.insert(0, {bench!r})
from bench_stream import GEOM, Job, RawHeadRows, RawLightFieldRows
from filtercam.optics.distributed import reconstruct_rows, reconstruct_tiled
from filtercam.optics.reconstruct import reconstruct
path, nx, ny, h, w, tile = sys.argv[1], *map(int, sys.argv[2:7])
how = sys.argv[7]
src = RawHeadRows(path, nx, ny, h, w)
job = Job.of(src, GEOM, basis="bspline3")
if how == "whole":
    e = np.fromfile(path, np.float32).reshape(nx, ny, h, w)
    reconstruct(e, GEOM, basis="bspline3", output=job.output)
else:
    sink = RawLightFieldRows.create(path + ".out", job.output.nx, job.output.ny, h, w)
    if how == "rows":
        reconstruct_rows(src, sink, job, 0, job.output.nx)
    else:
        reconstruct_tiled(src, sink, job, (tile, tile))
print(next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:")))
"""


def peak_rss(path: str, nx: int, ny: int, h: int, w: int, tile: int, how: str) -> int:
    """Peak RSS (bytes) of a child process reconstructing the data set (how: rows, tiles or whole): its own VmHWM,
    which starts afresh at exec (getrusage's ru_maxrss of a child also counts the RSS of this process at the
    fork, which grows with the data sets this process writes)."""
    code = CHILD.format(bench=os.path.dirname(os.path.abspath(__file__)))
    r = subprocess.run([sys.executable, "-c", code, path, str(nx), str(ny), str(h), str(w), str(tile), how],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"child failed with status {r.returncode}: {r.stderr}")
    return int(r.stdout.split()[-1]) * 1024


def cmd_rss(args: argparse.Namespace) -> None:
    d = args.dir or tempfile.mkdtemp(prefix="fc-rss-")
    try:
        image = args.height * args.width * 4
        print(f"images {args.height}×{args.width} float32 = {image / 1e6:.2f} MB; basis bspline3; tiles of "
              f"{args.tile}×{args.tile} output positions; peak RSS of a fresh process per run")
        for nx, ny in ((args.nx, args.ny), (4 * args.nx, args.ny), (args.nx, 4 * args.ny), (4 * args.nx, 4 * args.ny)):
            path = os.path.join(d, f"e{nx}x{ny}.f32")
            write_dataset(path, nx, ny, args.height, args.width)
            size = nx * ny * image
            for how in ("rows", "tiles"):
                rss = peak_rss(path, nx, ny, args.height, args.width, args.tile, how)
                print(f"{how:5s} {nx:3d} × {ny:3d} positions: data set {size / 1e6:8.1f} MB, peak RSS "
                      f"{rss / 1e6:7.1f} MB", flush=True)
            if (nx, ny) == (args.nx, args.ny):
                rss_w = peak_rss(path, nx, ny, args.height, args.width, args.tile, "whole")
                print(f"whole-array call, {nx} × {ny}: peak RSS {rss_w / 1e6:7.1f} MB", flush=True)
            os.remove(path)
            if os.path.exists(path + ".out"):
                os.remove(path + ".out")
    finally:
        if not args.dir:
            shutil.rmtree(d, ignore_errors=True)


def drop_cache(path: str) -> None:
    """Evict path's (clean) pages from the page cache, so that the next read comes from the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
    finally:
        os.close(fd)


def read_bandwidth(path: str, nbytes: int) -> float:
    """Sequential uncached read of the first nbytes of path, bytes/s."""
    drop_cache(path)
    fd = os.open(path, os.O_RDONLY)
    try:
        buf = bytearray(64 << 20)
        t0, done = time.perf_counter(), 0
        while done < nbytes:
            n = os.readv(fd, [buf])
            if n == 0:
                break
            done += n
        return done / (time.perf_counter() - t0)
    finally:
        os.close(fd)


def cmd_big(args: argparse.Namespace) -> None:
    from filtercam import _core

    nx, ny, h, w = args.nx, args.ny, args.height, args.width
    size = nx * ny * h * w * 4
    free = shutil.disk_usage(args.dir).free
    if free < 2 * size + (4 << 30):
        raise SystemExit(f"{args.dir}: {free / 1e9:.0f} GB free, need {2 * size / 1e9:.0f} GB + 4 GB")
    src_path, out_path = os.path.join(args.dir, "images.f32"), os.path.join(args.dir, "lightfield.f32")
    try:
        t_gen = write_dataset(src_path, nx, ny, h, w)
        bw_w = size / t_gen
        print(f"data set {nx}×{ny}×{h}×{w} float32 = {size / 1e9:.2f} GB written in {t_gen:.1f} s "
              f"(sequential write incl. generation: {bw_w / 1e9:.2f} GB/s)", flush=True)
        bw_r = read_bandwidth(src_path, min(size, 1 << 30))
        print(f"sequential uncached read: {bw_r / 1e9:.2f} GB/s", flush=True)
        drop_cache(src_path)
        src = RawHeadRows(src_path, nx, ny, h, w)
        job = Job.of(src, GEOM, basis=args.basis, threads=args.threads)
        sink = RawLightFieldRows.create(out_path, job.output.nx, job.output.ny, h, w)
        g, o = job.geometry, job.output
        core = _core.ReconStream(nx, ny, h, w, g.h, g.d, g.x0, g.y0, g.pitch_x, g.pitch_y, job.mode, job.basis,
                                 job.sensor_basis, job.threads, job.edge, o.x0, o.y0, o.step_x, o.step_y, o.nx, o.ny,
                                 False)
        values = np.empty((o.ny, h, w), np.float32)
        t_read = t_comp = t_write = 0.0
        t_all = time.perf_counter()
        for m in range(nx):
            t0 = time.perf_counter()
            e, _ = src.read(m)
            t1 = time.perf_counter()
            core.push_borrowed(e, None)
            t_read += t1 - t0
            t_comp += time.perf_counter() - t1
            while True:
                t0 = time.perf_counter()
                index = core.pop(values, None)
                t1 = time.perf_counter()
                t_comp += t1 - t0
                if index < 0:
                    break
                sink.write(index, values, None)
                t_write += time.perf_counter() - t1
            if (m + 1) % 8 == 0:  # what a run stopped under load reached
                print(f"  head rows {m + 1}/{nx}: read {t_read:.1f} s, compute {t_comp:.1f} s, write {t_write:.1f} s",
                      flush=True)
        t0 = time.perf_counter()
        sink.sync()
        t_write += time.perf_counter() - t0
        total = time.perf_counter() - t_all
        print(f"end to end ({args.basis}, {job.threads} threads, ring {core.ring} head rows of "
              f"{ny * h * w * 4 / 1e6:.0f} MB): {total:.1f} s = read {t_read:.1f} s + compute {t_comp:.1f} s + "
              f"write {t_write:.1f} s (incl. fsync)")
        print(f"  read  {size / t_read / 1e9:.2f} GB/s = {size / t_read / bw_r:.2f} × the sequential read")
        print(f"  write {size / t_write / 1e9:.2f} GB/s = {size / t_write / bw_w:.2f} × the sequential write")
        print(f"  compute {size / t_comp / 1e9:.2f} GB/s of input; whole run {size / total / 1e9:.2f} GB/s "
              f"= {size / total / min(bw_r, bw_w):.2f} × the slower of read and write")
        print(f"peak RSS of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB")
    finally:
        for p in (src_path, out_path):
            if os.path.exists(p):
                os.remove(p)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("rss")
    r.add_argument("--nx", type=int, default=8)
    r.add_argument("--ny", type=int, default=8)
    r.add_argument("--width", type=int, default=320)
    r.add_argument("--height", type=int, default=240)
    r.add_argument("--tile", type=int, default=8)
    r.add_argument("--dir", default=None)
    b = sub.add_parser("big")
    b.add_argument("--dir", required=True)
    b.add_argument("--nx", type=int, default=64)
    b.add_argument("--ny", type=int, default=64)
    b.add_argument("--width", type=int, default=1456)
    b.add_argument("--height", type=int, default=1088)
    b.add_argument("--basis", default="hat")
    b.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    cmd_rss(args) if args.cmd == "rss" else cmd_big(args)


if __name__ == "__main__":
    main()
