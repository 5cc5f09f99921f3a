# SPDX-License-Identifier: MIT
"""`filtercam export far-field | rayfile | illuminance | luminance LIGHTFIELD`: outputs, and bad input (missing
variance, inconsistent geometry, a plane behind the source, zero rays) as one clear line, exit 2, no files."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from photometry_support import led_lightfield, save_npz  # noqa: E402

ENTRY = Path(os.environ.get("FILTERCAM_ENTRY", Path(sys.executable).with_name("filtercam")))


def run(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ENTRY), "export", *map(str, args)], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def lightfield(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_npz(led_lightfield(), tmp_path_factory.mktemp("lf") / "led.npz")


def test_far_field_files_and_report(lightfield: Path, tmp_path: Path) -> None:
    res = run("far-field", lightfield, "--ies", tmp_path / "a.ies", "--ldt", tmp_path / "a.ldt", "--polar",
              tmp_path / "p.svg", "--json", tmp_path / "s.json", "--luminous-efficacy", "300", "--symmetry",
              "quadrant", "--gamma-step", "2.5")
    assert res.returncode == 0, res.stderr
    assert "beam angle 74." in res.stdout and "photometric distance" in res.stdout
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["flux_unit"] == "lm" and summary["intensity_unit"] == "cd"
    assert summary["asymmetry"] < 1e-3  # the LED is rotationally symmetric
    assert (tmp_path / "a.ies").read_bytes().startswith(b"IES:LM-63-2019\r\n[TEST] ")
    assert b"<svg" in (tmp_path / "p.svg").read_bytes()[:400]


def test_rayfile_illuminance_luminance(lightfield: Path, tmp_path: Path) -> None:
    res = run("rayfile", lightfield, tmp_path / "r.TM25RAY", "--rays", "1000", "--seed", "3")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r.TM25RAY").stat().st_size == 36288 + 28 * 1000
    res = run("illuminance", lightfield, "--centre", "0,0,-20", "--size", "20x10", "--resolution", "32x16",
              "--exr", tmp_path / "e.exr", "--png", tmp_path / "e.png", "--isolux", tmp_path / "iso.png")
    assert res.returncode == 0, res.stderr
    res = run("luminance", lightfield, "--position", "0,0,-30", "--look-at", "0,0,0", "--resolution", "32x32",
              "--exr", tmp_path / "l.exr", "--png", tmp_path / "l.png")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.exr", "e.png", "iso.png", "l.exr", "l.png",
                                                          "r.TM25RAY"]


def _expect_user_error(res: subprocess.CompletedProcess[str], text: str, folder: Path) -> None:
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert text in res.stderr and "Traceback" not in res.stderr
    assert list(folder.iterdir()) == [], "a failed export left files behind"


def test_bad_input(lightfield: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    no_var = save_npz(led_lightfield(), tmp_path / "novar.npz", variance=False)
    _expect_user_error(run("far-field", no_var, "--ies", out / "x.ies", "--luminous-efficacy", "300"),
                       "no variance channel", out)
    with np.load(lightfield) as z:
        arrays = dict(z)
    arrays["positions_x"] = arrays["positions_x"].copy()
    arrays["positions_x"][3] += 0.1  # no longer equally spaced
    np.savez(tmp_path / "bent.npz", **arrays)
    _expect_user_error(run("far-field", tmp_path / "bent.npz", "--ldt", out / "x.ldt"), "inconsistent geometry",
                       out)
    arrays = dict(np.load(lightfield))
    arrays["directions_a"] = arrays["directions_a"][:-1]
    np.savez(tmp_path / "short.npz", **arrays)
    _expect_user_error(run("rayfile", tmp_path / "short.npz", out / "r.TM25RAY", "--rays", "10"),
                       "inconsistent", out)
    _expect_user_error(run("illuminance", lightfield, "--centre", "0,0,5", "--size", "4x4", "--png", out / "e.png"),
                       "behind the light field's sampling plane", out)
    _expect_user_error(run("rayfile", lightfield, out / "r.TM25RAY", "--rays", "0"), "at least 1", out)
    _expect_user_error(run("far-field", lightfield, "--ies", out / "x.ies"), "--luminous-efficacy", out)
    _expect_user_error(run("far-field", tmp_path / "missing.npz", "--ies", out / "x.ies"), "not found", out)
    _expect_user_error(run("far-field", lightfield), "nothing to write", out)


def test_reads_the_light_field_openexr_file(tmp_path: Path) -> None:
    """The OpenEXR light field of docs/dataset.md (written by filtercam.scan.lightfield) loads to the same samples;
    a file without its variance channel or with a grid that does not fit the image is refused."""
    from filtercam import exr
    from filtercam.optics.reconstruct import LightField
    from filtercam.photometry.lightfield import load
    from filtercam.scan.lightfield import write_lightfield_array

    src = led_lightfield()
    lf = LightField(src.values, src.variance, src.axis("x"), src.axis("y"), src.axis("a"), src.axis("b"), "exact",
                    "hat", "box", 10.0)
    write_lightfield_array(tmp_path / "lf.exr", lf, "0" * 64)
    back = load(tmp_path / "lf.exr")
    np.testing.assert_array_equal(back.values, src.values)
    assert back.variance is not None and src.variance is not None
    np.testing.assert_array_equal(back.variance, src.variance)
    assert (back.x0, back.dx, back.a0, back.da) == pytest.approx((src.x0, src.dx, src.a0, src.da))
    res = run("far-field", tmp_path / "lf.exr", "--json", tmp_path / "s.json")
    assert res.returncode == 0, res.stderr
    write_lightfield_array(tmp_path / "novar.exr", LightField(src.values, None, src.axis("x"), src.axis("y"),
                                                              src.axis("a"), src.axis("b"), "approx", "hat", "box",
                                                              10.0), "0" * 64)
    out = tmp_path / "out"
    out.mkdir()
    _expect_user_error(run("illuminance", tmp_path / "novar.exr", "--centre", "0,0,-20", "--size", "4x4", "--png",
                           out / "e.png"), "no variance channel", out)
    head = exr.header(tmp_path / "lf.exr")
    planes = exr.read(tmp_path / "lf.exr", [("L", "float"), ("var", "float")])
    attrs = [(k, t, v) for k, (t, v) in head.attrs.items()]
    attrs = [(k, t, v[:-1] if k == "filtercam:directions_a" else v) for k, t, v in attrs]
    exr.write(tmp_path / "bad.exr", [("L", "float", planes[0]), ("var", "float", planes[1])], attrs)
    _expect_user_error(run("far-field", tmp_path / "bad.exr", "--json", out / "s.json"), "inconsistent geometry",
                       out)
