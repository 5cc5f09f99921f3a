# SPDX-License-Identifier: MIT
"""Section 3.4 error analysis against closed forms and brute-force extrema over the filter support."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from filtercam.errors import InputError
from filtercam.optics import error_analysis as ea
from filtercam.optics import figure3


def brute_force(s: float, t: float, width: float, d: float, support: ea.Support, n: int = 801) -> tuple[float, float]:
    """max and min of cos^4 over a dense sampling of the support (independent of the analytic extremes)."""
    u = np.linspace(-width / 2, width / 2, n)
    if support == "1d":
        rho = np.abs(s - u)
    else:
        xx, yy = np.meshgrid(u, u)
        if support == "disc":
            keep = xx**2 + yy**2 <= (width / 2) ** 2
            xx, yy = xx[keep], yy[keep]
        rho = np.hypot(s - xx, t - yy)
    g = (1 + (rho / d) ** 2) ** -2.0
    return float(g.max()), float(g.min())


@pytest.mark.parametrize("support", ["1d", "square", "disc"])
@pytest.mark.parametrize("s,t", [(0.0, 0.0), (3.0, 0.0), (12.0, 5.0), (40.0, -31.0), (-7.0, 2.0)])
def test_extremes_match_brute_force(support: ea.Support, s: float, t: float) -> None:
    b = ea.bounds_at_points(s, t, width=20.0, distance=25.0, support=support)
    gmax, gmin = brute_force(s, t if support != "1d" else 0.0, 20.0, 25.0, support)
    # the grid can only miss extremes by less than its spacing; analytic extremes bracket the sampled ones
    assert float(b.g_max) >= gmax - 1e-12 and float(b.g_min) <= gmin + 1e-12
    assert float(b.g_max) == pytest.approx(gmax, abs=2e-3)
    assert float(b.g_min) == pytest.approx(gmin, abs=2e-3)


@pytest.mark.parametrize("support", ["1d", "square", "disc"])
@pytest.mark.parametrize("ratio", [0.1, 0.02, 1.0, 3.0])
def test_closed_form_at_zero(support: ea.Support, ratio: float) -> None:
    d = 50.0
    w = ratio * d
    b = ea.bounds_at_angles(0.0, w, d, support)
    rho_far = w / np.sqrt(2) if support == "square" else w / 2
    expected = 1.0 - 1.0 / (1.0 + (rho_far / d) ** 2) ** 2
    assert float(b.absolute) == pytest.approx(expected, rel=1e-12)
    assert float(b.relative) == pytest.approx(expected, rel=1e-12)  # g(0) = 1
    assert ea.theta0_closed_form_at_zero(w, d, support) == pytest.approx(expected, rel=1e-12)


def test_first_order_small_filter() -> None:
    # ln g = -2 ln(1 + tan^2): E_r ~ (w/d) * 4 tan/(1 + tan^2) = 2 sin(2 theta0) w/d for w << d
    th = np.radians([10.0, 30.0, 45.0, 60.0])
    b = ea.bounds_at_angles(th, 0.01, 10.0, "1d")
    np.testing.assert_allclose(b.relative, 2 * np.sin(2 * th) * 1e-3, rtol=2e-3)


def test_only_ratio_matters() -> None:
    th = np.radians(np.linspace(0, 70, 15))
    a = ea.bounds_at_angles(th, 20.0, 1000.0)
    b = ea.bounds_at_angles(th, 2.0, 100.0)
    np.testing.assert_allclose(a.relative, b.relative, rtol=1e-12)
    np.testing.assert_allclose(a.absolute, b.absolute, rtol=1e-12)


@pytest.mark.parametrize("support", ["1d", "square", "disc"])
def test_monotone_in_width(support: ea.Support) -> None:
    th = np.radians(np.linspace(0, 75, 31))
    prev = np.zeros_like(th)
    for w in (1.0, 5.0, 10.0, 30.0, 60.0):
        er = ea.bounds_at_angles(th, w, 30.0, support).relative
        assert np.all(er > prev)
        prev = er


def test_relative_error_rises_to_45_deg_for_small_filters() -> None:
    th = np.radians(np.linspace(0, 45, 91))
    for w, d in ((50.0, 500.0), (20.0, 1000.0)):
        er = ea.bounds_at_angles(th, w, d).relative
        assert np.all(np.diff(er) > 0)


def test_square_is_never_better_than_1d_and_one_sided_is_at_most_er() -> None:
    th = np.radians(np.linspace(0, 80, 81))
    one = ea.bounds_at_angles(th, 10.0, 30.0, "1d")
    sq = ea.bounds_at_angles(th, 10.0, 30.0, "square")
    diag = ea.bounds_at_angles(th, 10.0, 30.0, "square", azimuth=np.pi / 4)
    assert np.all(sq.relative >= one.relative - 1e-15)
    assert np.all(diag.relative >= sq.relative - 1e-15)
    assert np.all(one.relative_one_sided <= one.relative)
    assert np.all(one.relative_one_sided >= 0.5 * one.relative - 1e-15)


def test_scenario3_explodes() -> None:
    s1, s3 = figure3.SCENARIOS[0], figure3.SCENARIOS[2]
    th = np.radians([5.0, 10.0, 20.0])
    e1 = ea.bounds_at_angles(th, s1.width, s1.distance).relative
    e3 = ea.bounds_at_angles(th, s3.width, s3.distance).relative
    assert np.all(e3 > 0.4)  # more than 40 % already at 5 degrees
    assert np.all(e3 > 5 * e1)
    assert figure3.max_relative_upto(s3, 45.0)[0] > 2.0


def test_paper_numbers_and_their_explanation() -> None:
    s1, s2 = figure3.SCENARIOS[0], figure3.SCENARIOS[1]
    # as defined (cos^4, full width) the maximum for theta0 <= 45 deg is twice the quoted value, at 45 deg
    er1, at1 = figure3.max_relative_upto(s1, 45.0)
    er2, at2 = figure3.max_relative_upto(s2, 45.0)
    assert er1 == pytest.approx(0.2002, abs=1e-4) and at1 == pytest.approx(45.0)
    assert er2 == pytest.approx(0.0400, abs=1e-4) and at2 == pytest.approx(45.0)
    # g = cos^2 reproduces the text: about 10 % and below 2 %
    c1, _ = figure3.max_relative_upto(s1, 45.0, power=2)
    c2, _ = figure3.max_relative_upto(s2, 45.0, power=2)
    assert c1 == pytest.approx(0.10, abs=1e-4) and c2 < 0.02


@pytest.mark.parametrize(
    "kwargs",
    [dict(width=0.0, distance=1.0), dict(width=1.0, distance=-2.0), dict(width=float("nan"), distance=1.0),
     dict(width=1.0, distance=1.0, support="hexagon")],
)
def test_bad_geometry_raises_input_error(kwargs: dict) -> None:
    with pytest.raises(InputError):
        ea.bounds_at_points(1.0, 0.0, **kwargs)


def test_bad_angle_raises_input_error() -> None:
    with pytest.raises(InputError):
        ea.bounds_at_angles(np.radians(95.0), 1.0, 1.0)


@pytest.mark.integration  # a whole command or a long sweep
def test_figure3_generation(tmp_path: Path) -> None:
    paths = figure3.generate(tmp_path / "fig")
    png = paths["png"].read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    with paths["csv"].open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(figure3.theta_grid_deg())
    row45 = next(r for r in rows if float(r["theta0_deg"]) == 45.0)
    assert float(row45["s1_1d_Er"]) == pytest.approx(0.20025, abs=1e-5)
    md = paths["md"].read_text()
    assert "| 45 |" in md and "Maximum relative error" in md
    assert not list((tmp_path / "fig").glob("*.tmp"))
