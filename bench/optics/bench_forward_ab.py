#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A/B of bench_forward's interpolated images: another build of filtercam (e.g. main's, installed with
`pip install --no-deps --target DIR .` from a checkout of it) against the installed one, in one run.

Run:  .venv/bin/python bench/optics/bench_forward_ab.py --before DIR [--only TEXT] [--repeat 9] [--threads N]

One Python process cannot import two builds of the extension, so each build runs in a worker process (DIR first on
its sys.path, or nothing for the installed build). This script asks the workers for one image at a time,
alternating which goes first in each round, so both builds see the same background load. Printed per case: best
and median time of each build and the speed-ups. The ratios to the numpy disk are bench_forward's: timed here, the
numpy disk ran 4× slower than there, beside the workers' idle BLAS threads (OpenBLAS's threads spin after a call).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time


def worker(path: str, threads: int) -> None:
    """Renders the case named on each stdin line once and prints its wall time."""
    if path != "-":
        sys.path.insert(0, path)
    from bench_forward import cases, render  # after the path: bench_forward imports filtercam

    from filtercam.optics import forward
    sensor = forward.Sensor(640, 480, 0.01)
    by_name = {c[0]: c for c in cases()}
    for line in sys.stdin:
        t0 = time.perf_counter()
        render(by_name[line.strip()], sensor, forward.IMAGE_TOL, threads)
        print(time.perf_counter() - t0, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="a directory holding the other build's filtercam package")
    ap.add_argument("--only", default="", help="run only the cases whose name contains this text")
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.threads)
        return
    if not args.before or not os.path.isdir(os.path.join(args.before, "filtercam")):
        ap.error("--before must name a directory that holds a filtercam package (pip install --target DIR)")
    from bench_forward import cases
    chosen = [c[0] for c in cases() if args.only in c[0]]
    if not chosen:
        ap.error(f"--only {args.only!r} matches no case; the cases: " + "; ".join(c[0] for c in cases()))
    workers = {side: subprocess.Popen([sys.executable, __file__, "--worker", path, "--threads", str(args.threads)],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
               for side, path in (("before", args.before), ("after", "-"))}

    def image(side: str, name: str) -> float:
        proc = workers[side]
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write(name + "\n")
        proc.stdin.flush()
        return float(proc.stdout.readline())

    print(f"640×480 pixels of 10 µm, threads = {args.threads}; best / median of {args.repeat}, ms; "
          f"load {os.getloadavg()[0]:.2f}")
    for name in chosen:
        times: dict[str, list[float]] = {"before": [], "after": []}
        image("before", name), image("after", name)  # warm-up: caches, the expansion's lru_cache
        for i in range(args.repeat):
            for side in ("before", "after") if i % 2 == 0 else ("after", "before"):
                times[side].append(image(side, name))
        (b, mb), (a, ma) = ((min(times[k]), statistics.median(times[k])) for k in ("before", "after"))
        print(f"{name:26s} before {1e3 * b:6.1f} / {1e3 * mb:6.1f}  after {1e3 * a:6.1f} / {1e3 * ma:6.1f}  "
              f"speed-up {b / a:4.2f} / {mb / ma:4.2f}")
    for proc in workers.values():
        assert proc.stdin is not None
        proc.stdin.close()
        proc.wait()
    print(f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
