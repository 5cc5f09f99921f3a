# SPDX-License-Identifier: MIT
"""The planner's tolerance sensitivity (filtercam.optics.sensitivity) against the simulator's perturbed heads,
and `filtercam plan --tol-*` — docs/calibration.md §7."""
from __future__ import annotations

import functools
import json

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from click.testing import CliRunner  # noqa: E402

from filtercam.cli.plan import plan  # noqa: E402
from filtercam.optics.imperfect import Film, ImperfectHead, PrintDefects, simulate_scan  # noqa: E402
from filtercam.optics.reconstruct import reconstruct  # noqa: E402
from filtercam.optics.sensitivity import (  # noqa: E402
    COMBINED,
    ReferenceScene,
    Tolerances,
    d_error,
    film_error,
    ideal_images,
    perturbed_film,
    predict,
    reference_scene,
    tolerance_defects,
)

TOLERANCES = Tolerances(d_mm=0.1, offset_mm=0.02, rotation_rad=2e-3, transmission=0.03)
FACTOR = 1.5  # prediction / simulation must lie within [1/FACTOR, FACTOR]


@functools.cache
def _scene() -> ReferenceScene:
    return reference_scene("hat", "compact", (-1.75, 1.75), 1.0, 20.0)


def _render(scene: ReferenceScene, head: ImperfectHead) -> np.ndarray:
    n = scene.heads
    return simulate_scan(scene.source, head, scene.geometry, n, n, scene.sensor, order=1, rtol=1e-3)


def _lf(scene: ReferenceScene, images: np.ndarray) -> np.ndarray:
    return np.asarray(reconstruct(images, scene.geometry, basis=scene.basis).values, dtype=np.float64)


@pytest.mark.integration
def test_prediction_agrees_with_simulated_perturbed_heads() -> None:
    """Each tolerance alone: the head rendered by the simulator with it, reconstructed with the ideal assumptions
    (designed film, designed d), against the ideal head's reconstruction. A film tolerance is rendered as the scan
    of the film difference (the images are linear in the film: the same difference, without cancellation)."""
    scene = _scene()
    predicted = {p.parameter: p.relative_error for p in predict(scene, TOLERANCES) if p.parameter not in COMBINED}
    ideal = _lf(scene, _render(scene, ImperfectHead(scene.film)))
    assert TOLERANCES.d_mm is not None
    wrong_d = _lf(scene, _render(scene, ImperfectHead(scene.film, d=scene.geometry.d + TOLERANCES.d_mm)))
    simulated = {"distance d": scene.relative(wrong_d - ideal)}
    for name, _, _, defects in tolerance_defects(TOLERANCES):
        film = perturbed_film(scene, defects)
        difference = Film(film.filter2d - scene.film.filter2d, film.pixel_mm, film.spacing_mm)
        simulated[name] = scene.relative(_lf(scene, _render(scene, ImperfectHead(difference))))
    for name, value in predicted.items():
        print(f"{name}: predicted {value:.3e}, simulated {simulated[name]:.3e}, ratio {value / simulated[name]:.3f}")
    for name, value in predicted.items():
        assert 1.0 / FACTOR <= value / simulated[name] <= FACTOR, name


@pytest.mark.integration
def test_combined_prediction_agrees_with_a_head_perturbed_in_everything_at_once() -> None:
    """All four tolerances at once, each at +its value (d, offset along +x, rotation, dot gain): the simulated head's
    error against the first-order sum of the single fields (docs/calibration.md §7.5), which lies between the
    quadrature figure's neighbourhood and the worst case that predict() reports."""
    scene = _scene()
    assert TOLERANCES.d_mm is not None and TOLERANCES.offset_mm is not None
    assert TOLERANCES.rotation_rad is not None and TOLERANCES.transmission is not None
    rows = {p.parameter: p.relative_error for p in predict(scene, TOLERANCES)}
    images = ideal_images(scene)
    films = (PrintDefects(shift_mm=(TOLERANCES.offset_mm, 0.0)), PrintDefects(rotation=TOLERANCES.rotation_rad),
             PrintDefects(dot_gain=TOLERANCES.transmission))
    single = [d_error(scene, TOLERANCES.d_mm)] + [film_error(scene, perturbed_film(scene, f), images) for f in films]
    first_order = scene.relative(sum(single))
    ideal = _lf(scene, _render(scene, ImperfectHead(scene.film)))
    everything = PrintDefects(shift_mm=(TOLERANCES.offset_mm, 0.0), rotation=TOLERANCES.rotation_rad,
                              dot_gain=TOLERANCES.transmission)
    head = ImperfectHead(perturbed_film(scene, everything), d=scene.geometry.d + TOLERANCES.d_mm)
    simulated = scene.relative(_lf(scene, _render(scene, head)) - ideal)
    print(f"all tolerances at once: simulated {simulated:.3e}, first-order sum {first_order:.3e} (ratio "
          f"{first_order / simulated:.3f}); predicted independent {rows['combined indep.']:.3e}, worst case "
          f"{rows['combined worst']:.3e}")
    assert 1.0 / FACTOR <= first_order / simulated <= FACTOR
    assert simulated <= FACTOR * rows["combined worst"]
    assert rows["combined indep."] <= rows["combined worst"]


def test_film_gram_defects_have_the_derived_moments() -> None:
    """§7.2: an offset δ is a Gram defect of zeroth moment 0 and first moment δ/h along x; a rotation's zeroth,
    first and mixed moments vanish; a dot gain's zeroth moment is the error of the film's integral."""
    from filtercam.optics.imperfect import PrintDefects
    from filtercam.optics.measured_filter import film_gram

    scene = _scene()
    kk = scene.gram.half
    k = np.arange(-kk, kk + 1, dtype=np.float64)

    def defect(defects: PrintDefects) -> np.ndarray:
        return np.asarray(film_gram(perturbed_film(scene, defects), "hat").kernel - scene.gram.kernel)

    shift = defect(PrintDefects(shift_mm=(0.01, 0.0)))  # within a film pixel: the resampling is linear in δ
    assert abs(shift.sum()) < 1e-3 * 0.01
    assert float((shift * k[None, :]).sum()) == pytest.approx(0.01, rel=0.02)
    assert abs(float((shift * k[:, None]).sum())) < 1e-3 * 0.01
    turned = defect(PrintDefects(rotation=2e-3))
    for moment in (np.ones_like(turned), k[None, :] + 0 * k[:, None], k[:, None] + 0 * k[None, :], np.outer(k, k)):
        assert abs(float((turned * moment).sum())) < 1e-3 * np.abs(turned).sum()
    gain = perturbed_film(scene, PrintDefects(dot_gain=0.03))
    integral_error = (gain.filter2d - scene.film.filter2d).sum() * (gain.pixel_mm / gain.spacing_mm) ** 2
    assert float(defect(PrintDefects(dot_gain=0.03)).sum()) == pytest.approx(integral_error, rel=1e-6)


PLAN = ["--sensor", "imx477", "--basis", "hat", "--support", "3.5", "--spacing", "1", "--distance", "20",
        "--source-size", "100x100", "--source-distance", "200"]


def test_plan_prints_the_sensitivity_and_is_unchanged_without_tolerances() -> None:
    runner = CliRunner()
    plain = runner.invoke(plan, PLAN)
    assert plain.exit_code == 0, plain.output
    assert "tolerances" not in plain.output
    tol = ["--tol-d", "0.1", "--tol-offset", "0.02", "--tol-rotation", "2", "--tol-transmission", "0.03"]
    told = runner.invoke(plan, [*PLAN, *tol])
    assert told.exit_code == 0, told.output
    assert told.output.startswith(plain.output)
    extra = told.output[len(plain.output):].splitlines()
    assert [line.split()[0] for line in extra[1:6]] == ["distance", "filter", "filter", "transm.", "transm."]
    got = json.loads(runner.invoke(plan, [*PLAN, *tol, "--json"]).output)["sensitivity"]
    expected = {p.parameter: p.relative_error for p in predict(_scene(), TOLERANCES)}
    assert {r["parameter"]: r["relative_error"] for r in got} == pytest.approx(expected, rel=1e-9)
    dominant = max((name for name in expected if name not in COMBINED), key=lambda name: expected[name])
    assert [line.split()[0] for line in extra[6:8]] == ["combined", "combined"]
    assert extra[-1] == f"  dominant: {dominant}"
    only_d = json.loads(runner.invoke(plan, [*PLAN, "--tol-d", "0.1", "--json"]).output)["sensitivity"]
    assert [r["parameter"] for r in only_d] == ["distance d"]
    assert only_d[0]["relative_error"] == pytest.approx(2 * 0.1 / 20, rel=0.15)  # §7.1: −2ε dominates here
