# SPDX-License-Identifier: MIT
"""How robust is the "within 2x of the ideal head" result in d? An accuracy study (not a test, not a timing; it takes
a few minutes): the restore scene's light-field error against the d the corrected reconstruction uses, and, per
geometry-scan design, the fitted d's σ and error and the error ratio they lead to (docs/calibration.md §8.3).

    cd tests/python && ../../.venv/bin/python study_calibration_d.py [--seeds 6]
"""
from __future__ import annotations

import argparse

import numpy as np
from test_calibration import D, H, _corrected_error, _restore_scene

from filtercam.optics.filter_scan import Placement, measure_transmission, simulate_flatbed
from filtercam.optics.geometry_fit import HeadGeometry, Pinhole, fit_geometry, simulate_pinhole_scan
from filtercam.optics.imperfect import Film, print_pass, printed_filter


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6)
    seeds = parser.parse_args().seeds
    scene = _restore_scene()
    ms = scene.ms
    true_film = printed_filter(ms, scene.defects)
    e0 = scene.e_ideal
    ratios = {d: round(_corrected_error(scene, true_film, d) / e0, 2) for d in (20.2, 20.25, 20.28, 20.3, 20.32,
                                                                               20.35, 20.4)}
    print(f"true d {scene.true_d} mm; error ratio (true film) against the d used: {ratios}", flush=True)
    printed = {p.name: print_pass(p.transmission, ms.pixel_mm, dfx) for p, dfx in zip(ms.passes, scene.defects)}
    truth = HeadGeometry(scene.true_d, scene.pitch)
    two_pass_noise = float(np.sqrt(sum(p.weight**2 for p in ms.passes)))  # a combined image's noise (h = 1)
    for label in ("positive pass", "combined film"):
        for dz in (60.0, 120.0):
            for grid in (5, 9):
                fitted, got = [], []
                for seed in range(seeds):
                    rng = np.random.default_rng(100 + seed)
                    if label == "positive pass":  # the film of the fit from the flatbed, its scale from the dpi
                        page = simulate_flatbed(printed["positive"], ms.pixel_mm, 1200.0, Placement((13.7, 13.7), 0.01),
                                                (1300, 1300), 0.01, rng)
                        fit_film = Film(measure_transmission(page, 1200.0, ms.pixels, ms.pixel_mm).transmission,
                                        ms.pixel_mm, H)
                        seen, noise = Film(printed["positive"], ms.pixel_mm, H), 1.0
                    else:  # every pass scanned and combined, as a data set is: the fit takes the combined film
                        fit_film = seen = true_film
                        noise = two_pass_noise
                    scan = simulate_pinhole_scan(seen, truth, Pinhole(0.05, 0.05, 40.0), [1.0, 0.6], H, (0.0, dz),
                                                 (grid, grid, 12, 12), read_noise=1e-3 * noise, gain=1e-5 * noise,
                                                 rng=rng)
                    fit = fit_geometry(scan, fit_film, HeadGeometry(D, scene.pitch), Pinhole(0.0, 0.0, 40.0))
                    fitted.append((fit.geometry.d, fit.sigma["d"]))
                    got.append(_corrected_error(scene, true_film, fit.geometry.d) / e0)
                d = np.array(fitted)
                print(f"{label}, heights 0/{dz:g} mm, {grid}x{grid}: median σ_d {np.median(d[:, 1]):.3f} mm, rms "
                      f"(d − true) {np.sqrt(np.mean((d[:, 0] - scene.true_d) ** 2)):.3f} mm; ratio at the fitted d: "
                      f"median {np.median(got):.2f}, max {max(got):.2f} ({seeds} seeds)", flush=True)


if __name__ == "__main__":
    main()
