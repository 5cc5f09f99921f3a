# SPDX-License-Identifier: MIT
"""Imperfect heads (filtercam.optics.imperfect) and reconstruction with a measured filter
(filtercam.optics.measured_filter), against injected truth — docs/calibration.md §1–2."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import bases, forward, masks  # noqa: E402
from filtercam.optics.dual_filters import resolve_dual  # noqa: E402
from filtercam.optics.imperfect import (  # noqa: E402
    Film,
    Gantry,
    ImperfectHead,
    PrintDefects,
    design_film,
    print_pass,
    printed_filter,
    separable_terms,
    simulate_scan,
    truncated,
)
from filtercam.optics.measured_filter import (  # noqa: E402
    GramKernel,
    film_gram,
    gram_kernel,
    pass_defects,
    reconstruct_measured,
    unmix,
)
from filtercam.optics.reconstruct import ScanGeometry, reconstruct  # noqa: E402

H = 1.0
PITCH = 0.25  # h / pitch = 4 pixels
D = 20.0


def _mask_set() -> masks.MaskSet:
    df = resolve_dual("hat", "compact", 3.5)
    return masks.design_masks(df.phi, df.support, basis="hat", dual=df.label, spacing_mm=H, pixel_mm=H / 8,
                              split="posneg", breakpoints=df.breakpoints)


def test_print_pass_tone_blur_and_placement_against_closed_forms() -> None:
    rng = np.random.default_rng(3)
    t = rng.uniform(0.0, 1.0, size=(16, 16))
    np.testing.assert_array_equal(print_pass(t, 0.1, PrintDefects()), t)
    np.testing.assert_allclose(print_pass(t, 0.1, PrintDefects(gamma=1.3, t_clear=0.9)), 0.9 * t**1.3, rtol=1e-14)
    half = np.full((4, 4), 0.5)
    np.testing.assert_allclose(print_pass(half, 0.1, PrintDefects(dot_gain=0.05)), 0.45, rtol=1e-14)
    shifted = print_pass(t, 0.1, PrintDefects(shift_mm=(0.2, -0.1)))  # 2 pixels in x, −1 in y
    np.testing.assert_allclose(shifted[:-1, 2:], t[1:, :-2], atol=1e-12)
    assert np.abs(shifted[:, :2]).max() < 1e-12 and np.abs(shifted[-1, :]).max() < 1e-12
    quarter = print_pass(t, 0.1, PrintDefects(rotation=math.pi / 2))  # (x, y) → (−y, x) on a centred grid
    np.testing.assert_allclose(quarter, np.rot90(t, k=1, axes=(1, 0)), atol=1e-12)
    blob = np.zeros((41, 41))
    blob[20, 20] = 1.0
    blurred = print_pass(blob, 0.01, PrintDefects(blur_mm=0.03))
    assert blurred.sum() == pytest.approx(1.0, rel=1e-9)
    r2 = ((np.arange(41) - 20.0)[None, :] ** 2 + (np.arange(41) - 20.0)[:, None] ** 2) * 0.01**2
    assert float((blurred * r2).sum()) == pytest.approx(2 * 0.03**2, rel=1e-3)


def test_bad_defects_and_films_are_refused() -> None:
    with pytest.raises(InputError, match="dot_gain"):
        PrintDefects(dot_gain=0.3)
    with pytest.raises(InputError, match="within"):
        print_pass(np.full((3, 3), 1.5), 0.1, PrintDefects())
    ms = _mask_set()
    with pytest.raises(InputError, match="2 passes need 2 defect sets"):
        printed_filter(ms, [PrintDefects()])


def test_separable_terms_reproduce_a_misprinted_film() -> None:
    ms = _mask_set()
    rng = np.random.default_rng(11)
    film = printed_filter(ms, [PrintDefects.random(rng, 2.0) for _ in ms.passes])
    terms = separable_terms(film, rtol=1e-12)
    assert len(terms) > 1  # a misprinted film is not a tensor product
    n = film.filter2d.shape[0]
    zeta = (np.arange(n) + 0.5 - 0.5 * n) * ms.pixel_mm / H
    total = sum(s * np.outer(np.asarray(f.profile_y.eval(zeta)), np.asarray(f.profile.eval(zeta)))
                for s, f in terms)
    np.testing.assert_allclose(total, film.filter2d, atol=1e-12 * np.abs(film.filter2d).max())


def _panel() -> forward.Source:
    u = (np.arange(64) + 0.5) / 64 - 0.5
    tex = np.exp(-(u[None, :] ** 2 + u[:, None] ** 2) / (2 * 0.22**2))
    return forward.TexturedPanel(forward.Pose((0.4, -0.3, 40.0)), 40.0, 40.0, tex, scale=100.0, interp="linear")


def test_simulated_head_positions_follow_the_gantry() -> None:
    src = _panel()
    geom = ScanGeometry(h=H, d=D, pitch_x=PITCH, pitch_y=PITCH, x0=-1.0, y0=0.5)
    sensor = forward.Sensor(8, 6, PITCH)
    film = Film(np.ones((8, 8)) / 4.0, 0.25, H)  # an open 2 h × 2 h square, Φ′ = ¼
    gantry = Gantry(scale_x=1.01, scale_y=0.98, skew=0.02)
    head = ImperfectHead(film, d=D + 0.3, gantry=gantry)
    images = simulate_scan(src, head, geom, 2, 2, sensor, order=4, threads=1)
    x = geom.x0 + H * (1.01 * 1 + 0.98 * math.sin(0.02) * 1)
    y = geom.y0 + H * 0.98 * math.cos(0.02) * 1
    ref = forward.irradiance(src, forward.Head(h=H, d=D + 0.3, x=x, y=y), forward.Filter.open(2.0 * H, H), sensor,
                             pixel="average", order=4, threads=1) / (4.0 * H**2)
    np.testing.assert_allclose(images[1, 1], ref, rtol=1e-9)


def test_gram_kernel_of_a_separable_film_is_the_product_of_1d_integrals() -> None:
    ms = _mask_set()
    n, step = ms.pixels, ms.pixel_mm / H
    profile = np.linspace(-0.2, 1.0, n) ** 2
    g = gram_kernel(np.outer(profile, profile), ms.pixel_mm, H, "hat")
    phi = bases.basis("hat")
    fine = 64  # midpoint rule inside each pixel: Φ is linear on most pixels, error O(step²/fine²)
    sub = (np.arange(n * fine) + 0.5) * step / fine - 0.5 * n * step
    one_d = np.array([np.sum(np.repeat(profile, fine) * np.asarray(phi.eval(sub - k))) * step / fine
                      for k in range(-g.half, g.half + 1)])
    np.testing.assert_allclose(g.kernel, np.outer(one_d, one_d), atol=1e-6)
    df = resolve_dual("hat", "compact", 3.5)  # the designed film's defect is the design grid's pixelisation
    pixelisation = masks.film_biorth_error(ms.profile, step, df.basis_phi, df.basis_support, df.basis_breakpoints)
    designed = film_gram(design_film(ms), "hat")
    c = designed.half
    a = designed.kernel[c] / math.sqrt(designed.kernel[c, c])  # the kernel is outer(a, a)
    np.testing.assert_allclose(designed.kernel, np.outer(a, a), atol=1e-13)
    assert float(np.max(np.abs(a - np.eye(1, a.size, c)[0]))) == pytest.approx(pixelisation, rel=1e-6)


def test_unmix_inverts_the_gram_mixing_exactly() -> None:
    rng = np.random.default_rng(5)
    geom = ScanGeometry(h=H, d=D, pitch_x=PITCH, pitch_y=PITCH / 2)
    nx, ny, rows, cols, qx, qy = 4, 3, 10, 9, 4, 8
    kernel = np.eye(1, 9, 4).reshape(3, 3) + 0.05 * rng.standard_normal((3, 3))
    gram = GramKernel(kernel, 1, "hat")
    ideal = rng.uniform(0.0, 1.0, size=(nx, ny, rows, cols))
    world = np.zeros((nx, ny, rows + (ny - 1) * qy, cols + (nx - 1) * qx))
    seen = np.zeros(world.shape, dtype=bool)
    for m in range(nx):
        for n in range(ny):
            world[m, n, n * qy:n * qy + rows, m * qx:m * qx + cols] = ideal[m, n]
            seen[m, n, n * qy:n * qy + rows, m * qx:m * qx + cols] = True
    measured = np.zeros_like(ideal)
    for m in range(nx):
        for n in range(ny):
            acc = np.zeros(world.shape[2:])
            for k in (-1, 0, 1):
                for lo in (-1, 0, 1):
                    if 0 <= m + k < nx and 0 <= n + lo < ny:
                        acc += kernel[lo + 1, k + 1] * np.where(seen[m, n], world[m + k, n + lo], 0.0)
            measured[m, n] = acc[n * qy:n * qy + rows, m * qx:m * qx + cols]
    np.testing.assert_allclose(unmix(measured, geom, gram), ideal, atol=1e-12)
    with pytest.raises(InputError, match="whole number of pixels"):
        unmix(measured, ScanGeometry(h=H, d=D, pitch_x=0.3, pitch_y=PITCH), gram)


def _lf_error(lf_values: np.ndarray, src: forward.Source, geom: ScanGeometry, d: float, keep: slice,
              band: slice) -> float:
    nx, ny, rows, cols = lf_values.shape
    x = geom.x0 + np.arange(nx) * geom.h
    y = geom.y0 + np.arange(ny) * geom.h
    a = (np.arange(cols) + 0.5 - 0.5 * cols) * geom.pitch_x / d
    b = (np.arange(rows) + 0.5 - 0.5 * rows) * geom.pitch_y / d
    truth = src.radiance(x[:, None, None, None], y[None, :, None, None], a[None, None, None, :],
                         b[None, None, :, None])
    diff = (lf_values - truth)[keep, keep, band, band]
    return float(np.sqrt(np.mean(diff**2)) / np.sqrt(np.mean(truth[keep, keep, band, band] ** 2)))


@dataclass(frozen=True)
class _Restore:
    """The scene of the restore tests: a poorly printed film and d off by 0.3 mm (docs/calibration.md §2.3)."""

    ms: masks.MaskSet
    defects: list[PrintDefects]
    true_d: float
    pitch: float
    e_ideal: float
    e_uncorrected: float
    real_images: np.ndarray


RESTORE_KEEP, RESTORE_BAND = slice(2, 3), slice(4, 8)  # heads with both neighbours each side; directions K·q in


@functools.cache
def _restore_scene() -> _Restore:
    df = resolve_dual("hat", "compact", 3.5)
    ms = masks.design_masks(df.phi, df.support, basis="hat", dual=df.label, spacing_mm=H, pixel_mm=H / 4,
                            split="posneg", breakpoints=df.breakpoints)  # a coarse film keeps the test fast
    src = _panel()
    nx = ny = 5
    pitch = 0.5  # h / pitch = 2
    geom = ScanGeometry(h=H, d=D, pitch_x=pitch, pitch_y=pitch, x0=-2.0, y0=-2.0)
    sensor = forward.Sensor(12, 12, pitch)
    rng = np.random.default_rng(2026)
    defects = [PrintDefects.random(rng, 3.0) for _ in ms.passes]  # a poor print: γ ± 30 %, ≤ 15 % dot gain
    rtol = 1e-3
    film = truncated(printed_filter(ms, defects), rtol)  # the truth the simulator renders
    true_d = D + 0.3
    ideal_images = simulate_scan(src, ImperfectHead(design_film(ms)), geom, nx, ny, sensor, order=1, rtol=rtol)
    real_images = simulate_scan(src, ImperfectHead(film, d=true_d), geom, nx, ny, sensor, order=1, rtol=rtol)
    e_ideal = _lf_error(reconstruct(ideal_images, geom, basis="hat").values, src, geom, D, RESTORE_KEEP,
                        RESTORE_BAND)
    e_uncorrected = _lf_error(reconstruct(real_images, geom, basis="hat").values, src, geom, D, RESTORE_KEEP,
                              RESTORE_BAND)
    return _Restore(ms, defects, true_d, pitch, e_ideal, e_uncorrected, real_images)


def _corrected_error(scene: _Restore, film: Film, d: float) -> float:
    """The light-field error reconstructed with `film` (its Gram kernel) and distance d."""
    geom = ScanGeometry(h=H, d=d, pitch_x=scene.pitch, pitch_y=scene.pitch, x0=-2.0, y0=-2.0)
    lf = reconstruct_measured(scene.real_images, geom, film_gram(film, "hat"))
    return _lf_error(lf.values, _panel(), geom, d, RESTORE_KEEP, RESTORE_BAND)


@pytest.mark.integration
def test_measured_filter_and_d_restore_the_ideal_accuracy() -> None:
    scene = _restore_scene()
    film = truncated(printed_filter(scene.ms, scene.defects), 1e-3)
    e_ideal, e_uncorrected = scene.e_ideal, scene.e_uncorrected
    e_corrected = _corrected_error(scene, film, scene.true_d)
    gram = film_gram(film, "hat")
    ms = scene.ms
    measured = {p.name: print_pass(p.transmission, ms.pixel_mm, dfx) for p, dfx in zip(ms.passes, scene.defects)}
    per_pass = pass_defects(ms.passes, measured, ms.pixel_mm, ms.spacing_mm, "hat")
    print(f"light-field error: ideal {e_ideal:.3e}, uncorrected {e_uncorrected:.3e} "
          f"({e_uncorrected / e_ideal:.1f}x), corrected {e_corrected:.3e} ({e_corrected / e_ideal:.2f}x); "
          f"Gram defect {gram.defect:.3e}, per pass {per_pass}")
    assert e_corrected <= 2.0 * e_ideal
    assert e_uncorrected >= 10.0 * e_ideal


@pytest.mark.integration
def test_film_and_geometry_measured_through_the_head_restore_the_ideal_accuracy() -> None:
    """End to end with what was MEASURED: the positive pass scanned on the flatbed (§3) gives the film with its
    absolute scale for the geometry fit (§5: 5 × 5 pinhole positions, two heights 60 mm apart) → d and pitch; every
    pass then seen through the head by the pinhole with that geometry (§5.7) → the film whose Gram kernel corrects
    the reconstruction, which uses the fitted d."""
    from filtercam.optics.filter_scan import Placement, measure_transmission, simulate_flatbed
    from filtercam.optics.geometry_fit import (
        HeadGeometry,
        Pinhole,
        fit_geometry,
        measure_pinhole_film,
        pinhole_intensities,
        simulate_pinhole_scan,
    )

    scene = _restore_scene()
    ms = scene.ms
    truth = HeadGeometry(scene.true_d, scene.pitch)  # the simulated head; the tests below only see its images
    rng = np.random.default_rng(1)
    noise = {"read_noise": 1e-3, "gain": 1e-5, "rng": rng}
    printed = {p.name: print_pass(p.transmission, ms.pixel_mm, dfx) for p, dfx in zip(ms.passes, scene.defects)}
    first = ms.passes[0].name
    page = simulate_flatbed(printed[first], ms.pixel_mm, 1200.0, Placement((13.7, 13.7), 0.01), (1300, 1300), 0.01,
                            rng)
    flatbed = Film(measure_transmission(page, 1200.0, ms.pixels, ms.pixel_mm).transmission, ms.pixel_mm, H)
    source = Pinhole(0.05, 0.05, 40.0)
    geometry_scan = simulate_pinhole_scan(Film(printed[first], ms.pixel_mm, H), truth, source, [1.0, 0.6], H,
                                          (0.0, 60.0), (5, 5, 12, 12), **noise)
    fit = fit_geometry(geometry_scan, flatbed, HeadGeometry(D, scene.pitch), Pinhole(0.0, 0.0, 40.0))
    head = HeadGeometry(fit.geometry.d, fit.geometry.pitch)
    dz, shape, step = (0.0, 30.0), (4, 4, 12, 12), 0.1  # the film scan: fine steps give many sampling phases
    clear = Film(np.ones((2, 2)), 1e6, H)
    intensity = pinhole_intensities(simulate_pinhole_scan(clear, truth, source, [1.0, 0.6], step, dz, shape, **noise),
                                    head, fit.pinhole)
    measured = {}
    for p in ms.passes:
        scan = simulate_pinhole_scan(Film(printed[p.name], ms.pixel_mm, H), truth, source, [1.0, 0.6], step, dz,
                                     shape, **noise)
        got = measure_pinhole_film(scan, printed[p.name].shape, ms.pixel_mm, head, fit.pinhole, intensity)
        assert np.all(np.isfinite(got.transmission))
        measured[p.name] = got.transmission
    film = Film(sum(p.sign * p.weight * measured[p.name] for p in ms.passes), ms.pixel_mm, H)
    e_ideal, e_uncorrected = scene.e_ideal, scene.e_uncorrected
    e_measured = _corrected_error(scene, film, fit.geometry.d)
    print(f"light-field error with the film and d measured through the head (d = {fit.geometry.d:.3f} ± "
          f"{fit.sigma['d']:.3f} mm, true {scene.true_d}): ideal {e_ideal:.3e}, uncorrected {e_uncorrected:.3e} "
          f"({e_uncorrected / e_ideal:.1f}x), measured {e_measured:.3e} ({e_measured / e_ideal:.2f}x)")
    assert abs(fit.geometry.d - scene.true_d) < 4.0 * fit.sigma["d"]
    assert e_measured <= 2.0 * e_ideal
    assert e_uncorrected >= 10.0 * e_ideal


def test_flatbed_scan_recovers_the_printed_transmission_within_its_uncertainty() -> None:
    from filtercam.optics.filter_scan import Placement, measure_transmission, simulate_flatbed

    ms = _mask_set()
    rng = np.random.default_rng(77)
    truth = print_pass(ms.passes[0].transmission, ms.pixel_mm, PrintDefects.random(rng, 1.5))
    dpi, noise = 1200.0, 0.02
    placement = Placement(offset_mm=(11.6, 11.5), angle=0.013)
    scan = simulate_flatbed(truth, ms.pixel_mm, dpi, placement, (1100, 1100), noise, rng)
    got = measure_transmission(scan, dpi, ms.pixels, ms.pixel_mm)
    z = (got.transmission - truth) / got.sigma
    print(f"normalised transmission errors: mean {z.mean():+.3f}, variance {z.var():.3f}, "
          f"fiducial rms {got.fiducial_rms_px:.3f} px")
    assert abs(z.mean()) < 0.1 and abs(z.var() - 1.0) < 0.3
    px = 1200.0 / 25.4
    c, s = math.cos(0.013), math.sin(0.013)
    np.testing.assert_allclose(got.matrix, px * np.array([[c, -s], [s, c]]), rtol=2e-3, atol=2e-3 * px)
    with pytest.raises(InputError, match="dpi"):
        measure_transmission(scan, 150.0, ms.pixels, ms.pixel_mm)
    with pytest.raises(InputError, match="edge of the scan"):
        measure_transmission(scan[:, 60:], dpi, ms.pixels, ms.pixel_mm)
