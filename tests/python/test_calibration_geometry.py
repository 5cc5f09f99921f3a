# SPDX-License-Identifier: MIT
"""The head's geometry from a pinhole calibration scan (filtercam.optics.geometry_fit) against injected truth —
docs/calibration.md §5."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam import _core  # noqa: E402
from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import forward, masks  # noqa: E402
from filtercam.optics.dual_filters import resolve_dual  # noqa: E402
from filtercam.optics.geometry_fit import (  # noqa: E402
    GEOMETRY_PARAMETERS,
    HeadGeometry,
    Pinhole,
    fit_geometry,
    measure_pinhole_film,
    pinhole_intensities,
    render_pinhole,
    simulate_pinhole_scan,
)
from filtercam.optics.imperfect import Film, Gantry, design_film  # noqa: E402

H = 1.0
NOMINAL = HeadGeometry(d=20.0, pitch=0.15)
SOURCE = Pinhole(0.5, 0.5, 40.0)
SHAPE = (3, 3, 24, 24)  # 3 × 3 positions, 24 × 24 pixels
DZ = (0.0, 30.0)  # two source heights 30 mm apart


def _film() -> Film:
    df = resolve_dual("hat", "compact", 3.5)
    return design_film(masks.design_masks(df.phi, df.support, basis="hat", dual=df.label, spacing_mm=H,
                                          pixel_mm=H / 8, split="posneg", breakpoints=df.breakpoints))


def _linear_profile(values: np.ndarray, step: float) -> object:
    """The 1-D profile that is linear between the centres of `values` (pixel `step`) and falls to 0 one pixel
    beyond the outermost centres — sample_film's bilinear interpolation along one axis."""
    v = np.concatenate([[0.0], values, [0.0]])
    coef = np.ascontiguousarray(np.stack([v[:-1], np.diff(v)], axis=1))  # u normalised to the piece
    return _core.filter_from_pieces((-0.5 * len(values) - 0.5) * step, step, coef)


def test_pinhole_images_agree_with_the_forward_model() -> None:
    """A point source through a separable film: render_pinhole and the C forward model differ only by the
    constant radiometric normalisation (the geometry — projection, sensor axes, head positions — is the same)."""
    rng = np.random.default_rng(0)
    n, pix = 12, 0.25
    fx, fy = rng.uniform(0.2, 1.0, n), rng.uniform(0.2, 1.0, n)
    film = Film(np.outer(fy, fx), pix, H)
    images, _ = render_pinhole(film, HeadGeometry(20.0, 0.1), Pinhole(0.3, -0.2, 40.0), [1.0], H, [0.0],
                               (2, 2, 20, 24), subsamples=1)
    flt = forward.Filter.dual(_linear_profile(fx, pix / H), _linear_profile(fy, pix / H))
    ratios = []
    for m in range(2):
        for n_ in range(2):
            ref = forward.irradiance(forward.PointSource((0.3, -0.2, 40.0), 1.0), forward.Head(h=H, d=20.0, x=m * H,
                                     y=n_ * H), flt, forward.Sensor(24, 20, 0.1), pixel="centre", image_tol=0.0)
            lit = np.abs(ref) > 1e-3 * np.abs(ref).max()
            assert lit.sum() > 100
            ratios.append(images[0, m, n_][lit] / ref[lit])
    r = np.concatenate(ratios)
    np.testing.assert_allclose(r, r[0], rtol=1e-10)


def _random_truth(rng: np.random.Generator) -> HeadGeometry:
    return HeadGeometry(d=20.0 + 0.3 * rng.standard_normal(), pitch=0.15 * (1 + 2e-3 * rng.standard_normal()),
                        offset_x=0.03 * rng.standard_normal(), offset_y=0.03 * rng.standard_normal(),
                        rotation=3e-3 * rng.standard_normal(),
                        gantry=Gantry(1 + 2e-3 * rng.standard_normal(), 1 + 2e-3 * rng.standard_normal(),
                                      2e-3 * rng.standard_normal()))


@pytest.mark.integration  # 60 seeded fits: about a minute
def test_fitted_geometry_recovers_the_injected_one_within_its_sigma() -> None:
    """Over seeded trials (injected d, pitch, offset, rotation, step scales, skew and source position), the
    normalised errors (fitted − injected)/σ have mean 0 ± 0.1 and variance 1 ± 0.3."""
    film = _film()
    rng = np.random.default_rng(2026)
    z, chi2 = [], []
    for _ in range(60):
        truth = _random_truth(rng)
        source = Pinhole(0.5 + 0.1 * rng.standard_normal(), 0.5 + 0.1 * rng.standard_normal(),
                         40.0 + 0.5 * rng.standard_normal())
        scan = simulate_pinhole_scan(film, truth, source, [1.0, 0.5], H, DZ, SHAPE, read_noise=0.01, gain=1e-3,
                                     rng=rng, subsamples=1)
        fit = fit_geometry(scan, film, NOMINAL, SOURCE)  # started from the design and the nominal source
        z.append(list(fit.normalised_errors(truth).values()))
        chi2.append(fit.chi2 / fit.dof)
    zs = np.array(z)
    print(f"normalised geometry errors over {len(zs)} trials: mean {zs.mean():+.3f}, variance {zs.var():.3f}; "
          f"per parameter mean {dict(zip(GEOMETRY_PARAMETERS, zs.mean(0).round(2)))}, "
          f"variance {dict(zip(GEOMETRY_PARAMETERS, zs.var(0).round(2)))}; chi2/dof {np.mean(chi2):.3f}; "
          f"last sigma {fit.sigma}")
    assert abs(zs.mean()) < 0.1 and abs(zs.var() - 1.0) < 0.3
    band = 4.0 / np.sqrt(len(zs))  # per parameter, 4 standard errors of a sample mean (of a variance: × √2)
    assert np.all(np.abs(zs.mean(0)) < band) and np.all(np.abs(zs.var(0) - 1.0) < np.sqrt(2.0) * band)
    assert abs(np.mean(chi2) - 1.0) < 0.05


@pytest.mark.parametrize(("dz", "shape", "named", "reason"), [
    ((0.0,), SHAPE, ("d", "pitch", "offset_x", "scale_x"), "one source height"),
    (DZ, (1, 1, 24, 24), ("scale_x", "scale_y", "skew"), "single position"),
    (DZ, (3, 1, 24, 24), ("scale_y", "skew"), "single row"),
])
def test_a_scan_that_does_not_constrain_a_parameter_is_refused(dz: tuple[float, ...], shape: tuple[int, ...],
                                                               named: tuple[str, ...], reason: str) -> None:
    film = _film()
    scan = simulate_pinhole_scan(film, NOMINAL, SOURCE, [1.0] * len(dz), H, dz, shape,  # type: ignore[arg-type]
                                 read_noise=0.01, gain=1e-3, rng=np.random.default_rng(1), subsamples=1)
    with pytest.raises(InputError, match="does not constrain") as info:
        fit_geometry(scan, film, NOMINAL, SOURCE)
    message = str(info.value)
    assert "rank" in message and reason in message
    listed = message.split("does not constrain ")[1].split(":")[0].split(", ")
    assert set(named) <= set(listed)
    if shape[0] * shape[1] > 1 and len(dz) > 1:  # a single row: only the other axis is missing
        assert set(listed) == set(named)


def test_bad_calibration_scans_are_refused() -> None:
    film = _film()
    scan = simulate_pinhole_scan(film, NOMINAL, SOURCE, [1.0, 1.0], H, DZ, SHAPE, read_noise=0.01, gain=1e-3,
                                 rng=np.random.default_rng(2), subsamples=1)
    from filtercam.optics.geometry_fit import PinholeScan

    with pytest.raises(InputError, match="variance"):
        PinholeScan(scan.images, np.zeros_like(scan.variance), H, DZ)
    with pytest.raises(InputError, match="height offsets"):
        PinholeScan(scan.images, scan.variance, H, (0.0,))
    with pytest.raises(InputError, match="misses every sensor"):
        fit_geometry(scan, film, NOMINAL, Pinhole(500.0, 0.0, 40.0))


@pytest.mark.integration  # two passes of 784 film cells: about half a minute
def test_film_measured_through_the_head_matches_the_printed_one_within_its_uncertainty() -> None:
    """Every pass of a misprinted film seen by the pinhole through the head (the geometry known, the intensity from
    film-removed exposures): normalised errors of the transmission mean 0 ± 0.1, variance 1 ± 0.3."""
    from filtercam.optics.imperfect import PrintDefects, print_pass

    df = resolve_dual("hat", "compact", 3.5)
    ms = masks.design_masks(df.phi, df.support, basis="hat", dual=df.label, spacing_mm=H, pixel_mm=H / 8,
                            split="posneg", breakpoints=df.breakpoints)
    rng = np.random.default_rng(5)
    truth = _random_truth(rng)
    noise = {"read_noise": 0.003, "gain": 1e-4, "rng": rng}
    clear = Film(np.ones((2, 2)), 1e6, H)  # film removed: transmission 1 everywhere
    intensity = pinhole_intensities(simulate_pinhole_scan(clear, truth, SOURCE, [1.0, 0.6], H, DZ, SHAPE, **noise),
                                    truth, SOURCE)
    assert intensity == pytest.approx((1.0, 0.6), rel=1e-3)
    for p in ms.passes:
        printed = print_pass(p.transmission, ms.pixel_mm, PrintDefects.random(rng, 1.5))
        scan = simulate_pinhole_scan(Film(printed, ms.pixel_mm, H), truth, SOURCE, [1.0, 0.6], H, DZ, SHAPE,
                                     **noise)
        got = measure_pinhole_film(scan, printed.shape, ms.pixel_mm, truth, SOURCE, intensity)
        seen = np.isfinite(got.transmission)
        z = (got.transmission - printed)[seen] / got.sigma[seen]
        print(f"pass {p.name}: {seen.sum()} of {seen.size} cells seen, normalised errors mean {z.mean():+.3f}, "
              f"variance {z.var():.3f}, median sigma {np.median(got.sigma[seen]):.2e}")
        assert seen.sum() > 0.9 * seen.size
        assert abs(z.mean()) < 0.1 and abs(z.var() - 1.0) < 0.3
