# SPDX-License-Identifier: MIT
"""filtercam.optics.forward: closed forms, composition of sources, ground truth, scans, pinholes, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam.errors import InputError, UnsupportedError  # noqa: E402
from filtercam.optics import bases, forward  # noqa: E402
from filtercam.optics.reconstruct import ScanGeometry, reconstruct  # noqa: E402

HEAD = forward.Head(h=4.0, d=30.0)
SENSOR = forward.Sensor(10, 8, 0.5)
OPEN = forward.Filter.open(4000.0, 4.0)


def disk_factor(r: float, z: float, rho: float) -> float:
    """Configuration factor element → parallel disk (radius r, distance z, lateral offset rho)."""
    a = z * z + rho * rho + r * r
    return 0.5 * (1.0 - (z * z + rho * rho - r * r) / math.sqrt(a * a - 4.0 * r * r * rho * rho))


def test_disk_matches_closed_form() -> None:
    disk = forward.LambertianDisk(forward.Pose((2.0, -1.0, 70.0)), radius=6.0, exitance=500.0)
    for s, t in [(0.0, 0.0), (2.0, -1.0), (-15.0, 7.0), (30.0, 20.0)]:
        e = forward.irradiance_at(disk, HEAD, OPEN, s, t, order=10)
        want = 500.0 * disk_factor(6.0, 100.0, math.hypot(s - 2.0, t + 1.0))
        assert e == pytest.approx(want, rel=1e-10)


def test_point_source_inverse_square_cos3() -> None:
    p = (0.5, 0.3, 40.0)
    src = forward.PointSource(p, 2.0)
    img = forward.irradiance(src, HEAD, OPEN, SENSOR)
    s = (np.arange(10) + 0.5 - 5.0) * 0.5
    t = (np.arange(8) + 0.5 - 4.0) * 0.5
    dx, dy = s[None, :] - p[0], t[:, None] - p[1]
    dz = p[2] + HEAD.d
    cos = dz / np.sqrt(dx * dx + dy * dy + dz * dz)
    np.testing.assert_allclose(img, 2.0 * cos**3 / dz**2 * 1e6, rtol=1e-13)


@pytest.mark.integration  # a whole command or a long sweep
def test_sources_compose_linearly() -> None:
    a = forward.LambertianDisk(forward.Pose((1.0, 0.0, 40.0), (0.2, 0.0, -1.0)), 3.0, 800.0)
    b = forward.TexturedPanel(forward.Pose((0.0, 1.0, 35.0), rotation=0.3), 6.0, 4.0,
                              np.array([[1.0, 2.0], [3.0, 0.5]]), scale=50.0, interp="linear")
    c = forward.LED(forward.Pose((-1.0, 0.0, 30.0)), 1.0, 3.0, 0.05)
    dual, _ = bases.dual("bell")
    flt = forward.Filter.dual(dual)
    imgs = [forward.irradiance(x, HEAD, flt, SENSOR, pixel="average") for x in (a, b, c)]
    combo = forward.irradiance(a + 2.0 * b - c, HEAD, flt, SENSOR, pixel="average")
    np.testing.assert_allclose(combo, imgs[0] + 2.0 * imgs[1] - imgs[2], rtol=0, atol=1e-13 * np.abs(combo).max())
    assert sum([a, b]).terms() == (a + b).terms()


@pytest.mark.integration  # a whole command or a long sweep
def test_irradiance_agrees_with_ground_truth() -> None:
    disk = forward.LambertianDisk(forward.Pose((0.5, -0.5, 45.0), (0.1, 0.2, -1.0)), 4.0, 1000.0)
    dual, _ = bases.dual("hat")
    flt = forward.Filter.dual(dual)
    e = forward.irradiance(disk, HEAD, flt, SENSOR, pixel="average", sub_order=4)
    gt = forward.ground_truth(disk, HEAD, flt, SENSOR, order=8)
    assert gt.shape == (8, 10)
    assert np.abs(e - gt).max() < 1e-4 * np.abs(gt).max()
    approx = forward.ground_truth(disk, HEAD, flt, SENSOR, mode="approx")
    assert not np.allclose(approx, gt)  # a different basis: Ψ = Φ·Φ has no 1/G


@pytest.mark.integration  # a whole command or a long sweep
def test_scan_layout_and_reconstruction() -> None:
    geom = ScanGeometry(h=2.0, d=20.0, pitch_x=0.4, pitch_y=0.4, x0=-2.0, y0=0.0)
    sensor = forward.Sensor(6, 5, 0.4)
    led = forward.LED.from_flux(forward.Pose((0.0, 0.0, 25.0)), 2.0, 2.0, 0.1)
    box = bases.basis("box")
    flt = forward.Filter.dual(box)
    scan = forward.irradiance_scan(led, geom, 3, 2, flt, sensor)
    assert scan.shape == (3, 2, 5, 6)
    # head (2, 1) alone: a one-head scan there (the same C route) to rounding; the single-head call, whose LED
    # takes the separable route (docs/forward-model.md §8), to that route's accuracy
    alone = forward.irradiance_scan(led, ScanGeometry(h=2.0, d=20.0, pitch_x=0.4, pitch_y=0.4, x0=2.0, y0=2.0), 1, 1,
                                    flt, sensor)
    np.testing.assert_allclose(scan[2, 1], alone[0, 0], rtol=1e-14)
    one = forward.irradiance(led, forward.Head(2.0, 20.0, x=-2.0 + 2.0 * 2, y=2.0), flt, sensor, pixel="average")
    assert np.abs(scan[2, 1] - one).max() <= 1e-4 * np.abs(one).max()
    gt = forward.ground_truth_scan(led, geom, 3, 2, flt, sensor)
    lf = reconstruct(scan.astype(np.float32), geom, basis="box", threads=2)
    lf_gt = reconstruct(gt.astype(np.float32), geom, basis="box", threads=2)
    # plain pixel averages behind a box film: ~1e-3 where the penumbra crosses a pixel (docs/forward-model.md §7)
    np.testing.assert_allclose(lf.values, lf_gt.values, rtol=1e-3)


def test_pinhole_and_flux() -> None:
    pt = forward.PointSource((0.2, -0.1, 20.0), 1.0)
    with pytest.raises(UnsupportedError):
        forward.irradiance(pt, HEAD, forward.Filter.pinhole(), SENSOR)
    img = forward.irradiance(pt, HEAD, forward.Filter.pinhole(), SENSOR, pixel="average")
    assert np.count_nonzero(img) == 1
    assert pt.flux().total_w == pytest.approx(4.0 * math.pi)
    assert pt.flux().through_s_w == pytest.approx(2.0 * math.pi)
    led = forward.LED.from_flux(forward.Pose((0.0, 0.0, 10.0)), 1.0, 5.0, 0.3)
    assert led.flux().total_w == pytest.approx(0.3, rel=1e-12)


def test_radiance_broadcasts() -> None:
    disk = forward.LambertianDisk(forward.Pose((0.0, 0.0, 10.0)), 2.0, math.pi * 7.0)
    r = disk.radiance(np.zeros((2, 3)), 0.0, np.array([0.0, 0.1, 0.5]), 0.0)
    assert r.shape == (2, 3)
    np.testing.assert_array_equal(r[0], [7.0, 7.0, 0.0])


def test_bad_input() -> None:
    with pytest.raises(InputError):
        forward.irradiance(forward.LambertianDisk(forward.Pose((0.0, 0.0, 1.0), (1.0, 0.0, -1.0)), 5.0, 1.0),
                           HEAD, OPEN, SENSOR)  # dips below S
    with pytest.raises(InputError):
        forward.TexturedPanel(forward.Pose((0.0, 0.0, 5.0)), 1.0, 1.0, np.ones(3)).flux()
    with pytest.raises(InputError):
        forward.irradiance(forward.PointSource((0, 0, 5), 1.0), HEAD,
                           forward.Filter.transmission(bases.basis("box"), kappa=2.0), SENSOR)
    with pytest.raises(InputError):
        forward.irradiance(forward.PointSource((0, 0, 5), 1.0), HEAD, OPEN, SENSOR, pixel="corner")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        forward.irradiance("not a source", HEAD, OPEN, SENSOR)  # type: ignore[arg-type]
    with pytest.raises(InputError):
        forward.irradiance(forward.PointSource((0, 0, 5), 1.0), forward.Head(4.0, -1.0), OPEN, SENSOR)
