# SPDX-License-Identifier: MIT
"""The variance through the Gram correction (docs/calibration.md §2.4): against a dense inverse of the whole mixing
on a small case, and against the empirical variance of seeded noise on the simulator's misprinted head."""
from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from test_calibration import D, H, _panel  # noqa: E402

from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import forward, masks  # noqa: E402
from filtercam.optics.bases import BasisName  # noqa: E402
from filtercam.optics.dual_filters import resolve_dual  # noqa: E402
from filtercam.optics.imperfect import (  # noqa: E402
    Film,
    ImperfectHead,
    PrintDefects,
    printed_filter,
    simulate_scan,
    truncated,
)
from filtercam.optics.measured_filter import (  # noqa: E402
    GramKernel,
    combined_variance,
    film_gram,
    reconstruct_measured,
    unmix,
)
from filtercam.optics.reconstruct import ScanGeometry, phi_numpy, reconstruct  # noqa: E402


def _dense_mixing(kernel: np.ndarray, shape: tuple[int, int, int, int], qx: int, qy: int) -> np.ndarray:
    """M with E = M·I over all pixels of all heads, flattened (m, n, j, i): E_mn(w) = Σ A[l, k] I_{m+k, n+l}(w) at
    the world point w = (j + n·qy, i + m·qx); a head outside the grid or whose sensor misses w is dark."""
    nx, ny, rows, cols = shape
    half = kernel.shape[0] // 2
    mat = np.zeros((nx * ny * rows * cols,) * 2)
    index = np.arange(mat.shape[0]).reshape(shape)
    for m, n, j, i in np.ndindex(*shape):
        for dl, dk in np.ndindex(*kernel.shape):  # kernel[l + K, k + K]
            k, lo = dk - half, dl - half
            mm, nn, jj, ii = m + k, n + lo, j - lo * qy, i - k * qx
            if 0 <= mm < nx and 0 <= nn < ny and 0 <= jj < rows and 0 <= ii < cols:
                mat[index[m, n, j, i], index[mm, nn, jj, ii]] = kernel[dl, dk]
    return mat


def _dense_weights(basis: BasisName, shape: tuple[int, int, int, int], qx: int, qy: int) -> np.ndarray:
    """W with the exact reconstruction's samples (head grid, before 1/G) = W·I: the sample at head (m, n), pixel
    (j, i) is Σ Φ(k)Φ(l)·I_{m+k, n+l} at the same world point; a row needing an unseen pixel is NaN."""
    nx, ny, rows, cols = shape
    w = np.zeros((nx * ny * rows * cols,) * 2)
    index = np.arange(w.shape[0]).reshape(shape)
    shifts = (-2, -1, 0, 1, 2)
    for m, n, j, i in np.ndindex(*shape):
        for k, lo in itertools.product(shifts, shifts):
            weight = float(phi_numpy(basis, k) * phi_numpy(basis, lo))
            if weight == 0.0:
                continue
            mm, nn, jj, ii = m + k, n + lo, j - lo * qy, i - k * qx
            if 0 <= mm < nx and 0 <= nn < ny and 0 <= jj < rows and 0 <= ii < cols:
                w[index[m, n, j, i], index[mm, nn, jj, ii]] = weight
            else:
                w[index[m, n, j, i]] = np.nan
                break
    return w


@pytest.mark.parametrize("basis", ["hat", "bspline3"])
def test_combined_variance_is_the_squared_dense_inverse_applied_to_the_variance(basis: BasisName) -> None:
    """On a small scan the whole mixing E = M·I is a dense matrix: the unmixed images are M⁻¹E and the
    reconstruction's samples W·M⁻¹E, so their variance is (W·M⁻¹)∘²·var E — for an interpolating basis (W = 1) the
    squared inverse itself; for the cubic B-spline W couples neighbouring heads and the covariance of their unmixed
    images counts."""
    rng = np.random.default_rng(11)
    qx, qy = 2, 3
    geom = ScanGeometry(h=H, d=D, pitch_x=H / qx, pitch_y=H / qy)
    shape = (4, 3, 8, 6)
    kernel = np.eye(1, 25, 12).reshape(5, 5) + 0.08 * rng.standard_normal((5, 5))
    gram = GramKernel(kernel, 2, basis)
    inverse = np.linalg.inv(_dense_mixing(kernel, shape, qx, qy))
    images = rng.uniform(0.0, 1.0, size=shape)
    variance = rng.uniform(0.1, 2.0, size=shape)
    np.testing.assert_allclose(unmix(images, geom, gram).ravel(), inverse @ images.ravel(), rtol=1e-10, atol=1e-12)
    got = combined_variance(variance, geom, gram)
    expected = ((_dense_weights(basis, shape, qx, qy) @ inverse) ** 2 @ variance.ravel()).reshape(shape)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
    seen = ~np.isnan(expected)
    assert seen.sum() >= 8
    np.testing.assert_allclose(got[seen], expected[seen], rtol=1e-10)
    marginal = (inverse**2 @ variance.ravel()).reshape(shape)  # each unmixed image's own variance
    if basis == "hat":
        np.testing.assert_allclose(got, marginal, rtol=1e-10)
        assert np.max(np.abs(got / variance - 1.0)) > 0.1  # the correction changes the variance visibly here
    else:
        w = phi_numpy(basis, np.array([-1.0, 0.0, 1.0]))
        without_covariance = sum(float(a * b) ** 2 * np.roll(marginal, (-k, -lo, lo * qy, k * qx), (0, 1, 2, 3))
                                 for k, a in zip((-1, 0, 1), w) for lo, b in zip((-1, 0, 1), w))  # no wrap where seen
        print(f"{basis}: without the covariance the variance is off by up to "
              f"{np.max(np.abs(without_covariance[seen] / got[seen] - 1.0)):.1%}")
        assert np.max(np.abs(without_covariance[seen] / got[seen] - 1.0)) > 0.01  # the covariance matters


REALISATIONS = 400


@functools.cache
def _misprinted_scan() -> tuple[Film, ScanGeometry, np.ndarray, np.ndarray]:
    """A 5 × 5 scan (8 × 8 pixels, h/pitch = 2) of the textured panel through a severity-3 misprinted film: the film,
    the geometry, the noise-free images and an uneven per-pixel variance (shot and read noise, as a real scan's)."""
    df = resolve_dual("hat", "compact", 3.5)
    ms = masks.design_masks(df.phi, df.support, basis="hat", dual=df.label, spacing_mm=H, pixel_mm=H / 4,
                            split="posneg", breakpoints=df.breakpoints)
    rng = np.random.default_rng(2027)
    film = truncated(printed_filter(ms, [PrintDefects.random(rng, 3.0) for _ in ms.passes]), 1e-3)
    geom = ScanGeometry(h=H, d=D, pitch_x=0.5, pitch_y=0.5, x0=-2.0, y0=-2.0)
    clean = simulate_scan(_panel(), ImperfectHead(film), geom, 5, 5, forward.Sensor(8, 8, 0.5), order=1, rtol=1e-3)
    variance = 1e-6 + 4e-4 * np.abs(clean) * rng.uniform(0.2, 3.0, size=clean.shape)
    return film, geom, clean, variance


@pytest.mark.parametrize("basis", ["hat", "bspline3"])
def test_propagated_variance_matches_seeded_noise_on_a_misprinted_head(basis: BasisName) -> None:
    """The simulator's head with a severity-3 misprint (Gram defect 0.17), images with noise of a known per-pixel
    variance: over REALISATIONS seeded draws the empirical variance of every light-field sample matches the
    propagated one, and one draw's normalised residuals (L − L₀)/σ are standard (L₀: the corrected reconstruction
    of the noise-free images — the reconstruction's discretisation bias, §2.3, is no noise). The cubic B-spline
    (the same film's Gram kernel against it) checks the covariance through the reconstruction's weights against the
    C reconstruction's own weights and undetermined samples."""
    film, geom, clean, variance = _misprinted_scan()
    rng = np.random.default_rng(7)
    gram = film_gram(film, basis)
    lf = reconstruct_measured(clean, geom, gram, variance=variance)
    assert lf.variance is not None
    mean, sigma2 = lf.values.astype(np.float64), lf.variance.astype(np.float64)
    seen = np.isfinite(mean)
    assert np.array_equal(seen, np.isfinite(sigma2)) and np.all(sigma2[seen] > 0)
    count = int(seen.sum())
    assert count >= 144  # bspline3: the 3 × 3 interior heads' 4 × 4 central pixels
    draws = np.stack([reconstruct_measured(clean + np.sqrt(variance) * rng.standard_normal(clean.shape), geom,
                                           gram).values[seen] for _ in range(REALISATIONS)])
    empirical = np.var(draws, axis=0, ddof=1)
    ratio = empirical / sigma2[seen]
    identity = GramKernel(np.eye(1, gram.kernel.size, gram.kernel.size // 2).reshape(gram.kernel.shape), gram.half,
                          basis)
    uncorrected = reconstruct_measured(clean, geom, identity, variance=variance).variance  # var E, not through A⁻¹
    assert uncorrected is not None
    naive = empirical / uncorrected.astype(np.float64)[seen]
    marginal = combined_variance(variance, geom, GramKernel(gram.kernel, gram.half, "hat"))  # hat: W = 1, var I
    without_covariance = reconstruct(unmix(clean, geom, gram), geom, basis=basis, variance=marginal).variance
    assert without_covariance is not None
    dropped = empirical / without_covariance.astype(np.float64)[seen]
    z = (draws[0] - mean[seen]) / np.sqrt(sigma2[seen])
    spread = math.sqrt(2.0 / (REALISATIONS - 1))  # the standard deviation of one sample's variance ratio
    print(f"{basis}: Gram defect {gram.defect:.3f}; {count} samples, {REALISATIONS} draws: empirical/propagated "
          f"variance mean {ratio.mean():.4f}, range [{ratio.min():.3f}, {ratio.max():.3f}] (one sample's sd "
          f"{spread:.3f}); without the correction's propagation {naive.mean():.4f}, without the covariance "
          f"{dropped.mean():.4f}; one draw's (L − L₀)/σ mean "
          f"{z.mean():+.4f}, variance {z.var():.4f}")
    # bounds: 8 sd of the mean of `count` independent ratios (neighbouring samples share recorded pixels, so fewer
    # are independent); each sample within 6 sd of χ²'s spread; one draw's z: 4 sd of mean and variance
    assert ratio.mean() == pytest.approx(1.0, abs=8.0 * spread / math.sqrt(count))
    assert np.all(np.abs(ratio - 1.0) < 6.0 * spread)
    assert abs(naive.mean() - 1.0) > 0.1  # the test tells the propagation through A⁻¹ from none
    if basis == "bspline3":  # and the full W·A⁻¹ from the unmixed images' variance alone
        assert abs(dropped.mean() - 1.0) > 0.1
    else:
        np.testing.assert_allclose(dropped, ratio, rtol=1e-5)
    assert abs(z.mean()) < 4.0 / math.sqrt(count)
    assert z.var() == pytest.approx(1.0, abs=4.0 * math.sqrt(2.0 / count))


def test_a_variance_the_formula_does_not_cover_is_refused() -> None:
    geom = ScanGeometry(h=H, d=D, pitch_x=H / 2, pitch_y=H / 2)
    gram = GramKernel(np.eye(1, 9, 4).reshape(3, 3), 1, "hat")
    images = np.ones((3, 3, 4, 4))
    with pytest.raises(InputError, match="differs from images shape"):
        reconstruct_measured(images, geom, gram, variance=np.ones((3, 3, 4, 5)))
    with pytest.raises(InputError, match="head grid, the box sensor basis"):
        reconstruct_measured(images, geom, gram, variance=images, edge="zero")
    assert reconstruct_measured(images, geom, gram, edge="zero").variance is None
