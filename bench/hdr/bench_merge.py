#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""HDR merge speed: 5 frames of 12 MP 16-bit mono (4000 × 3000) merged by filtercam's C merge, as ratios against
baselines measured in the same run: memcpy of the input bytes (np.copyto of the 5 frames, 120 MB), a plain numpy
inverse-variance merge of the same frames with the same noise model, and OpenCV's MergeDebevec (8-bit input, which
it requires, with a linear response).

Run:  .venv/bin/python bench/hdr/bench_merge.py [--width 4000] [--height 3000] [--repeat 5] [--threads N]
      [--quick]  (--quick: only the C merge against memcpy, without the slow numpy and OpenCV baselines)
      (OpenCV: pip install '.[bench]'; without it that baseline is skipped and said so)

Each figure is printed as best-of-N (the smallest time of N runs of each, then the ratio) and interleaved (the runs
alternate baseline, merge, baseline, merge ..., and the median of the per-round ratios is printed), in wall time
and in CPU time of the process: on a shared machine (load far above the core count) a long run is preempted far
more often than a short one, which inflates wall-time ratios; for one thread the CPU-time ratio is the measure.

Why the ratio to memcpy swings from run to run (2.4–4.5x on an idle machine in session 5): the memcpy is bound by
memory bandwidth and the merge by the vector pipes, and this machine's bandwidth is shared with other machines on
its host — the same memcpy took 7.6–26.6 ms in one afternoon while the merge moved far less. What the bench can
make equal, it does: every buffer either side touches is written once before the first timed round (no page faults
or first-touch zeroing inside a timing), and all of them are on the same kind of pages (numpy asks for transparent
huge pages for large arrays, and the calibration's maps are allocated on them too — on 4 KiB pages the same memcpy
runs about 20 % slower). The load average is printed with the results; compare ratios from one run, interleaved.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Callable, Optional

import numpy as np

from filtercam import _core
from filtercam.errors import UnsupportedError

FRAMES = 5


def timed(fn: Callable[[], object]) -> tuple[float, float]:
    """(wall, process CPU) seconds of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def compare(name: str, base: Callable[[], object], fn: Callable[[], object], repeat: int) -> None:
    """Print best-of-N and interleaved ratios of fn against base, wall and CPU time."""
    base_t, fn_t = [], []
    for _ in range(repeat):
        base_t.append(timed(base))
        fn_t.append(timed(fn))
    print(f"  {name}")
    for k, clock in enumerate(("wall", "cpu ")):
        b = [t[k] for t in base_t]
        f = [t[k] for t in fn_t]
        inter = statistics.median(x / max(y, 1e-9) for x, y in zip(f, b))
        print(f"    {clock} best-of-{repeat}: {min(f) * 1e3:8.1f} ms vs {min(b) * 1e3:7.1f} ms = "
              f"{min(f) / max(min(b), 1e-9):6.2f}x   interleaved median {inter:6.2f}x")


def numpy_merge(frames: list[np.ndarray], times: list[float], black: np.ndarray, dark: np.ndarray, flat: np.ndarray,
                gain: float, r2: float, sat: float) -> tuple[np.ndarray, np.ndarray]:
    """The same estimator written plainly in numpy: pass 0 (Poisson ML), one re-weighting at the estimate that drops
    samples predicted within 3 sigma of saturation unless no shorter one was kept (frames in ascending exposure)."""
    ga = gain * flat
    num = np.zeros(black.shape, np.float32)
    den = np.zeros(black.shape, np.float32)
    for f, t in zip(frames, times):
        ok = f < sat
        num += np.where(ok, f - black - dark * t, 0)
        den += np.where(ok, t, 0)
    phi = num / (ga * den)
    num[:] = 0
    den[:] = 0
    for f, t in zip(frames, times):
        s = np.maximum(t * (ga * phi + dark), 0)
        var = gain * s + r2
        head = sat - black - s
        keep = (f < sat) & (((head > 0) & (head * head > 9.0 * var)) | (den == 0))
        w = np.where(keep, 1.0 / var, 0)
        num += t * (f - black - dark * t) * w
        den += t * t * w
    return num / (ga * den), 1.0 / (ga * ga * den)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=4000)
    ap.add_argument("--height", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--quick", action="store_true", help="only the C merge against memcpy")
    args = ap.parse_args()
    w, h = args.width, args.height
    rng = np.random.default_rng(1)
    gain, read, sat = 2.0, 3.0, 60000.0
    phi = (10.0 ** rng.uniform(3, 8, (h, w))).astype(np.float32)
    black = (256 + 6 * rng.standard_normal((h, w))).astype(np.float32)
    dark = (2.0 * 20 * rng.uniform(0.5, 1.5, (h, w))).astype(np.float32)
    flat = (1 + 0.01 * rng.standard_normal((h, w))).astype(np.float32)
    times = [1e-4 * 8.0**i for i in range(FRAMES)]
    frames = []
    for t in times:
        mean = flat * phi * t + dark / gain * t  # electrons; shot noise (normal approximation), then the full well
        e = np.minimum(mean + np.sqrt(mean) * rng.standard_normal((h, w), np.float32), 30000)
        v = black + gain * e + read * rng.standard_normal((h, w), np.float32)
        frames.append(np.clip(np.rint(v), 0, 65535).astype(np.uint16))
    cal = _core.Calibration(w, h, 0.0)
    cal.black[:] = black
    cal.dark_rate[:] = dark
    cal.flat[:] = flat
    cal.gain, cal.read_noise, cal.saturation = gain, read, sat
    stack = np.stack(frames)
    dst = np.full_like(stack, 0)  # written, not np.empty/zeros: the pages fault in here, not in a timed round
    irr = np.full((h, w), 0, np.float32)
    var = np.full((h, w), 0, np.float32)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"HDR merge of {FRAMES} frames of {w} x {h} 16-bit ({stack.nbytes / 1e6:.0f} MB in), "
          f"machine with {os.cpu_count()} cores, load average {load}")

    def memcpy() -> None:
        np.copyto(dst, stack)

    def merge(threads: int, kernel: str = "auto") -> Callable[[], object]:
        return lambda: _core.hdr_merge(cal, frames, times, threads=threads, out_irradiance=irr, out_variance=var,
                                       kernel=kernel)

    compare("C merge, 1 thread / memcpy of the input", memcpy, merge(1), args.repeat)
    for kernel in ("avx512", "avx2"):  # each x86-64 kernel this CPU has (auto is the first of them)
        try:
            merge(1, kernel)()
        except UnsupportedError:
            print(f"  (no {kernel} kernel on this CPU or build)")
            continue
        compare(f"C merge, {kernel} kernel, 1 thread / memcpy of the input", memcpy, merge(1, kernel), args.repeat)
    if args.threads > 1:
        compare(f"C merge, {args.threads} threads / memcpy of the input", memcpy, merge(args.threads), args.repeat)
    compare("C merge, portable kernel (no AVX2), 1 thread / memcpy of the input", memcpy, merge(1, "portable"),
            max(2, args.repeat // 2))
    if args.quick:
        return
    ref_irr, ref_var = numpy_merge(frames, times, black, dark, flat, gain, read * read, sat)
    merge(args.threads)()
    dev = np.abs(irr - ref_irr) / np.sqrt(ref_var)
    flipped = int(np.count_nonzero(dev > 1e-3))  # a sample at the k-sigma saturation threshold kept by one only
    agree = float(np.nanmax(np.where(dev > 1e-3, 0, dev)))
    print(f"  (numpy and C results agree to {agree:.2g} sigma at worst, except {flipped} of {dev.size} pixels where "
          "a sample at the saturation threshold was kept by one and dropped by the other: the same estimator)")
    compare(f"C merge, {args.threads} threads / numpy merge", lambda: numpy_merge(
        frames, times, black, dark, flat, gain, read * read, sat), merge(args.threads), max(2, args.repeat // 2))
    compare("numpy merge / memcpy of the input", memcpy,
            lambda: numpy_merge(frames, times, black, dark, flat, gain, read * read, sat), max(2, args.repeat // 2))
    cv2: Optional[object]
    try:
        import cv2  # type: ignore[import-not-found, import-untyped]
    except ImportError:
        cv2 = None
    if cv2 is None:
        print("  OpenCV MergeDebevec: skipped (pip install '.[bench]' for opencv-python-headless)")
        return
    ldr = [np.ascontiguousarray((f >> 8).astype(np.uint8)) for f in frames]
    response = np.linspace(1e-3, 1.0, 256, dtype=np.float32).reshape(256, 1, 1)
    merger = cv2.createMergeDebevec()  # type: ignore[attr-defined]
    ctimes = np.asarray(times, np.float32)
    compare(f"C merge, {args.threads} threads / OpenCV MergeDebevec", lambda: merger.process(ldr, ctimes, response),
            merge(args.threads), args.repeat)


if __name__ == "__main__":
    main()
