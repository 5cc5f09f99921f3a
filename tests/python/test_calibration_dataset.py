# SPDX-License-Identifier: MIT
"""The filter calibration in the data-set path (docs/calibration.md §4, §5.5, §5.8): `calibrate filter` (flatbed or
through the head) writes a versioned file, a plan's head_calibration names it, the manifest records its id and
`filtercam reconstruct DIR` applies its Gram correction (with the film's measured rotation); stale or mismatched
files are refused."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

pytest.importorskip("filtercam._core")

from calib_support import write_dataset, write_passes  # noqa: E402
from scan_support import cli, plan_text  # noqa: E402

from filtercam import exr  # noqa: E402
from filtercam.cli.calibrate import calibrate  # noqa: E402
from filtercam.cli.filters import filters  # noqa: E402
from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import masks  # noqa: E402
from filtercam.optics.calibration_io import load_head, read_transmission_png  # noqa: E402
from filtercam.optics.dual_filters import resolve_dual  # noqa: E402
from filtercam.optics.filter_scan import Placement, simulate_flatbed  # noqa: E402
from filtercam.optics.imperfect import Film, PrintDefects, design_film, print_pass, printed_filter  # noqa: E402
from filtercam.optics.measured_filter import film_gram, rotated_gram  # noqa: E402
from filtercam.scan import dataset  # noqa: E402
from filtercam.scan.plan import parse  # noqa: E402
from filtercam.scan.sequencer import Sequencer  # noqa: E402

DPI = 1200.0


def _design(folder: Path, support: float, spacing: float, pixel_um: float) -> tuple[Path, dict]:
    res = CliRunner().invoke(filters, ["design", "--basis", "hat", "--dual", "compact", "--support", f"{support:g}",
                                       "--spacing-mm", f"{spacing:g}", "--pixel-um", f"{pixel_um:g}", "--split",
                                       "posneg", "--out", str(folder), "--json"])
    assert res.exit_code == 0, res.output
    manifest = next(folder.glob("*.json"))
    return manifest, json.loads(manifest.read_text())


def _flatbed_args(tmp_path: Path, printed: dict[str, np.ndarray], pixel_mm: float,
                  rng: np.random.Generator) -> list[str]:
    """Simulated flat-fielded float TIFF scans of the printed passes and the `--scan` options naming them."""
    args = []
    for k, (name, t) in enumerate(printed.items()):
        page_mm = t.shape[0] * pixel_mm + 22.0  # the film, its corner marks 6 mm outside it, a margin
        size = int(page_mm / 25.4 * DPI)
        page = simulate_flatbed(t, pixel_mm, DPI, Placement((0.5 * page_mm + 0.3 * k,) * 2, 0.01 * k),
                                (size, size), 0.01, rng)
        path = tmp_path / f"flatbed-{name}.tiff"
        Image.fromarray(page.astype(np.float32)).save(path)
        args += ["--scan", f"{name}={path}"]
    return args


def _calibrate(*args: str) -> dict:
    res = CliRunner().invoke(calibrate, [*args, "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    return json.loads(res.output)


# --- the film's rotation: its Gram kernel --------------------------------------------------------------------------

def test_rotated_gram_is_exact_unrotated_and_matches_the_simulators_rotated_film() -> None:
    """rotated_gram(film, 0) is gram_kernel; at a rotation it converges with the quadrature and agrees with the
    Gram kernel of the simulator's rotated film (a finely resampled print) far better than the unrotated one."""
    df = resolve_dual("hat", "compact", 3.5)
    ms = masks.design_masks(df.phi, df.support, basis="hat", dual=df.label, spacing_mm=1.0, pixel_mm=1 / 16,
                            split="posneg", breakpoints=df.breakpoints)
    film = design_film(ms)
    exact = film_gram(film, "hat")
    np.testing.assert_array_equal(rotated_gram(film, 0.0, "hat").kernel, exact.kernel)
    tiny = rotated_gram(film, 1e-12, "hat")  # the quadrature itself, at a rotation it cannot see
    c, h = tiny.half, exact.half
    np.testing.assert_allclose(tiny.kernel[c - h:c + h + 1, c - h:c + h + 1], exact.kernel, atol=1e-12)
    alpha = 0.03
    coarse, fine = rotated_gram(film, alpha, "hat"), rotated_gram(film, alpha, "hat", subdivisions=8)
    np.testing.assert_allclose(coarse.kernel, fine.kernel, atol=1e-6)
    simulated = film_gram(printed_filter(ms, [PrintDefects(rotation=alpha)] * len(ms.passes)), "hat")
    k, c = simulated.half, fine.half  # the rotated film reaches further: its kernel may be wider
    outside = np.ones(fine.kernel.shape, dtype=bool)
    outside[c - k:c + k + 1, c - k:c + k + 1] = False
    assert np.abs(fine.kernel[outside]).max(initial=0.0) < 1e-12
    crop = fine.kernel[c - k:c + k + 1, c - k:c + k + 1]
    ideal = np.zeros_like(crop)
    ideal[k - h:k + h + 1, k - h:k + h + 1] = exact.kernel

    def anti(a: np.ndarray) -> np.ndarray:  # a rotation's first-order Gram defect is antisymmetric (k ↔ l)
        return np.asarray(0.5 * (a - a.T))

    mirrored = rotated_gram(film, -alpha, "hat", subdivisions=8)
    wrong = mirrored.kernel[c - k:c + k + 1, c - k:c + k + 1]
    corrected = np.abs(anti(crop) - anti(simulated.kernel)).max()
    print(f"antisymmetric Gram defect of the simulator's film rotated by {alpha} rad: "
          f"{np.abs(anti(simulated.kernel)).max():.2e}; rotated_gram off by {corrected:.2e} (the opposite rotation "
          f"{np.abs(anti(wrong) - anti(simulated.kernel)).max():.2e}); symmetric part: the simulator's resampling "
          f"blur {np.abs(simulated.kernel - ideal).max():.2e}, rotated_gram {np.abs(crop - ideal).max():.2e}")
    assert np.abs(anti(ideal)).max() < 1e-15  # the designed film is symmetric: no antisymmetric defect
    assert corrected < 0.15 * np.abs(anti(simulated.kernel)).max()
    assert np.abs(anti(wrong) - anti(simulated.kernel)).max() > 1.5 * np.abs(anti(simulated.kernel)).max()


# --- bad input ------------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def demo_filter_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A flatbed filter calibration of the demo plan's film (hat, compact dual on [-2, 2], h = 2 mm), designed."""
    tmp = tmp_path_factory.mktemp("demo-film")
    manifest, spec = _design(tmp / "masks", 4.0, 2.0, 250.0)
    printed = {p["name"]: read_transmission_png(manifest.parent / p["files"]["png"]) for p in spec["passes"]}
    out = tmp / "head-filter.json"
    _calibrate("filter", str(manifest), *_flatbed_args(tmp, printed, spec["pixel_mm"],
                                                        np.random.default_rng(3)), "--dpi", str(DPI), "--out", str(out))
    return out


def test_a_plan_names_a_filter_calibration_and_the_manifest_records_its_id(tmp_path: Path,
                                                                           demo_filter_file: Path) -> None:
    cal = load_head(demo_filter_file)
    assert cal.geometry is None and cal.film is not None and cal.id.startswith("sha256:")
    folder = tmp_path / "scan"
    sp = parse(plan_text(pitch=250, extra=f'head_calibration = "{demo_filter_file}"'))  # h = 8 pixels
    Sequencer(sp, folder).run()
    manifest = dataset.read_manifest(folder)
    assert manifest["calibration"]["head"] == {"file": str(demo_filter_file), "id": cal.id}
    assert cli("reconstruct", folder, "--mode", "approx").returncode == 2  # the Gram correction is exact-mode
    proc = cli("reconstruct", folder)
    assert proc.returncode == 0, proc.stderr
    header = exr.header(folder / "lightfield_exact.exr")
    assert list(header.channels) == ["L", "var"]  # the variance through the Gram correction (docs §2.4)
    values, variance = exr.read(folder / "lightfield_exact.exr", [("L", "float"), ("var", "float")])
    assert np.array_equal(np.isfinite(values), np.isfinite(variance)) and np.all(variance[np.isfinite(variance)] > 0)
    record = json.loads(demo_filter_file.read_text())
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(dict(record, biorth_defect=0.0)))
    with pytest.raises(InputError, match="id does not match"):
        load_head(edited)
    stale = dict(record, passes=[dict(p, weight=p["weight"] * 1.01) for p in record["passes"]])
    from filtercam.optics.calibration_io import content_id, write_calibration

    stale["id"] = content_id(stale)
    write_calibration(stale, demo_filter_file)  # re-measured after the scan: another id
    try:
        proc = cli("reconstruct", folder)
        assert proc.returncode == 2 and "restore the file the scan used" in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr
    finally:
        write_calibration(record, demo_filter_file)


def test_a_filter_calibration_of_another_film_is_refused(tmp_path: Path, demo_filter_file: Path) -> None:
    text = plan_text(extra=f'head_calibration = "{demo_filter_file}"').replace("spacing_mm = 2", "spacing_mm = 3")
    with pytest.raises(InputError, match="calibrate the film this plan uses"):
        parse(text)
    images = np.ones((3, 3, 6, 8))
    folder = tmp_path / "other"
    write_dataset(folder, images, images, h=2.0, d=20.0, pitch=0.25,
                  filter_spec={"basis": "hat", "dual": "compact", "support_h": [-1.5, 1.5]},
                  head={"file": str(demo_filter_file), "id": load_head(demo_filter_file).id})
    proc = cli("reconstruct", folder)
    assert proc.returncode == 2 and "calibrate the film this plan uses" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (folder / "lightfield_exact.exr").exists()


def test_calibrate_filter_refuses_mixed_or_incomplete_methods(tmp_path: Path, demo_filter_file: Path) -> None:
    manifest = Path(json.loads(demo_filter_file.read_text())["masks"])
    out = tmp_path / "x.json"
    for args, message in ((["--dpi", "1200"], "one of the two"),
                          (["--scan", "positive=a.tiff", "--pinhole", "positive:0=d"], "one of the two"),
                          (["--pinhole", "positive:0=d"], "--geometry"),
                          (["--pinhole", "positive=d", "--open", "0=o", "--geometry", str(demo_filter_file)],
                           "PASS:DZ=DIR")):
        proc = cli("calibrate", "filter", manifest, *args, "--out", out)
        assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not out.exists()


def test_a_pinhole_data_set_gives_the_named_passs_own_images(tmp_path: Path) -> None:
    from filtercam.optics.calibration_io import scan_from_datasets

    rng = np.random.default_rng(8)
    pos, neg = rng.uniform(size=(2, 2, 2, 4, 4))  # (pass, m, n, rows, cols)
    write_passes(tmp_path / "two", {"positive": (pos, 0.1 * pos), "negative": (neg, 0.1 * neg)}, h=0.5, d=20.0,
                 pitch=0.25)
    scan, _ = scan_from_datasets([(0.0, tmp_path / "two")], film_pass="negative")
    np.testing.assert_allclose(scan.images[0], neg, rtol=1e-6)
    np.testing.assert_allclose(scan.variance[0], 0.1 * neg, rtol=1e-6)
    opened, _ = scan_from_datasets([(0.0, tmp_path / "two")], film_pass="")  # film removed: its first pass
    np.testing.assert_allclose(opened.images[0], pos, rtol=1e-6)
    with pytest.raises(InputError, match="none of them 'open'"):
        scan_from_datasets([(0.0, tmp_path / "two")], film_pass="open")


# --- end to end: a misprinted film and a wrong d, measured and corrected through the CLI ----------------------------

def _file_error(path: Path, keep: slice, band: slice) -> float:
    """The relative rms error of a light-field file against the restore scene's radiance at the file's own axes."""
    from test_calibration import _panel

    header = exr.header(path)
    axes = [np.asarray(header.attr(f"filtercam:{a}", "doublevector"))
            for a in ("positions_x_mm", "positions_y_mm", "directions_a", "directions_b")]
    nx, ny, ni, nj = (len(a) for a in axes)
    (mosaic,) = exr.read(path, [("L", "float")])
    values = mosaic.reshape(ny, nj, nx, ni).transpose(2, 0, 1, 3)  # (P, Q, j, i)
    x, y, a, b = axes
    truth = _panel().radiance(x[:, None, None, None], y[None, :, None, None], a[None, None, None, :],
                              b[None, None, :, None])
    diff = (values - truth)[keep, keep, band, band]
    return float(np.sqrt(np.mean(diff**2)) / np.sqrt(np.mean(truth[keep, keep, band, band] ** 2)))


@pytest.mark.integration
def test_reconstruct_applies_the_measured_film_and_geometry_end_to_end(tmp_path: Path) -> None:
    """The restore scene (docs/calibration.md §2.3: severity-3 misprint, d off by 0.3 mm) through the CLI: masks
    from `filters design`, flatbed scans → `calibrate filter`; pinhole data sets → `calibrate geometry`; the film
    again with --geometry (flatbed) and through the head (--pinhole); each named by a data set's manifest →
    `filtercam reconstruct`."""
    from test_calibration import RESTORE_BAND, RESTORE_KEEP, _restore_scene

    from filtercam.optics.geometry_fit import HeadGeometry, Pinhole, simulate_pinhole_scan

    scene = _restore_scene()
    ms = scene.ms
    manifest, spec = _design(tmp_path / "masks", 3.5, 1.0, 1e3 * ms.pixel_mm)
    for p in spec["passes"]:  # the exported masks are the scene's design (to the PNG's 16-bit levels)
        design = next(q for q in ms.passes if q.name == p["name"]).transmission
        np.testing.assert_allclose(read_transmission_png(manifest.parent / p["files"]["png"]), design, atol=2e-5)
    printed = {p.name: print_pass(p.transmission, ms.pixel_mm, dfx) for p, dfx in zip(ms.passes, scene.defects)}
    rng = np.random.default_rng(1)
    flatbed = _flatbed_args(tmp_path, printed, ms.pixel_mm, rng)
    film_only = tmp_path / "flatbed.json"
    _calibrate("filter", str(manifest), *flatbed, "--dpi", str(DPI), "--out", str(film_only))

    truth = HeadGeometry(scene.true_d, scene.pitch)
    noise = {"read_noise": 1e-3, "gain": 1e-5, "rng": rng}
    source = Pinhole(0.05, 0.05, 40.0)
    combined = printed_filter(ms, scene.defects)  # a data set's combined image: the head seen through Σ σ_p w_p T̃_p
    geometry_scan = simulate_pinhole_scan(combined, truth, source, [1.0, 0.6], 1.0, (0.0, 60.0), (5, 5, 12, 12),
                                          **noise)
    args = []
    for k, dz in enumerate((0.0, 60.0)):
        write_dataset(tmp_path / f"pinhole-{k}", geometry_scan.images[k], geometry_scan.variance[k], h=1.0, d=20.0,
                      pitch=scene.pitch)
        args += ["--scan", f"{dz:g}={tmp_path / f'pinhole-{k}'}"]
    geometry_file = tmp_path / "geometry.json"
    fit = _calibrate("geometry", *args, "--film", str(film_only), "--source", "0,0,40", "--out", str(geometry_file))

    head_flatbed = tmp_path / "head-flatbed.json"
    _calibrate("filter", str(manifest), *flatbed, "--dpi", str(DPI), "--geometry", str(geometry_file),
               "--out", str(head_flatbed))
    dz, shape, step = (0.0, 30.0), (4, 4, 12, 12), 0.1  # the film scans: fine steps, many sampling phases
    open_args: list[str] = []
    pass_args: list[str] = []
    clear = Film(np.ones((2, 2)), 1e6, 1.0)
    for name, f in [("open", clear)] + [(p.name, Film(printed[p.name], ms.pixel_mm, 1.0)) for p in ms.passes]:
        scan = simulate_pinhole_scan(f, truth, source, [1.0, 0.6], step, dz, shape, **noise)
        for k, z in enumerate(dz):
            folder = tmp_path / f"film-{name}-{k}"
            write_dataset(folder, scan.images[k], scan.variance[k], h=step, d=20.0, pitch=scene.pitch)
            if name == "open":
                open_args += ["--open", f"{z:g}={folder}"]
            else:
                pass_args += ["--pinhole", f"{name}:{z:g}={folder}"]
    head_pinhole = tmp_path / "head-pinhole.json"
    res = CliRunner().invoke(calibrate, ["filter", str(manifest), *pass_args, *open_args[:2], "--geometry",
                                         str(geometry_file), "--out", str(head_pinhole)])  # no open exposure at 30
    assert isinstance(res.exception, InputError) and not head_pinhole.exists()
    assert "no --open data set at source height offset 30" in str(res.exception)
    _calibrate("filter", str(manifest), *pass_args, *open_args, "--geometry", str(geometry_file),
               "--out", str(head_pinhole))
    record = json.loads(head_pinhole.read_text())
    for p in record["passes"]:  # the film through the head: its σ is the noise's alone, the fitted geometry's error
        rms = float(np.sqrt(np.mean((np.asarray(p["transmission"]) - printed[p["name"]]) ** 2)))  # adds to it
        print(f"pass {p['name']} through the head: rms error {rms:.2e}, median σ {np.median(p['sigma']):.2e}")
        assert rms < 0.03

    errors = {}
    variance = np.full(scene.real_images.shape, 1e-12)
    for label, head in (("uncorrected", None), ("flatbed film, fitted geometry", head_flatbed),
                        ("film through the head, fitted geometry", head_pinhole)):
        folder = tmp_path / f"scan-{len(errors)}"
        ref = None if head is None else {"file": str(head), "id": load_head(head).id}
        write_dataset(folder, scene.real_images, variance, h=1.0, d=20.0, pitch=scene.pitch, x0=-2.0, y0=-2.0,
                      head=ref)
        proc = cli("reconstruct", folder)
        assert proc.returncode == 0, proc.stderr
        errors[label] = _file_error(folder / "lightfield_exact.exr", RESTORE_KEEP, RESTORE_BAND)
    e0 = scene.e_ideal
    print(f"d = {fit['geometry']['d']:.3f} ± {fit['sigma']['d']:.3f} mm (true {scene.true_d}); light-field error: "
          f"ideal head {e0:.3e}; " + "; ".join(f"{k} {v:.3e} ({v / e0:.2f}x)" for k, v in errors.items()))
    assert errors["uncorrected"] == pytest.approx(scene.e_uncorrected, rel=1e-3)  # the CLI's route is the API's
    assert errors["uncorrected"] >= 10.0 * e0
    assert errors["flatbed film, fitted geometry"] <= 2.0 * e0
    assert errors["film through the head, fitted geometry"] <= 2.0 * e0
    assert not math.isnan(sum(errors.values()))
