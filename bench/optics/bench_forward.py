#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Forward-model throughput: irradiance evaluations (pixels) per second and radiance lookups (rays) per second,
each as a ratio against a numpy vectorised evaluation of the same quantity measured in the same run.

Run:  .venv/bin/python bench/optics/bench_forward.py [--width 160] [--height 120] [--rays 1000000] [--threads N]

Baselines: for irradiance, the closed-form configuration factor of a Lambertian disk to a parallel element,
E = M·F(r, z, ρ), vectorised over the same pixel centres (what the open-aperture case computes by integration);
for radiance, a vectorised ray–disk intersection of the same rays. The forward model's cases: the disk through an
open aperture (closed form available: the ratio is the price of generality), through the exact dual of the hat
(48 pieces), a compact bell dual, a box film with pixel averages, a tilted rectangle, a textured panel and an LED.
"""
from __future__ import annotations

import argparse
import math
import os

import numpy as np
from bench_reconstruct import best_of  # the same folder (sys.path[0] when run as a script)

from filtercam.optics import bases, forward


def disk_closed_form(m: float, r: float, z: float, rho: np.ndarray) -> np.ndarray:
    """M·F for an element at lateral offset rho below a parallel disk."""
    a = z * z + rho * rho + r * r
    return 0.5 * m * (1.0 - (z * z + rho * rho - r * r) / np.sqrt(a * a - 4.0 * r * r * rho * rho))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--rays", type=int, default=1_000_000)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    w, h, thr = args.width, args.height, args.threads
    head = forward.Head(h=4.0, d=30.0)
    sensor = forward.Sensor(w, h, 0.1)
    m, r, cz = 1000.0, 8.0, 70.0
    disk = forward.LambertianDisk(forward.Pose((1.0, -2.0, cz)), r, m)
    npx = w * h
    print(f"sensor {w}×{h} = {npx} pixels, pitch 0.1 mm, h = 4 mm, d = 30 mm; threads = {thr} of {os.cpu_count()} CPUs")

    # baseline: numpy closed form over the same pixel centres
    s = (np.arange(w) + 0.5 - 0.5 * w) * 0.1
    t = (np.arange(h) + 0.5 - 0.5 * h) * 0.1
    rho = np.hypot(s[None, :] - 1.0, t[:, None] + 2.0)
    t_np = best_of(lambda: disk_closed_form(m, r, cz + head.d, rho), args.repeat)
    rate_np = npx / t_np
    print(f"baseline numpy closed form (disk, per pixel): {rate_np / 1e6:.2f} M evaluations/s")

    open_ap = forward.Filter.open(4000.0, head.h)
    check = forward.irradiance(disk, head, open_ap, sensor, threads=thr)
    err = float(np.abs(check / disk_closed_form(m, r, cz + head.d, rho) - 1.0).max())
    print(f"(open aperture vs closed form: max relative difference {err:.1e} at order 6)")

    hat_exact, _ = bases.dual("hat")
    bell_compact, _ = bases.dual("bell", kind="compact", half_width=1.0, degree=1, refine=2)
    box = bases.basis("box")
    rect = forward.LambertianRect(forward.Pose((0.0, 0.0, 50.0), (0.2, 0.1, -1.0), 0.3), 12.0, 8.0, 500.0)
    panel = forward.TexturedPanel(forward.Pose((0.0, 0.0, 40.0)), 16.0, 12.0,
                                  np.tile([[1.0, 0.2]], (12, 16)), scale=100.0)
    led = forward.LED(forward.Pose((0.0, 0.0, 30.0), (0.1, 0.0, -1.0)), 2.0, 5.0, 0.5)
    cases: list[tuple[str, forward.Source, forward.Filter, str, int]] = [
        ("disk, open aperture", disk, open_ap, "centre", 6),
        ("disk, hat exact dual", disk, forward.Filter.dual(hat_exact), "centre", 6),
        ("disk, bell compact dual", disk, forward.Filter.dual(bell_compact), "centre", 6),
        ("disk, bell compact, avg", disk, forward.Filter.dual(bell_compact), "average", 6),
        ("disk, box film, average", disk, forward.Filter.transmission(box), "average", 6),
        ("tilted rect, bell", rect, forward.Filter.dual(bell_compact), "centre", 6),
        ("panel 32×12, bell", panel, forward.Filter.dual(bell_compact), "centre", 6),
        ("LED n=5, bell, order 4", led, forward.Filter.dual(bell_compact), "centre", 4),
    ]
    print(f"{'case':26s} {'ms':>9s} {'pixels/s':>11s} {'/numpy':>8s} {'1 thread':>11s}")
    for name, src, flt, pixel, order in cases:
        t_c = best_of(lambda: forward.irradiance(src, head, flt, sensor, pixel=pixel, order=order, threads=thr),
                      args.repeat)
        t_1 = best_of(lambda: forward.irradiance(src, head, flt, sensor, pixel=pixel, order=order, threads=1), 1)
        print(f"{name:26s} {t_c * 1e3:9.1f} {npx / t_c:11.3g} {npx / t_c / rate_np:8.2g} {npx / t_1:11.3g}")

    # radiance lookups: C per ray against numpy's vectorised ray–disk intersection on the same rays
    rng = np.random.default_rng(0)
    n = args.rays
    x, y = rng.uniform(-10, 10, n), rng.uniform(-10, 10, n)
    a, b = rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n)

    def numpy_disk() -> np.ndarray:
        px, py = x - a * cz - 1.0, y - b * cz + 2.0
        return np.where(px * px + py * py <= r * r, m / math.pi, 0.0)

    t_rn = best_of(numpy_disk, args.repeat)
    t_rc = best_of(lambda: disk.radiance(x, y, a, b), args.repeat)
    same = np.array_equal(disk.radiance(x, y, a, b), numpy_disk())
    print(f"radiance lookups ({n} rays, disk): C {n / t_rc / 1e6:.1f} M rays/s, numpy {n / t_rn / 1e6:.1f} M rays/s, "
          f"C/numpy {t_rn / t_rc:.2f} (identical results: {same})")
    t_rp = best_of(lambda: panel.radiance(x, y, a, b), args.repeat)
    print(f"radiance lookups ({n} rays, textured panel): C {n / t_rp / 1e6:.1f} M rays/s, "
          f"{t_rn / t_rp:.2f} × the numpy disk baseline")


if __name__ == "__main__":
    main()
