#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Reconstruction time per basis, mode and variance against the memcpy time of its input bytes and against the
plain-numpy transcription, all measured interleaved in the same run; plus the allocating and the streaming path.

Run:  .venv/bin/python bench/optics/bench_reconstruct.py [--heads 8] [--width 640] [--height 480] [--threads 1]
      [--repeat 9] [--clock cpu|wall] [--bases box,hat,...] [--no-numpy]

Every case runs once per round, in turn with memcpy ("memcpy" copies the input bytes — images, + variance — once
with numpy.copyto), for --repeat rounds. Columns: "C" writes into preallocated arrays (out=, as a pipeline would);
"/memcpy" = best C time / best memcpy time, and "median" the median over the rounds of the per-round ratio C /
memcpy (the goal: ≤ 2); "fresh" lets the call allocate its outputs (page faults of new arrays per call); "stream"
is filtercam.optics.reconstruct.stream over the same head rows (read in place, output rows written into one
reused buffer), "/C" its best time ÷ the best C time and "med" the median of the per-round ratios stream / C;
"batch" the stream computing --batch output rows per block (and "/C" likewise); "copy" the first stream with
copy=True (each head row copied into its ring). The streams write into output blocks allocated once, as "C" writes
into `out`. "numpy/C" = numpy time / C time.
Every output array and memcpy's destination is allocated as the package allocates its own outputs
(filtercam.optics.aligned.empty: data on a 64-byte cache line, so the sum streams whole output lines), so "C"
measures what a caller of the package's allocation gets and memcpy's destination is neither favoured nor handicapped.
Times are the CPU time of the process (--clock cpu, the default: on a machine shared far beyond its cores a run is
preempted often, which inflates wall times; with --threads N it is the CPU time of all threads) or wall time
(--clock wall).
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np
from timing import rounds  # the same folder (sys.path[0] when run as a script)

from filtercam.optics import aligned
from filtercam.optics.reconstruct import ScanGeometry, reconstruct, reconstruct_numpy, stream


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--heads", type=int, default=8)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu")
    ap.add_argument("--bases", default="box,hat,bell,bspline2,bspline3")
    ap.add_argument("--no-numpy", action="store_true", help="skip the (slow) numpy baseline")
    ap.add_argument("--batch", type=int, default=4, help="output rows per block of the \"batch\" stream")
    args = ap.parse_args()
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    rng = np.random.default_rng(0)
    shape = (args.heads, args.heads, args.height, args.width)
    e = rng.uniform(0.5, 1.5, size=shape).astype(np.float32)
    var = rng.uniform(1e-4, 2e-4, size=shape).astype(np.float32)
    geom = ScanGeometry(h=0.3, d=20.0, pitch_x=0.003, pitch_y=0.003)  # h/p = 100 pixels
    def zeros(shape: tuple[int, ...]) -> np.ndarray:
        """Allocated as the package allocates its outputs (on a cache line), and faulted in."""
        a = aligned.empty(shape, np.float32)
        a.fill(0)
        return a

    dst, dst_v = zeros(shape), zeros(shape)
    out, out_v = zeros(shape), zeros(shape)
    # the streams' output blocks, allocated once like `out` (rows of `out` itself would do as well)
    blocks = {b: zeros((b, *shape[1:])) for b in (1, args.batch)}
    var_blocks = {b: zeros((b, *shape[1:])) for b in (1, args.batch)}
    print(f"data: {shape} float32 = {e.nbytes / 1e6:.1f} MB per array; threads = {args.threads} of "
          f"{os.cpu_count()} CPUs; {args.clock} time, {args.repeat} interleaved rounds; load average "
          f"{os.getloadavg()[0]:.1f}")
    print(f"{'case':20s} {'memcpy':>7s} {'C [ms]':>8s} {'/memcpy':>8s} {'median':>7s} {'fresh':>7s} {'stream':>7s}"
          f" {'/C':>6s} {'med':>6s} {'batch':>7s} {'/C':>6s} {'copy':>7s} {'numpy':>8s} {'numpy/C':>8s}")
    for basis in args.bases.split(","):
        for mode in ("exact", "approx"):
            for with_var in (False, True):
                v = var if with_var else None
                ov = out_v if with_var else None

                def memcpy() -> None:
                    np.copyto(dst, e)
                    if with_var:
                        np.copyto(dst_v, var)

                def run_stream(copy: bool = False, batch: int = 1) -> None:
                    rows = zip(e, var) if with_var else iter(e)
                    for row in stream(rows, geom, args.heads, basis=basis, mode=mode,  # type: ignore[arg-type]
                                      with_variance=with_var, threads=args.threads, copy=copy, batch=batch,
                                      out=blocks[batch], out_variance=var_blocks[batch] if with_var else None):
                        pass

                cases: dict[str, Callable[[], object]] = {
                    "memcpy": memcpy,
                    "C": lambda: reconstruct(e, geom, basis=basis, mode=mode, variance=v,  # type: ignore[arg-type]
                                             threads=args.threads, out=out, out_variance=ov),
                    "fresh": lambda: reconstruct(e, geom, basis=basis, mode=mode, variance=v,  # type: ignore[arg-type]
                                                 threads=args.threads),
                    "stream": run_stream,
                    "batch": lambda: run_stream(batch=args.batch),
                    "copy": lambda: run_stream(copy=True),
                }
                if not args.no_numpy:
                    cases["numpy"] = lambda: reconstruct_numpy(e, geom, basis=basis, mode=mode, variance=v)  # type: ignore[arg-type]
                t = rounds(cases, args.repeat, clock)
                best = {k: min(x) for k, x in t.items()}
                median = statistics.median(c / max(m, 1e-9) for c, m in zip(t["C"], t["memcpy"]))
                stream_med = statistics.median(s / max(c, 1e-9) for s, c in zip(t["stream"], t["C"]))
                t_np = best.get("numpy", float("nan"))
                label = f"{basis} {mode}{' +var' if with_var else ''}"
                print(f"{label:20s} {best['memcpy'] * 1e3:7.1f} {best['C'] * 1e3:8.1f} "
                      f"{best['C'] / best['memcpy']:7.2f}x {median:6.2f}x {best['fresh'] * 1e3:7.1f} "
                      f"{best['stream'] * 1e3:7.1f} {best['stream'] / best['C']:5.2f}x {stream_med:5.2f}x "
                      f"{best['batch'] * 1e3:7.1f} {best['batch'] / best['C']:5.2f}x "
                      f"{best['copy'] * 1e3:7.1f} {t_np * 1e3:8.1f} {t_np / best['C']:7.1f}x", flush=True)


if __name__ == "__main__":
    main()
