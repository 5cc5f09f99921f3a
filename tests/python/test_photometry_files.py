# SPDX-License-Identifier: MIT
"""IES LM-63-2019, EULUMDAT and TM-25 files read back by independent readers: photompy (IES), pyldt from
eulumdat-py (EULUMDAT) and the tm25ray crate through a test-only Rust program (TM-25, AGPL: built here by cargo,
never linked into filtercam)."""
from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from photometry_support import led_lightfield  # noqa: E402

from filtercam.errors import InputError  # noqa: E402
from filtercam.photometry import eulumdat, farfield, lm63, tm25  # noqa: E402
from filtercam.photometry.formats import Provenance  # noqa: E402
from filtercam.photometry.lightfield import SampledLightField  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
EFFICACY = 683.0
SYMMETRIES = ("none", "c0-c180", "c90-c270", "quadrant", "rotational")


@pytest.fixture(scope="module")
def far() -> farfield.FarField:
    return farfield.far_field(led_lightfield(), c_step_deg=15.0, gamma_step_deg=2.5, efficacy=EFFICACY)


def test_ies_read_back_by_photompy(far: farfield.FarField, tmp_path: Path) -> None:
    ies = pytest.importorskip("photompy.ies")
    for sym in SYMMETRIES:
        path = lm63.write_lm63(tmp_path / f"{sym}.ies", far, sym, Provenance(test_id="T-1", manufacturer="ACME"))
        f = ies.IESFile.read(path)
        assert str(f.header.version).endswith("LM-63-2019")
        assert f.header.keywords["TEST"] == "T-1" and f.header.keywords["MANUFAC"] == "ACME"
        assert f.header.lumens_per_lamp == -1 and f.header.photometric_type == 1 and f.header.units == 2
        keep, table, _ = farfield.symmetrise(far, sym)
        if sym == "c90-c270":  # written in full over 0–360
            rows = {round(float(c), 6): r for c, r in zip(keep, table)}
            keep = far.c_deg
            table = np.array([rows.get(round(float(c), 6), rows.get(round((180 - c) % 360, 6))) for c in keep])
        if sym in ("none", "c90-c270"):
            keep, table = np.append(keep, 360.0), np.vstack([table, table[:1]])
        np.testing.assert_allclose(f.photometry.thetas, far.gamma_deg)
        np.testing.assert_allclose(f.photometry.phis, keep)
        np.testing.assert_allclose(f.photometry.values, table, rtol=1e-5, atol=1e-9 * table.max())
        assert f.luminous_opening.width == pytest.approx(-far.luminous_size_mm / 1000, rel=1e-5)


def test_ldt_read_back_by_pyldt(far: farfield.FarField, tmp_path: Path) -> None:
    pyldt = pytest.importorskip("pyldt")
    for sym in SYMMETRIES:
        path = eulumdat.write_eulumdat(tmp_path / f"{sym}.ldt", far, sym)
        ldt = pyldt.LdtReader.read(str(path))
        h = ldt.header
        assert (h.isym, h.mc, h.ng, h.dc, h.dg) == (eulumdat.ISYM[sym], 24, len(far.gamma_deg), 15.0, 2.5)
        assert h.lamp_flux[0] == pytest.approx(far.flux, rel=1e-5)
        full = np.asarray(ldt.intensities) * far.flux / 1000.0  # cd/klm → cd
        keep, table, _ = farfield.symmetrise(far, sym)
        expected = {round(float(c), 6): row for c, row in zip(keep, table)}
        for k, c in enumerate(far.c_deg):
            mates = [c, -c, 180 - c, 180 + c] if sym == "quadrant" else {
                "none": [c], "c0-c180": [c, -c], "c90-c270": [c, 180 - c], "rotational": [0.0]}[sym]
            row = next(expected[round(m % 360.0, 6)] for m in mates if round(m % 360.0, 6) in expected)
            np.testing.assert_allclose(full[k], row, rtol=1e-5, atol=1e-6 * table.max())
        dr = np.asarray(h.direct_ratios)
        assert np.all(np.diff(dr) > 0) and 0 < dr[0] and dr[-1] < 1  # more of the light reaches wider rooms


def test_direct_ratios_match_a_monte_carlo_room(far: farfield.FarField) -> None:
    # a cos³ distribution on a fine grid; the room: luminaires spread evenly over the ceiling of a square room of
    # side 2kh, the share of their flux landing directly inside the floor square, drawn by Monte Carlo
    c, g = np.arange(0.0, 360.0, 5.0), np.linspace(0.0, 90.0, 181)
    cos3 = np.ones((c.size, 1)) * np.cos(np.radians(g))[None, :] ** 3
    ff = dataclasses.replace(far, c_deg=c, gamma_deg=g, intensity=cos3, sigma=None)
    rng = np.random.default_rng(3)
    n = 400_000
    mu = rng.random(n) ** 0.25  # cos γ with density ∝ cos³γ·sinγ
    t = np.sqrt(1 - mu**2) / mu
    phi = rng.random(n) * 2 * np.pi
    u, v = rng.random(n), rng.random(n)
    for k, dr in zip(eulumdat.ROOM_INDICES, eulumdat.direct_ratios(ff)):
        side = 2 * k  # in units of the height h
        x, y = u * side + t * np.cos(phi), v * side + t * np.sin(phi)
        mc = np.mean((x >= 0) & (x <= side) & (y >= 0) & (y <= side))
        assert dr == pytest.approx(mc, abs=4e-3), k


def test_radiometric_far_field_needs_an_efficacy(tmp_path: Path) -> None:
    ff = farfield.far_field(led_lightfield(), c_step_deg=90.0, gamma_step_deg=5.0)
    with pytest.raises(InputError, match="luminous-efficacy"):
        lm63.write_lm63(tmp_path / "x.ies", ff)
    with pytest.raises(InputError, match="luminous-efficacy"):
        eulumdat.write_eulumdat(tmp_path / "x.ldt", ff)
    assert list(tmp_path.iterdir()) == []


def _expected_bin_flux(lf: SampledLightField, edges_a: np.ndarray, edges_b: np.ndarray) -> np.ndarray:
    """Flux of the interpolant through each slope bin: ∫∫_bin J(a, b) cos⁴θ da db (fine midpoint rule)."""
    j = lf.dx * lf.dy * 1e-6 * lf.values.sum(axis=(0, 1), dtype=np.float64)
    n = 40
    out = np.zeros((len(edges_b) - 1, len(edges_a) - 1))
    for q in range(len(edges_b) - 1):
        b = edges_b[q] + (np.arange(n) + 0.5) / n * (edges_b[q + 1] - edges_b[q])
        for p in range(len(edges_a) - 1):
            a = edges_a[p] + (np.arange(n) + 0.5) / n * (edges_a[p + 1] - edges_a[p])
            A, B = np.meshgrid(a, b)
            fa = np.clip((A - lf.a0) / lf.da, 0, lf.shape[3] - 1)
            fb = np.clip((B - lf.b0) / lf.db, 0, lf.shape[2] - 1)
            i0 = np.minimum(fa.astype(int), lf.shape[3] - 2)
            j0 = np.minimum(fb.astype(int), lf.shape[2] - 2)
            ta, tb = fa - i0, fb - j0
            val = ((1 - ta) * (1 - tb) * j[j0, i0] + ta * (1 - tb) * j[j0, i0 + 1] + (1 - ta) * tb * j[j0 + 1, i0]
                   + ta * tb * j[j0 + 1, i0 + 1])
            cell = (a[1] - a[0]) * (b[1] - b[0])
            out[q, p] = float(np.sum(val / (1 + A**2 + B**2) ** 2) * cell)
    return out


def _tm25_reader(tmp_path: Path) -> Path:
    """Build the test-only tm25ray reader with cargo, or skip with the reason."""
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo is not installed: the TM-25 file cannot be checked with the tm25ray crate")
    target = Path(os.environ.get("FILTERCAM_CARGO_TARGET", ROOT / "build" / "tm25-reader"))
    run = subprocess.run([cargo, "build", "--release", "--quiet", "--manifest-path",
                          str(ROOT / "tests" / "photometry" / "tm25_reader" / "Cargo.toml"), "--target-dir",
                          str(target)], capture_output=True, text=True, timeout=900)
    if run.returncode != 0:
        pytest.skip(f"building the tm25ray reader failed (crate unavailable?): {run.stderr.strip()[-400:]}")
    return target / "release" / "tm25-reader"


def test_tm25_read_back_by_tm25ray_flux_and_far_field(tmp_path: Path) -> None:
    lf = led_lightfield()
    count = 400_000
    path, flux = tm25.export(tmp_path / "led.TM25RAY", lf, count, seed=7, measured=False)
    ours = tm25.read(path)
    assert ours.rays.shape == (count, 7) and not ours.photometric
    assert ours.total_flux == pytest.approx(flux, rel=1e-7)
    reader = _tm25_reader(tmp_path)
    run = subprocess.run([str(reader), str(path), str(tmp_path / "rays.f32")], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    header = json.loads(run.stdout)
    assert header["version"] == 2013 and header["n_rays"] == count and header["spectral_id"] == 0
    assert header["flags"] == [1, 1, 1, 0, 0, 0, 0, 0] and header["record_size"] == 28
    assert header["ray_start"] == tm25.RAYS_OFFSET and header["creation_method"] == tm25.CREATION_SIMULATION
    assert header["radiant_flux_w"] == pytest.approx(flux, rel=1e-6)
    assert header["ray_flux_sum"] == pytest.approx(flux, rel=1e-6)  # flux conserved
    rays = np.fromfile(tmp_path / "rays.f32", dtype="<f4").reshape(count, 7)
    np.testing.assert_array_equal(rays, ours.rays)
    assert np.allclose(np.linalg.norm(rays[:, 3:6], axis=1), 1.0, atol=1e-6)
    assert np.all(rays[:, 5] < 0) and np.all(rays[:, 2] == 0.0)
    # far field of the rays: flux per slope bin against the light field's own, within Monte-Carlo error
    a, b = -rays[:, 3] / rays[:, 5], -rays[:, 4] / rays[:, 5]
    a_lo, a_hi, b_lo, b_hi = lf.slope_box()
    edges_a, edges_b = np.linspace(a_lo, a_hi, 9), np.linspace(b_lo, b_hi, 9)
    counts, _, _ = np.histogram2d(b, a, bins=[edges_b, edges_a])
    expected = _expected_bin_flux(lf, edges_a, edges_b) / flux * count
    assert expected.sum() == pytest.approx(count, rel=2e-3)  # the bins cover the measured directions
    z = (counts - expected) / np.sqrt(expected)
    assert np.max(np.abs(z)) < 5.0
    assert float(np.mean(z**2)) < 2.0  # χ²/bin of a correct sampler is 1 ± 0.25 here
    # positions: the rays cross S where the light field says the flux does
    x_mean = float(np.sum(rays[:, 0] * rays[:, 6]) / np.sum(rays[:, 6]))
    assert abs(x_mean) < 5 * float(np.std(rays[:, 0])) / math.sqrt(count) + 1e-3


def test_tm25_bad_requests_leave_no_file(tmp_path: Path) -> None:
    lf = led_lightfield()
    with pytest.raises(InputError, match="at least 1"):
        tm25.export(tmp_path / "zero.TM25RAY", lf, 0)
    dark = SampledLightField(np.zeros((2, 2, 2, 2), np.float32), None, 0, 0, 1, 1, 0, 0, 0.1, 0.1)
    with pytest.raises(InputError, match="positive flux"):
        tm25.export(tmp_path / "dark.TM25RAY", dark, 10)
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "junk.TM25RAY").write_bytes(b"TM25" + bytes(100))
    with pytest.raises(InputError, match="TM-25"):
        tm25.read(tmp_path / "junk.TM25RAY")
