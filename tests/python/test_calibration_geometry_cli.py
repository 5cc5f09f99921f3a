# SPDX-License-Identifier: MIT
"""`filtercam calibrate geometry`: pinhole scans of a simulated imperfect head written as data sets
(filtercam-dataset/1), fitted into a geometry calibration file whose values match the injected truth
(docs/calibration.md §5.5)."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

pytest.importorskip("filtercam._core")

from calib_support import write_dataset  # noqa: E402
from scan_support import cli, plan_text  # noqa: E402

from filtercam import exr  # noqa: E402
from filtercam.cli.calibrate import calibrate  # noqa: E402
from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import masks  # noqa: E402
from filtercam.optics.calibration_io import FORMAT, geometry_record, load_geometry, write_calibration  # noqa: E402
from filtercam.optics.dual_filters import resolve_dual  # noqa: E402
from filtercam.optics.geometry_fit import (  # noqa: E402
    GEOMETRY_PARAMETERS,
    GeometryFit,
    HeadGeometry,
    Pinhole,
    simulate_pinhole_scan,
)
from filtercam.optics.imperfect import Film, Gantry  # noqa: E402
from filtercam.optics.reconstruct import ScanGeometry, reconstruct  # noqa: E402
from filtercam.scan import dataset, lightfield  # noqa: E402
from filtercam.scan.plan import parse  # noqa: E402
from filtercam.scan.sequencer import STEPS_PER_MM, Sequencer  # noqa: E402

H, D, PITCH = 1.0, 20.0, 0.15
TRUTH = HeadGeometry(d=20.25, pitch=0.1502, offset_x=0.02, offset_y=-0.015, rotation=2e-3,
                     gantry=Gantry(1.003, 0.998, 1.5e-3))
SOURCE = Pinhole(0.4, 0.6, 40.0)


def _film_file(tmp_path: Path) -> tuple[Film, Path]:
    """A filter calibration file holding the designed passes (the film the head carries in this test)."""
    df = resolve_dual("hat", "compact", 3.5)
    ms = masks.design_masks(df.phi, df.support, basis="hat", dual=df.label, spacing_mm=H, pixel_mm=H / 8,
                            split="posneg", breakpoints=df.breakpoints)
    path = tmp_path / "filter.json"
    path.write_text(json.dumps({"format": FORMAT, "kind": "filter", "pixel_mm": ms.pixel_mm, "spacing_mm": H,
                                "passes": [{"name": p.name, "sign": p.sign, "weight": p.weight,
                                            "transmission": p.transmission.tolist()} for p in ms.passes]}))
    return Film(ms.recombine(), ms.pixel_mm, H), path


def _write_dataset(folder: Path, images: np.ndarray, variance: np.ndarray) -> None:
    write_dataset(folder, images, variance, h=H, d=D, pitch=PITCH)


def _scans(tmp_path: Path, film: Film, dz: tuple[float, ...]) -> list[str]:
    scan = simulate_pinhole_scan(film, TRUTH, SOURCE, [1.0, 0.6][:len(dz)], H, dz, (3, 3, 24, 24), read_noise=0.01,
                                 gain=1e-3, rng=np.random.default_rng(4))  # pixels averaged as the CLI assumes
    args = []
    for k, offset in enumerate(dz):
        folder = tmp_path / f"pinhole-{k}"
        _write_dataset(folder, scan.images[k], scan.variance[k])
        args += ["--scan", f"{offset:g}={folder}"]
    return args


def test_calibrate_geometry_writes_the_fitted_geometry(tmp_path: Path) -> None:
    film, film_path = _film_file(tmp_path)
    out = tmp_path / "geometry.json"
    res = CliRunner().invoke(calibrate, ["geometry", *_scans(tmp_path, film, (0.0, 30.0)), "--film", str(film_path),
                                         "--source", "0.5,0.5,40", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    record = json.loads(out.read_text())
    assert record["format"] == FORMAT and record["kind"] == "geometry"
    assert json.loads(res.output)["id"] == record["id"]
    geometry, cal_id = load_geometry(out)
    assert cal_id == record["id"] and cal_id.startswith("sha256:")
    z = (geometry.vector() - TRUTH.vector()) / np.array([record["sigma"][n] for n in GEOMETRY_PARAMETERS])
    assert np.all(np.abs(z) < 4.0), dict(zip(GEOMETRY_PARAMETERS, z))
    assert np.allclose(np.sqrt(np.diag(record["covariance"])), list(record["sigma"].values()))
    edited = dict(record, geometry=dict(record["geometry"], d=21.0))
    out.write_text(json.dumps(edited))
    with pytest.raises(InputError, match="id does not match"):
        load_geometry(out)


def test_calibrate_geometry_refuses_one_height_and_leaves_no_file(tmp_path: Path) -> None:
    film, film_path = _film_file(tmp_path)
    out = tmp_path / "geometry.json"
    args = [*_scans(tmp_path, film, (0.0,)), "--film", str(film_path), "--source", "0.5,0.5,40", "--out", str(out)]
    res = CliRunner().invoke(calibrate, ["geometry", *args])
    assert isinstance(res.exception, InputError)
    assert "does not constrain d" in str(res.exception) and "second source height" in str(res.exception)
    assert not out.exists()
    proc = cli("calibrate", "geometry", "--scan", "x", "--film", film_path, "--source", "0,0,40", "--out", out)
    assert proc.returncode == 2 and "DZ=DIR" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def _geometry_file(path: Path, geometry: HeadGeometry) -> None:
    """A geometry calibration file for `geometry` (σ and covariance arbitrary: the scan and the reconstruction
    use the values)."""
    n = len(GEOMETRY_PARAMETERS) + 4
    fit = GeometryFit(geometry, {p: 1e-3 for p in GEOMETRY_PARAMETERS}, SOURCE, (1.0,), 1e-6 * np.eye(n),
                      (*GEOMETRY_PARAMETERS, "source_x", "source_y", "source_z", "intensity_0"), 100.0, 100, 5)
    write_calibration(geometry_record(fit, path.parent / "filter.json", [(0.0, path.parent / "pinhole")]), path)


def test_a_data_set_references_its_head_calibration_and_is_reconstructed_with_it(tmp_path: Path) -> None:
    """A scan planned with head_calibration: moves corrected for the measured gantry, the calibration's id in the
    manifest, and the reconstruction with the measured d, pitch and filter offset."""
    measured = HeadGeometry(d=20.3, pitch=0.15, offset_x=0.05, offset_y=-0.02,
                            gantry=Gantry(1.02, 0.98, 0.01))  # corrections of 40-60 µm at the grid's corners
    cal = tmp_path / "geometry.json"
    _geometry_file(cal, measured)
    folder = tmp_path / "scan"
    folder.mkdir()
    sp = parse(plan_text(extra=f'head_calibration = "{cal}"'))
    Sequencer(sp, folder).run()
    manifest = dataset.read_manifest(folder)
    assert manifest["calibration"]["head"] == {"file": str(cal), "id": load_geometry(cal)[1]}
    ox, oy = sp.scan.origin_mm
    for pos in manifest["positions"]:  # the simulated gantry reports where it was commanded to
        head_mm = exr.header(folder / pos["file"]).attr("filtercam:head_mm", "doublevector")
        cx, cy = measured.commanded(pos["x_mm"], pos["y_mm"])
        np.testing.assert_allclose(head_mm, [cx, cy], atol=0.5 / STEPS_PER_MM + 1e-9)  # to the nearest step
    lf = lightfield.reconstruct_dataset(folder, "exact")
    images, variance = lightfield.combined_images(folder, manifest)
    nominal = lightfield.geometry_of(manifest)
    direct = reconstruct(images, replace(nominal, d=20.3), basis="hat", variance=variance)
    np.testing.assert_array_equal(lf.values, direct.values)
    assert lf.d == 20.3
    np.testing.assert_allclose(lf.positions_x, direct.positions_x + 0.05)
    np.testing.assert_allclose(lf.directions_b, direct.directions_b + 0.02 / 20.3)
    with pytest.raises(InputError, match="cannot read the calibration file"):  # refused before anything moves
        parse(plan_text(extra=f'head_calibration = "{tmp_path / "missing.json"}"'))
    _geometry_file(cal, replace(measured, d=20.4))  # the file changed after the scan: refused, not used
    with pytest.raises(InputError, match="restore the file the scan used"):
        lightfield.reconstruct_dataset(folder, "exact")


def test_commanded_moves_put_the_real_head_on_the_nominal_grid() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        g = HeadGeometry(20.0, 0.15, gantry=Gantry(1 + 0.01 * rng.standard_normal(), 1 + 0.01 * rng.standard_normal(),
                                                   0.01 * rng.standard_normal()))
        x, y = rng.uniform(-10, 10, 2)
        cx, cy = g.commanded(float(x), float(y))
        real = g.gantry.position(ScanGeometry(h=1.0, d=20.0, pitch_x=0.15, pitch_y=0.15), cx, cy)  # type: ignore[arg-type]
        np.testing.assert_allclose(real, (x, y), atol=1e-12)
