#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Photometry throughput, each figure a ratio against a baseline timed in the same process, best-of-N with the two
runs interleaved (the machine is shared and noisy):

* rays: TM-25 rays sampled from a light field and written (filtercam.photometry.tm25.export: C sampling + the
  atomic write) against writing the same number of bytes through the same atomic write (temporary file, fsync,
  rename) — how close ray export comes to the write bandwidth;
* illuminance: a megapixel illuminance map from a light field of 64 × 64 positions (libfiltercam, all threads),
  and the same sum (oversample 1: one term per position, bilinear in direction) on a `--numpy-pixels`² map in C
  and in numpy — the numpy baseline at a megapixel takes tens of minutes on a shared machine; the ratio is per term.

Run:  .venv/bin/python bench/photometry/bench_photometry.py [--rays 2000000] [--pixels 1024] [--numpy-pixels 256]
      [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt

from filtercam.atomic import atomic_write_bytes
from filtercam.photometry import _core, tm25
from filtercam.photometry.lightfield import SampledLightField


def interleaved_best(fns: list[Callable[[], object]], repeat: int) -> list[float]:
    """Best wall time (s) of each function over `repeat` rounds, the functions alternating within a round."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def smooth_lightfield(n_pos: int, n_dir: int, rng: np.random.Generator) -> SampledLightField:
    """A positive light field with structure on every axis: n_pos² positions 0.5 mm apart, n_dir² slopes."""
    x = (np.arange(n_pos) - 0.5 * (n_pos - 1)) * 0.5
    a = (np.arange(n_dir) - 0.5 * (n_dir - 1)) * 0.02
    X, Y, B, A = np.meshgrid(x, x, a, a, indexing="ij")
    values = (1.0 + 0.5 * np.cos(X) * np.cos(1.3 * Y)) * np.exp(-(A**2 + B**2) / 0.05) * 100.0
    values = values * (1.0 + 0.01 * rng.standard_normal(values.shape))
    return SampledLightField(np.ascontiguousarray(values, np.float32), None, float(x[0]), float(x[0]), 0.5, 0.5,
                             float(a[0]), float(a[0]), 0.02, 0.02)


def illuminance_numpy(lf: SampledLightField, points: npt.NDArray[np.float64], chunk: int = 512
                      ) -> npt.NDArray[np.float64]:
    """The sum of fc_lf_illuminance with oversample 1 and normal +z, in numpy: Σ_PQ dx·dy·cosθ_r·cosθ_S/R²·L(P, Q,
    a(P), b(Q)), L bilinear in (a, b), zero outside the measured slopes."""
    nx, ny, nb, na = lf.shape
    x, y = lf.axis("x"), lf.axis("y")
    flat = lf.values.reshape(nx * ny, nb * na)
    node = (np.arange(nx)[:, None] * ny + np.arange(ny)[None, :])[None]  # (1, nx, ny)
    out = np.empty(len(points))

    def locate(c: npt.NDArray[np.float64], o: float, s: float, n: int
               ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        f = (c - o) / s
        inside = (f >= -0.5) & (f <= n - 0.5)
        f = np.clip(f, 0.0, n - 1.0)
        i0 = np.minimum(np.floor(f).astype(np.int64), n - 2)
        return i0, f - i0, inside

    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        h = -p[:, 2:3]
        ux, uy = x[None, :] - p[:, 0:1], y[None, :] - p[:, 1:2]  # (k, nx), (k, ny)
        i0, ta, ia = locate(-ux / h, lf.a0, lf.da, na)
        j0, tb, ib = locate(-uy / h, lf.b0, lf.db, nb)
        r2 = ux[:, :, None] ** 2 + uy[:, None, :] ** 2 + (h**2)[:, :, None]
        k = lf.dx * lf.dy * h[:, :, None] ** 2 / r2**2  # cosθ_r·cosθ_S/R² with both cosines H/R
        k = k * (ia[:, :, None] & ib[:, None, :])
        acc = np.zeros(r2.shape)
        for di, wa in ((0, 1 - ta), (1, ta)):
            for dj, wb in ((0, 1 - tb), (1, tb)):
                col = (j0[:, None, :] + dj) * na + (i0[:, :, None] + di)
                acc += wa[:, :, None] * wb[:, None, :] * flat[node, col]
        out[s:s + chunk] = np.sum(k * acc, axis=(1, 2))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, default=2_000_000)
    ap.add_argument("--pixels", type=int, default=1024, help="illuminance map side (1024: one megapixel)")
    ap.add_argument("--numpy-pixels", type=int, default=256, help="map side of the C vs numpy comparison")
    ap.add_argument("--directions", type=int, default=32, help="slopes per axis of the light field")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    lf = smooth_lightfield(64, args.directions, rng)
    print(f"light field: {lf.shape} samples (64 x 64 positions, {args.directions}^2 directions); "
          f"threads = {args.threads} of {os.cpu_count()} CPUs; best of {args.repeat}, interleaved")

    with tempfile.TemporaryDirectory(dir=os.environ.get("BENCH_DIR", ".")) as tmp:
        target = Path(tmp) / "bench.TM25RAY"
        size = tm25.RAYS_OFFSET + 28 * args.rays
        blob = np.random.default_rng(1).integers(0, 255, size, dtype=np.uint8).tobytes()
        t_export, t_write, t_sample = interleaved_best([
            lambda: tm25.export(target, lf, args.rays, seed=1, threads=args.threads),
            lambda: atomic_write_bytes(target, blob),
            lambda: _core.sample_rays(lf, args.rays, 1, 0.0, args.threads),
        ], args.repeat)
    print(f"rays: {args.rays} rays = {size / 1e6:.1f} MB; sampled {args.rays / t_sample / 1e6:.2f} M rays/s; "
          f"sampled + written {args.rays / t_export / 1e6:.2f} M rays/s = {size / t_export / 1e6:.0f} MB/s; "
          f"the same bytes written alone {size / t_write / 1e6:.0f} MB/s; export / write time = "
          f"{t_export / t_write:.2f}")

    def plane(n: int) -> npt.NDArray[np.float64]:
        s = (np.arange(n) + 0.5 - 0.5 * n) * 40.0 / n
        return np.stack(np.broadcast_arrays(s[None, :], s[:, None], np.full((n, n), -60.0)), axis=-1).reshape(-1, 3)

    def c_map(pts: npt.NDArray[np.float64]) -> object:
        return _core.illuminance(lf, pts, (0, 0, 1), 1, args.threads, with_variance=False)

    small = plane(args.numpy_pixels)
    e_c, _ = _core.illuminance(lf, small, (0, 0, 1), 1, args.threads, with_variance=False)
    e_np = illuminance_numpy(lf, small)
    err = float(np.max(np.abs(e_c - e_np)) / np.max(np.abs(e_np)))
    t_c, t_np = interleaved_best([lambda: c_map(small), lambda: illuminance_numpy(lf, small)], args.repeat)
    terms = len(small) * 64 * 64
    print(f"illuminance, same sum in C and numpy: {args.numpy_pixels}^2 points x 4096 positions = "
          f"{terms / 1e9:.3f} G terms; C {t_c:.2f} s ({terms / t_c / 1e6:.0f} M terms/s), numpy {t_np:.2f} s "
          f"({terms / t_np / 1e6:.0f} M terms/s); numpy / C = {t_np / t_c:.1f}; max |C - numpy| / max E = {err:.1e}")
    big = plane(args.pixels)
    (t_big,) = interleaved_best([lambda: c_map(big)], args.repeat)
    terms = len(big) * 64 * 64
    print(f"illuminance map {args.pixels} x {args.pixels} in C: {t_big:.2f} s ({terms / t_big / 1e6:.0f} M terms/s)")

if __name__ == "__main__":
    main()
