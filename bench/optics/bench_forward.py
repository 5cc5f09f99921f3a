#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Forward-model and ground-truth throughput: pixels per second of the interpolated images (the default,
image_tol 1e-5) and of every pixel computed exactly (image_tol 0), each as a ratio against a numpy vectorised
closed form of a disk measured interleaved with it in the same run; and radiance lookups (rays) per second.

Run:  .venv/bin/python bench/optics/bench_forward.py [--width 640] [--height 480] [--pitch 0.01] [--threads N]
      [--only TEXT]

Planar emitters parallel to S (the untilted disk, the panel, the parallel LED) take the separable route
(filtercam.optics.separable); the tilted rectangle and LED the interpolated C route (docs/forward-model.md §8).

Baselines: for irradiance, the closed-form configuration factor of a Lambertian disk to a parallel element,
E = M·F(r, z, ρ), vectorised over the same pixel centres (what the open-aperture case computes by integration);
for radiance, a vectorised ray–disk intersection of the same rays. Every time is best-of-N with the cases of one
row interleaved (bench/optics/timing.py). The exact per-pixel model is timed on a crop of --crop pixels per axis
(its cost per pixel does not depend on the image size); the interpolated one on the whole sensor. "max diff" is
the largest difference between the two over the crop (same pitch, same pixels), relative to the image maximum.
"""
from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable

import numpy as np
from timing import interleaved  # the same folder (sys.path[0] when run as a script)

from filtercam.optics import bases, forward


def disk_closed_form(m: float, r: float, z: float, rho: np.ndarray) -> np.ndarray:
    """M·F for an element at lateral offset rho below a parallel disk."""
    a = z * z + rho * rho + r * r
    return 0.5 * m * (1.0 - (z * z + rho * rho - r * r) / np.sqrt(a * a - 4.0 * r * r * rho * rho))


HEAD = forward.Head(h=4.0, d=30.0)
M, R, CZ = 1000.0, 8.0, 70.0  # the disk's exitance, radius and height of every disk case and of the baseline
DISK = forward.LambertianDisk(forward.Pose((1.0, -2.0, CZ)), R, M)
Case = tuple[str, forward.Source, forward.Filter, str, int]  # name, source, filter, pixel mode or gt_*, order


def cases() -> list[Case]:
    hat_exact, _ = bases.dual("hat")
    bell_compact, _ = bases.dual("bell", kind="compact", half_width=1.0, degree=1, refine=2)
    box = bases.basis("box")
    rect = forward.LambertianRect(forward.Pose((0.0, 0.0, 50.0), (0.2, 0.1, -1.0), 0.3), 12.0, 8.0, 500.0)
    stripes = np.tile([[1.0, 0.2]], (12, 16))
    panel = forward.TexturedPanel(forward.Pose((0.0, 0.0, 40.0)), 16.0, 12.0, stripes, scale=100.0)
    led = forward.LED(forward.Pose((0.0, 0.0, 30.0), (0.1, 0.0, -1.0)), 2.0, 5.0, 0.5)
    demo = panel + 40.0 * led
    bell = forward.Filter.dual(bell_compact)
    led_parallel = forward.LED(forward.Pose((2.0, -1.0, 35.0)), 0.5, 3.0, 0.02)
    box_film = forward.Filter.transmission(box)
    demo_scene = panel + led_parallel  # the demo's kind of scene: both leaves parallel to S (the separable route)
    disk, open_ap = DISK, forward.Filter.open(4000.0, HEAD.h)
    return [
        ("disk, open aperture", disk, open_ap, "centre", 6),
        ("disk, hat exact dual", disk, forward.Filter.dual(hat_exact), "centre", 6),
        ("disk, bell compact dual", disk, bell, "centre", 6),
        ("disk, bell compact, avg", disk, bell, "average", 6),
        ("disk, box film, average", disk, box_film, "average", 6),
        ("disk, box film, centre", disk, box_film, "centre", 6),
        ("par. LED, box film, avg", led_parallel, box_film, "average", 4),
        ("GT exact: disk, box film", disk, box_film, "gt_exact", 6),
        ("GT approx: par. LED, box", led_parallel, box_film, "gt_approx", 4),
        ("tilted rect, bell", rect, bell, "centre", 6),
        ("panel 32×12, bell", panel, bell, "centre", 6),
        ("LED n=5, bell, order 4", led, bell, "centre", 4),
        ("panel + LED, bell, avg", demo, bell, "average", 4),
        ("GT exact: disk, bell", disk, bell, "gt_exact", 6),
        ("GT exact: panel+LED, bell", demo, bell, "gt_exact", 4),
        ("GT approx: LED, bell", led, bell, "gt_approx", 4),
        ("panel + par. LED, avg", demo_scene, bell, "average", 4),
        ("GT exact: panel+par. LED", demo_scene, bell, "gt_exact", 4),
        ("GT approx: panel+par. LED", demo_scene, bell, "gt_approx", 4),
    ]


def render(case: Case, sensor: forward.Sensor, tol: float, threads: int) -> np.ndarray:
    """The case's image: irradiance or ground truth, interpolated to `tol` (0: every pixel exact)."""
    _, src, flt, what, order = case
    if what.startswith("gt_"):
        return forward.ground_truth(src, HEAD, flt, sensor, mode=what[3:], order=order,  # type: ignore[arg-type]
                                    threads=threads, image_tol=tol)
    return forward.irradiance(src, HEAD, flt, sensor, pixel=what, order=order, threads=threads,  # type: ignore[arg-type]
                              image_tol=tol)


def numpy_disk_of(sensor: forward.Sensor) -> Callable[[], np.ndarray]:
    """The baseline: the closed form of DISK over the sensor's pixel centres."""
    s = (np.arange(sensor.width) + 0.5 - 0.5 * sensor.width) * sensor.pitch_x
    t = (np.arange(sensor.height) + 0.5 - 0.5 * sensor.height) * sensor.pitch_t
    rho = np.hypot(s[None, :] - 1.0, t[:, None] + 2.0)
    return lambda: disk_closed_form(M, R, CZ + HEAD.d, rho)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--pitch", type=float, default=0.01, help="pixel pitch, mm")
    ap.add_argument("--crop", type=int, default=48, help="pixels per axis of the exact per-pixel timing")
    ap.add_argument("--rays", type=int, default=1_000_000)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default="", help="run only the cases whose name contains this text")
    args = ap.parse_args()
    w, h, thr, pitch = args.width, args.height, args.threads, args.pitch
    head, disk, m, r, cz = HEAD, DISK, M, R, CZ
    sensor = forward.Sensor(w, h, pitch)
    crop = forward.Sensor(min(args.crop, w), min(args.crop, h), pitch)
    npx, ncrop = w * h, crop.width * crop.height
    print(f"sensor {w}×{h} = {npx} pixels, pitch {pitch} mm, h = 4 mm, d = 30 mm; exact model on a "
          f"{crop.width}×{crop.height} crop; threads = {thr} of {os.cpu_count()} CPUs; best of {args.repeat}, "
          f"interleaved")

    numpy_disk = numpy_disk_of(sensor)
    open_ap = forward.Filter.open(4000.0, head.h)
    check = forward.irradiance(disk, head, open_ap, sensor, threads=thr)
    err = float(np.abs(check / numpy_disk() - 1.0).max())
    print(f"(open aperture, interpolated, vs closed form: max relative difference {err:.1e} at order 6)")

    chosen = [c for c in cases() if args.only in c[0]]
    if not chosen:
        ap.error(f"--only {args.only!r} matches no case; the cases: " + "; ".join(c[0] for c in cases()))
    print(f"{'case':27s} {'interp px/s':>12s} {'/numpy':>8s} {'exact px/s':>11s} {'/numpy':>8s} {'speed-up':>9s}"
          f" {'max diff':>9s}")
    for case in chosen:
        best = interleaved({"numpy": numpy_disk, "interp": lambda: render(case, sensor, forward.IMAGE_TOL, thr),
                            "exact": lambda: render(case, crop, 0.0, thr)}, args.repeat)
        rate_np = npx / best["numpy"]
        rate_i, rate_e = npx / best["interp"], ncrop / best["exact"]
        ref = render(case, crop, 0.0, thr)
        diff = float(np.abs(render(case, crop, forward.IMAGE_TOL, thr) - ref).max() / np.abs(ref).max())
        print(f"{case[0]:27s} {rate_i:12.3g} {rate_i / rate_np:8.3f} {rate_e:11.3g} {rate_e / rate_np:8.4f}"
              f" {rate_i / rate_e:8.0f}x {diff:9.1e}")
    print(f"(numpy closed form of the disk: {rate_np / 1e6:.1f} M pixels/s in the last row's run)")

    # radiance lookups: C per ray against numpy's vectorised ray–disk intersection on the same rays
    panel = next(c[1] for c in cases() if c[0] == "panel 32×12, bell")
    rng = np.random.default_rng(0)
    n = args.rays
    x, y = rng.uniform(-10, 10, n), rng.uniform(-10, 10, n)
    a, b = rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n)

    def numpy_rays() -> np.ndarray:
        px, py = x - a * cz - 1.0, y - b * cz + 2.0
        return np.where(px * px + py * py <= r * r, m / math.pi, 0.0)

    best = interleaved({"numpy": numpy_rays, "disk": lambda: disk.radiance(x, y, a, b),
                        "panel": lambda: panel.radiance(x, y, a, b)}, args.repeat)
    same = np.array_equal(disk.radiance(x, y, a, b), numpy_rays())
    print(f"radiance lookups ({n} rays, disk): C {n / best['disk'] / 1e6:.1f} M rays/s, numpy "
          f"{n / best['numpy'] / 1e6:.1f} M rays/s, C/numpy {best['numpy'] / best['disk']:.2f} (identical: {same})")
    print(f"radiance lookups ({n} rays, textured panel): C {n / best['panel'] / 1e6:.1f} M rays/s, "
          f"{best['numpy'] / best['panel']:.2f} × the numpy disk baseline")


if __name__ == "__main__":
    main()
