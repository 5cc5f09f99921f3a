# SPDX-License-Identifier: MIT
"""Near field out of a light field: illuminance on planes at several distances and orientations, the luminance
image of a pinhole camera, their uncertainties, OpenEXR output read back by the OpenEXR package, bad input."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from photometry_support import DISK_M, DISK_R, DISK_Z, disk, disk_factor, disk_lightfield  # noqa: E402

from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import forward  # noqa: E402
from filtercam.photometry import _core, images, nearfield, plots, synth  # noqa: E402


def _plane(z: float, size: float = 8.0, n: int = 5) -> nearfield.Plane:
    return nearfield.Plane((0.0, 0.0, z), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), size, size, n, n)


def test_illuminance_on_planes_at_several_distances_against_the_disk() -> None:
    lf = disk_lightfield()
    for z in (-10.0, -30.0, -80.0):
        plane = _plane(z)
        img = nearfield.illuminance(lf, plane)
        pts = plane.points()
        rho = np.hypot(pts[..., 0], pts[..., 1])
        want = DISK_M * np.vectorize(disk_factor)(DISK_R, DISK_Z - z, rho)
        # sampling error of the light field (its disk edge is located to ±Δa/2 in slope): ≤ 1 %
        np.testing.assert_allclose(img.values, want, rtol=1e-2)
        assert img.unit == "W/m^2" and img.sigma is not None


def test_illuminance_is_the_exact_integral_of_the_interpolant() -> None:
    # the forward model integrates the same quadrilinear light field over an open aperture, adaptively
    lf = disk_lightfield()
    src = forward.SampledLightField(lf.values.astype(np.float64), (lf.x0, lf.y0, lf.a0, lf.b0),
                                    (lf.dx, lf.dy, lf.da, lf.db))
    for d, x in ((30.0, 0.0), (30.0, 3.0), (80.0, 1.0)):
        ref = forward.irradiance_at(src, forward.Head(h=1.0, d=d, x=x, y=0.5), forward.Filter.open(60.0, 1.0),
                                    0.0, 0.0, order=8)
        e, _ = _core.illuminance(lf, [[x, 0.5, -d]], [0, 0, 1], 16)
        assert e[0] == pytest.approx(ref, rel=5e-5)


def test_tilted_plane_receives_cos_weighted_light() -> None:
    lf = disk_lightfield()
    p = (0.0, 0.0, -60.0)
    tilt = math.radians(30.0)
    e_flat, _ = _core.illuminance(lf, [p], [0, 0, 1], 4)
    e_tilt, _ = _core.illuminance(lf, [p], [math.sin(tilt), 0, math.cos(tilt)], 4)
    # the disk subtends ±2° at 80 mm: all its light arrives within 2° of the axis
    assert e_tilt[0] == pytest.approx(e_flat[0] * math.cos(tilt), rel=2e-3)


def test_illuminance_uncertainty_follows_the_noise_of_a_reconstruction() -> None:
    scan = synth.scan_source(disk(), synth.ScanSetup(grid=9, h=2.0, d=10.0, width=12, height=12, pitch=0.4))
    plane = _plane(-40.0, size=6.0, n=6)
    noisy = nearfield.illuminance(scan.measured, plane, oversample=2)
    truth = nearfield.illuminance(scan.truth, plane, oversample=2)
    assert noisy.sigma is not None and np.all(noisy.sigma > 0)
    z = (noisy.values - truth.values) / noisy.sigma
    assert 0.3 < float(np.std(z)) < 2.0 and np.max(np.abs(z)) < 5.0


def test_luminance_image_of_the_disk() -> None:
    lf = disk_lightfield()
    cam = nearfield.PinholeCamera((0.0, 0.0, -30.0), (0.0, 0.0, 0.0), fov_deg=24.0, width=64, height=64)
    img = nearfield.luminance_image(lf, cam)
    d = cam.view_directions()
    # where each pixel's ray meets the disk plane, and whether it stays inside the measured slopes
    t = (DISK_Z + 30.0) / d[..., 2]
    rho = np.hypot(t * d[..., 0], t * d[..., 1])
    slope = np.hypot(d[..., 0], d[..., 1]) / d[..., 2]
    # the interpolant blurs the rim over a position cell (0.5 mm, box-filtered, then linear) and a direction
    # step (0.02 × 20 mm): compare 1.2 mm away from it
    inner = (rho < DISK_R - 1.2) & (slope < 0.19)
    outer = rho > DISK_R + 1.2
    assert inner.sum() > 50 and outer.sum() > 100
    np.testing.assert_allclose(img.values[inner], DISK_M / math.pi, rtol=1e-3)
    assert np.max(img.values[outer]) < 1e-3 * DISK_M / math.pi
    # the image integrates to the illuminance at the pinhole: Σ L cosθ dω over the pixels
    px = 2 * math.tan(math.radians(12.0)) / 64
    cos_axis = d[..., 2]
    e_img = float(np.sum(img.values * cos_axis * cos_axis**3) * px * px)
    e_pin, _ = _core.illuminance(lf, [[0.0, 0.0, -30.0]], [0, 0, 1], 8)
    assert e_img == pytest.approx(e_pin[0], rel=2e-2)  # 64² pixels resolve the disk's rim to ~1 %
    # unit sample variance: σ² = Σ w² over the 16 interpolation weights (Σ w = 1), so 1/16 ≤ σ² ≤ 1
    assert img.sigma is not None
    assert np.all(img.sigma[inner] >= 0.25 - 1e-9) and np.all(img.sigma[inner] <= 1 + 1e-9)


def test_luminance_image_of_a_textured_panel() -> None:
    tex = np.array([[1.0, 3.0], [2.0, 0.5]])
    panel = forward.TexturedPanel(forward.Pose((0.0, 0.0, 15.0)), width=8.0, height=8.0, texture=tex, scale=100.0)
    grid = synth.SampleGrid(nx=61, ny=61, dx=0.25, na=11, nb=11, da=0.04)
    lf = synth.sample_source(panel, grid, variance=0.0)
    cam = nearfield.PinholeCamera((0.0, 0.0, -25.0), (0.0, 0.0, 0.0), fov_deg=14.0, width=48, height=48)
    img = nearfield.luminance_image(lf, cam)
    d = cam.view_directions()
    t = 40.0 / d[..., 2]
    x, y = t * d[..., 0], t * d[..., 1]
    # off the texel edges by more than the interpolant's blur (a position step 0.25 mm plus a direction step
    # 0.04 × 15 mm)
    away = (np.abs(x) > 1.0) & (np.abs(y) > 1.0) & (np.abs(x) < 3.0) & (np.abs(y) < 3.0)
    col, row = (x > 0).astype(int), (y > 0).astype(int)
    want = 100.0 * tex[row, col]
    np.testing.assert_allclose(img.values[away], want[away], rtol=1e-3)


def test_exr_and_png_outputs(tmp_path: Path) -> None:
    oe = pytest.importorskip("OpenEXR")
    lf = disk_lightfield()
    img = nearfield.illuminance(lf, nearfield.Plane((0.0, 1.0, -30.0), (0, 0, 1), (1, 0, 0), 12.0, 8.0, 24, 16))
    path = images.write_exr(tmp_path / "e.exr", img)
    with oe.File(str(path)) as f:
        ch = f.channels()
        e = np.asarray(ch["illuminance"].pixels)
        s = np.asarray(ch["sigma"].pixels)
        unit = f.header()["filtercam:unit"]  # read while the file is open
    np.testing.assert_allclose(e, img.values[::-1], rtol=1e-6)  # row 0 at the top (+v)
    assert img.sigma is not None
    np.testing.assert_allclose(s, img.sigma[::-1], rtol=1e-6)
    assert unit == "W/m^2" and e.shape == (16, 24)
    png = plots.false_colour(img, tmp_path / "e.png", "test")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = plots.isolux(img, tmp_path / "iso.svg")
    assert b"<svg" in svg.read_bytes()[:400]


def test_bad_planes_and_cameras_are_clear_errors(tmp_path: Path) -> None:
    lf = disk_lightfield()
    with pytest.raises(InputError, match="behind the light field's sampling plane"):
        nearfield.illuminance(lf, _plane(5.0))
    with pytest.raises(InputError, match="behind the light field's sampling plane"):
        # a vertical wall from z = −6 to +4 mm: partly on the source's side of S
        nearfield.illuminance(lf, nearfield.Plane((5.0, 0, -1.0), (-1, 0, 0), (0, 1, 0), 10.0, 10.0, 3, 3))
    with pytest.raises(InputError, match="faces away"):
        nearfield.illuminance(lf, nearfield.Plane((0, 0, -20.0), (0, 0, -1), (1, 0, 0), 4.0, 4.0, 3, 3))
    with pytest.raises(InputError, match="behind the light field's sampling plane"):
        nearfield.luminance_image(lf, nearfield.PinholeCamera((0, 0, 30.0), (0, 0, 0)))
    with pytest.raises(InputError, match="parallel to the normal"):
        nearfield.Plane((0, 0, -5.0), (0, 0, 1), (0, 0, 2), 1.0, 1.0, 2, 2).points()
    with pytest.raises(InputError, match=".exr"):
        images.write_exr(tmp_path / "e.tiff", nearfield.illuminance(lf, _plane(-20.0)))
    assert list(tmp_path.iterdir()) == []
