# SPDX-License-Identifier: MIT
"""Far field out of a light field: intensity, flux, beam angles, luminous centre and photometric distance against
closed forms of analytic sources, and the propagated uncertainty against the noise of a reconstructed scan."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from photometry_support import DISK_M, DISK_R, DISK_Z, LED_N, disk, disk_factor, disk_lightfield, led, led_lightfield  # noqa: E402

from filtercam.optics import forward  # noqa: E402
from filtercam.photometry import _core, farfield, synth  # noqa: E402

MM2 = 1e-6


def test_disk_intensity_is_lambertian() -> None:
    lf = disk_lightfield()
    ff = farfield.far_field(lf, c_step_deg=30.0, gamma_step_deg=0.5)
    i0 = DISK_M / math.pi * math.pi * DISK_R**2 * MM2  # L·A
    inside = np.isfinite(ff.intensity)
    want = i0 * np.cos(np.radians(ff.gamma_deg))[None, :] * np.ones_like(ff.intensity)
    # box-prefiltered samples (8² points per 0.5 mm cell): the disk's area is resolved to ~1e-3
    assert np.max(np.abs(ff.intensity[inside] / want[inside] - 1)) < 3e-3
    assert ff.gamma_covered_deg == pytest.approx(math.degrees(math.atan(0.21)), abs=1e-9)
    assert not np.any(inside[:, ff.gamma_deg > 16.7])  # beyond the corner of the slope box nothing is measured


def test_flux_is_the_exact_integral_of_the_interpolant_and_matches_the_disk() -> None:
    lf = disk_lightfield()
    flux, var, _ = _core.flux(lf)
    independent = forward.SampledLightField(lf.values.astype(np.float64), (lf.x0, lf.y0, lf.a0, lf.b0),
                                            (lf.dx, lf.dy, lf.da, lf.db)).flux().total_w
    assert flux == pytest.approx(independent, rel=1e-9)
    # closed form: L·A·∫∫ cos⁴θ da db over the measured slope box (the interpolant is constant in the outer half)
    a = np.linspace(-0.21, 0.21, 2001)
    w = np.full(a.size, a[1] - a[0])
    w[[0, -1]] *= 0.5
    cos4 = 1.0 / (1.0 + a[:, None] ** 2 + a[None, :] ** 2) ** 2
    want = DISK_M * DISK_R**2 * MM2 * float(w @ cos4 @ w)
    assert flux == pytest.approx(want, rel=3e-3)
    assert var == pytest.approx((MM2 * lf.dx * lf.dy) ** 2 * np.sum(_core.flux(lf)[2] ** 2) * 41 * 41, rel=1e-9)


def test_led_cos_n_intensity_and_beam_angle() -> None:
    lf = led_lightfield()
    src = led()
    ff = farfield.far_field(lf, c_step_deg=90.0, gamma_step_deg=1.0)
    g = np.radians(ff.gamma_deg)
    for k, c in enumerate(ff.c_deg):
        ok = np.isfinite(ff.intensity[k]) & (np.tan(g) <= 1.0 + 1e-9)  # not the clamped outer half cell
        want = src.axial_intensity * np.cos(g[ok]) ** LED_N
        # linear interpolation between directions 0.1 apart: error ≤ (0.1²/8)·max|I''| ≈ 4e-3·I0
        assert np.max(np.abs(ff.intensity[k, ok] - want)) < 6e-3 * src.axial_intensity, c
    beam = math.degrees(2 * math.acos(0.5 ** (1 / LED_N)))  # 75.0°
    for b in ff.beams:
        assert b.beam_deg == pytest.approx(beam, abs=0.5), b.plane
        assert b.field_deg is None  # 10 % lies at γ = 62°, beyond the measured 45°


def test_luminous_centre_size_and_photometric_distance() -> None:
    lf = disk_lightfield()
    ff = farfield.far_field(lf, c_step_deg=90.0, gamma_step_deg=1.0)
    assert ff.centre_mm == pytest.approx((0.0, 0.0, DISK_Z), abs=0.05)
    assert ff.luminous_size_mm == pytest.approx(2 * DISK_R, rel=0.06)
    assert ff.photometric_distance_mm == pytest.approx(5 * ff.luminous_size_mm)
    for chk in ff.checks:
        # closed form of the far-field error on the axis of a Lambertian disk: E_far/E_near − 1 = r²/D². The near
        # field carries the light field's directional sampling error: the disk's edge is point-sampled every
        # 0.02 in slope, i.e. located to ±0.2 mm at z = 20 mm, which moves E by up to 1 % (docs/photometry.md §4)
        assert chk.deviation == pytest.approx((DISK_R / chk.distance_mm) ** 2, abs=1e-2), chk
        assert chk.near_field == pytest.approx(DISK_M * disk_factor(DISK_R, chk.distance_mm, 0.0), rel=1e-2)
    holds = ff.far_field_from_mm
    assert holds is not None and holds <= ff.photometric_distance_mm


def test_reconstructed_scan_far_field_within_propagated_uncertainty() -> None:
    scan = synth.scan_source(disk(), synth.ScanSetup(grid=9, h=2.0, d=10.0, width=12, height=12, pitch=0.4))
    noisy = farfield.far_field(scan.measured, c_step_deg=30.0, gamma_step_deg=1.0)
    truth = farfield.far_field(scan.truth, c_step_deg=30.0, gamma_step_deg=1.0)
    ok = np.isfinite(noisy.intensity)
    assert noisy.sigma is not None and ok.sum() > 50
    z = (noisy.intensity[ok] - truth.intensity[ok]) / noisy.sigma[ok]
    # neighbouring grid directions share samples, so z is correlated; its spread still follows the variance
    assert 0.5 < float(np.std(z)) < 1.5
    assert np.max(np.abs(z)) < 5.0
    assert noisy.flux_sigma is not None
    assert abs(noisy.flux - truth.flux) < 5 * noisy.flux_sigma
