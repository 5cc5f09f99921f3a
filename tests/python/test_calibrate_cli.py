# SPDX-License-Identifier: MIT
"""`filtercam calibrate filter`: masks exported by `filters design`, scanned on a simulated flatbed, measured into
a calibration file whose film and defects match the injected truth (docs/calibration.md §3, §4)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

pytest.importorskip("filtercam._core")

from filtercam.cli.calibrate import calibrate  # noqa: E402
from filtercam.cli.filters import filters  # noqa: E402
from filtercam.errors import InputError  # noqa: E402
from filtercam.optics.calibration_io import load_film, read_transmission_png  # noqa: E402
from filtercam.optics.filter_scan import Placement, simulate_flatbed  # noqa: E402
from filtercam.optics.imperfect import PrintDefects, print_pass  # noqa: E402
from filtercam.optics.measured_filter import film_gram  # noqa: E402

DPI = 1200.0


def _design(tmp_path: Path) -> tuple[Path, dict]:
    res = CliRunner().invoke(filters, ["design", "--basis", "hat", "--dual", "compact", "--support", "3.5",
                                       "--spacing-mm", "1", "--pixel-um", "125", "--split", "posneg",
                                       "--out", str(tmp_path / "masks"), "--json"])
    assert res.exit_code == 0, res.output
    manifest = next((tmp_path / "masks").glob("*.json"))
    return manifest, json.loads(manifest.read_text())


def test_calibrate_filter_measures_every_pass(tmp_path: Path) -> None:
    manifest, masks = _design(tmp_path)
    rng = np.random.default_rng(9)
    truth, args = {}, []
    for k, p in enumerate(masks["passes"]):
        design = read_transmission_png(manifest.parent / p["files"]["png"])
        truth[p["name"]] = print_pass(design, masks["pixel_mm"], PrintDefects.random(rng, 2.0))
        scan = simulate_flatbed(truth[p["name"]], masks["pixel_mm"], DPI, Placement((11.6 + k, 11.5), 0.01 * k),
                                (1100, 1150), 0.01, rng)
        path = tmp_path / f"scan-{p['name']}.tiff"  # flat-fielded float scan: noise not clipped at 0
        Image.fromarray(scan.astype(np.float32)).save(path)
        args += ["--scan", f"{p['name']}={path}"]
    out = tmp_path / "calib.json"
    res = CliRunner().invoke(calibrate, ["filter", str(manifest), *args, "--dpi", str(DPI), "--out", str(out),
                                         "--json"])
    assert res.exit_code == 0, res.output
    record = json.loads(out.read_text())
    assert record["format"] == "filtercam-calibration/1" and record["kind"] == "filter"
    for p in record["passes"]:
        got, sigma = np.asarray(p["transmission"]), np.asarray(p["sigma"])
        z = (got - truth[p["name"]]) / sigma
        assert abs(z.mean()) < 0.15 and 0.6 < z.var() < 1.5
    film = load_film(out)
    true_film = sum(p["sign"] * p["weight"] * truth[p["name"]] for p in masks["passes"])
    np.testing.assert_allclose(film.filter2d, true_film, atol=0.05 * np.abs(true_film).max())
    true_defect = film_gram(type(film)(true_film, film.pixel_mm, film.spacing_mm), "hat").defect
    assert record["biorth_defect"] == pytest.approx(true_defect, rel=0.05)
    assert json.loads(res.output)["biorth_defect"] == record["biorth_defect"]


def test_calibrate_filter_refuses_missing_pass_and_leaves_no_file(tmp_path: Path) -> None:
    manifest, masks = _design(tmp_path)
    out = tmp_path / "calib.json"
    first = masks["passes"][0]["name"]
    res = CliRunner().invoke(calibrate, ["filter", str(manifest), "--scan", f"{first}=x.png", "--dpi", "1200",
                                         "--out", str(out)])
    assert isinstance(res.exception, InputError) and "no scan given for negative" in str(res.exception)
    res = CliRunner().invoke(calibrate, ["filter", str(manifest), "--scan", "nonsense", "--dpi", "1200",
                                         "--out", str(out)])
    assert isinstance(res.exception, InputError) and "PASS=FILE" in str(res.exception)
    assert not out.exists()
