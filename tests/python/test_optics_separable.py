# SPDX-License-Identifier: MIT
"""The separable forward model and ground truth (filtercam.optics.separable, the default route of panels and
rectangles parallel to S) against the exact per-pixel C model (image_tol = 0, order 8): textures nearest and
linear, dual and transmission filters, pixel centres, pixel averages, both ground-truth modes, sums, bad input."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import bases, forward, separable  # noqa: E402

HEAD = forward.Head(h=2.0, d=20.0, x=0.3, y=0.1)
SENSOR = forward.Sensor(14, 11, 0.3, 0.25)  # pixels wider than the shadow-line spacing: kinks inside pixels


def sources() -> list[forward.Source]:
    rng = np.random.default_rng(1)
    stripes = np.tile(0.5 + 0.5 * np.sign(np.sin(np.arange(16) * 2 * np.pi / 3.0)), (2, 1))
    return [forward.TexturedPanel(forward.Pose((0.3, -0.2, 60.0)), 10.0, 6.0, stripes, scale=200.0),
            forward.TexturedPanel(forward.Pose((0.3, -0.2, 40.0)), 8.0, 6.0, rng.uniform(0, 1, (3, 4)), scale=50.0,
                                  interp="linear"),
            forward.LambertianRect(forward.Pose((0.5, 0.2, 30.0)), 3.0, 2.0, 500.0)]


def filters() -> list[forward.Filter]:
    dual, _ = bases.dual("hat", kind="compact", half_width=2.0, degree=1, refine=2)
    return [forward.Filter.dual(dual), forward.Filter.transmission(bases.basis("box"))]


def close(fast: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(fast - ref).max() / np.abs(ref).max())


@pytest.mark.parametrize("pixel", ["centre", "average"])
def test_irradiance_matches_exact_model(pixel: str) -> None:
    for src in sources():
        for flt in filters():
            assert separable.supported(src, flt)
            fast = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel)  # type: ignore[arg-type]
            ref = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, order=8, image_tol=0.0)  # type: ignore[arg-type]
            assert close(fast, ref) <= 1e-12


@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_ground_truth_matches_independent_route(mode: str) -> None:
    for src in sources()[::2]:
        flt = filters()[0]
        fast = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode)  # type: ignore[arg-type]
        ref = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode, order=8, image_tol=0.0)  # type: ignore[arg-type]
        assert close(fast, ref) <= 1e-9


def test_sum_splits_between_routes() -> None:
    panel, _, rect = sources()
    tilted = forward.LambertianRect(forward.Pose((0.0, 0.0, 30.0), (0.1, 0.0, -1.0)), 3.0, 2.0, 500.0)
    assert not separable.supported(tilted, filters()[0])
    flt = filters()[0]
    scene = panel + 0.5 * rect - 0.25 * tilted
    fast = forward.irradiance(scene, HEAD, flt, SENSOR, pixel="average")
    ref = forward.irradiance(scene, HEAD, flt, SENSOR, pixel="average", order=8, image_tol=0.0)
    assert close(fast, ref) <= 1e-5  # the tilted part goes through the interpolated C route (image_tol 1e-5)


def test_bad_input_is_refused_as_by_the_c_model() -> None:
    panel = sources()[0]
    with pytest.raises(InputError):
        forward.irradiance(panel, HEAD, forward.Filter.transmission(bases.basis("box"), kappa=2.0), SENSOR)
    with pytest.raises(InputError):
        forward.irradiance(panel, forward.Head(h=2.0, d=-1.0), filters()[0], SENSOR)


def round_sources() -> list[forward.Source]:
    return [forward.LED.from_flux(forward.Pose((2.0, -1.0, 55.0)), radius=0.5, exponent=3.0, flux_w=0.05),
            forward.LED(forward.Pose((0.2, 0.4, 30.0)), 1.5, 5.0, 0.5),
            forward.LambertianDisk(forward.Pose((-0.5, 0.3, 40.0)), 3.0, 1000.0)]


@pytest.mark.parametrize("pixel", ["centre", "average"])
def test_disks_and_leds_match_exact_model(pixel: str) -> None:
    flt = filters()[0]
    for src in round_sources():
        assert separable.supported(src, flt)
        fast = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, sub_order=2)  # type: ignore[arg-type]
        ref = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, sub_order=2, order=8,  # type: ignore[arg-type]
                                 image_tol=0.0)
        assert close(fast, ref) <= 1e-4  # the fixed quadrature across the disk (docs/forward-model.md §8)


@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_disk_ground_truth_matches_independent_route(mode: str) -> None:
    flt = filters()[0]
    for src in round_sources()[:2]:
        fast = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode)  # type: ignore[arg-type]
        ref = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode, order=8, image_tol=0.0)  # type: ignore[arg-type]
        assert close(fast, ref) <= 1e-4


def test_discontinuous_filters_keep_disks_on_the_exact_route() -> None:
    box = filters()[1]
    assert not separable.supported(round_sources()[2], box)
    tilted = forward.LED(forward.Pose((0.2, 0.4, 30.0), (0.1, 0.0, -1.0)), 1.5, 5.0, 0.5)
    assert not separable.supported(tilted, filters()[0])
