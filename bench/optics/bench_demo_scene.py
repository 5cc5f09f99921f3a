#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""One head position of `filtercam demo`'s scene at a real sensor size: the forward-model work a simulated scan does
per position (dual-filter image, open aperture, pinhole, exact-mode ground truth), each as pixels/s and as a ratio to
the numpy closed form of a disk over the same number of pixels, interleaved best-of-N in the same run.

Run:  .venv/bin/python bench/optics/bench_demo_scene.py [--width 640] [--height 480] [--pitch 0.0075] [--repeat 2]
"""
from __future__ import annotations

import argparse

import numpy as np
from timing import interleaved  # the same folder (sys.path[0] when run as a script)

from filtercam.optics import forward
from filtercam.scan.simulated import RENDER, demo_filter, demo_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--pitch", type=float, default=0.0075, help="pixel pitch, mm")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    w, h, thr = args.width, args.height, args.threads
    scene, dual = demo_scene(60.0), demo_filter("hat")  # the demo's source height and basis
    sensor, head = forward.Sensor(w, h, args.pitch), forward.Head(h=2.0, d=20.0, x=0.3, y=0.1)
    assert dual.profile is not None
    knots = np.asarray(dual.profile.breakpoints())
    open_ap = forward.Filter.open(float(knots[-1] - knots[0]) * head.h, head.h)
    s = (np.arange(w) + 0.5 - 0.5 * w) * args.pitch
    t = (np.arange(h) + 0.5 - 0.5 * h) * args.pitch
    rho = np.hypot(s[None, :] - 1.0, t[:, None] + 2.0)

    def numpy_disk() -> np.ndarray:  # M·F of a disk r = 8 at 100 mm (bench_forward.py's baseline)
        a = 1e4 + rho * rho + 64.0
        return np.asarray(500.0 * (1.0 - (1e4 + rho * rho - 64.0) / np.sqrt(a * a - 256.0 * rho * rho)))

    cases = {"numpy": numpy_disk,
             "dual": lambda: forward.irradiance(scene, head, dual, sensor, threads=thr, **RENDER),
             "open": lambda: forward.irradiance(scene, head, open_ap, sensor, threads=thr, **RENDER),
             "pinhole": lambda: forward.irradiance(scene, head, forward.Filter.pinhole(), sensor, threads=thr,
                                                   **RENDER),
             "ground truth": lambda: forward.ground_truth(scene, head, dual, sensor, order=RENDER["order"],
                                                          threads=thr)}
    best = interleaved(cases, args.repeat)
    print(f"demo scene, {w}×{h} pixels of {args.pitch} mm, h = 2 mm, d = 20 mm; best of {args.repeat}, interleaved")
    for name, sec in best.items():
        print(f"{name:13s} {sec:7.3f} s {w * h / sec:10.3g} px/s {best['numpy'] / sec:8.3f} × numpy")
    per = 2 * best["dual"] + best["open"] + best["pinhole"] + best["ground truth"]
    print(f"per position (2 × dual, open, pinhole, ground truth): {per:.2f} s")


if __name__ == "__main__":
    main()
