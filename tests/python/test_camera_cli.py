# SPDX-License-Identifier: MIT
"""`filtercam camera list | info | capture` with the simulated camera: output, --json, files and sidecar,
and bad input (exit codes, one-line messages, nothing written)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

SMALL = "sim:?width=48&height=32&pitch_um=20&order=3&seed=5"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", "from filtercam.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=120)


def test_list_and_info() -> None:
    r = run("camera", "list", "--json")
    assert r.returncode == 0, r.stderr
    assert any(c["uri"] == "sim:" for c in json.loads(r.stdout)["cameras"])
    r = run("camera", "info", SMALL, "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["formats"][0]["name"] == "Y12" and info["formats"][0]["width"] == [48, 48, 0]
    assert "pulse-width" in info["ranges"]["trigger_modes"]
    r = run("camera", "info", SMALL)
    assert r.returncode == 0 and "Y12" in r.stdout and "exposure 1 .. 6e+07 us" in r.stdout


def test_capture_tiff_and_png(tmp_path: Path) -> None:
    out = tmp_path / "frames.tif"
    r = run("camera", "capture", SMALL, "--exposure", "20000", "--frames", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    meta = json.loads((tmp_path / "frames.tif.json").read_text())
    assert [f["sequence"] for f in meta["frames"]] == [0, 1, 2]
    assert meta["frames"][0]["exposure_us"] == 20000 and meta["applied"]["format"] == "Y12"
    with Image.open(out) as im:
        assert getattr(im, "n_frames") == 3
        pages = []
        for k in range(3):
            im.seek(k)
            pages.append(np.array(im, dtype=np.uint16))
    # The same seed gives the same frames through the Python API.
    from filtercam.camera import Camera

    with Camera.open(SMALL) as cam:
        cam.configure(exposure_us=20000)
        cam.start()
        direct = [f.array.copy() for f in cam.frames(3)]
    assert all(np.array_equal(a, b) for a, b in zip(pages, direct))
    r = run("camera", "capture", SMALL, "--frames", "2", "--out", str(tmp_path / "p.png"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "p-0000.png").exists() and (tmp_path / "p-0001.png").exists()
    with Image.open(tmp_path / "p-0001.png") as im:
        assert np.array(im).max() < 4096 and im.mode.startswith("I")


def test_capture_pulse_width_through_the_simulated_controller(tmp_path: Path) -> None:
    out = tmp_path / "pw.tif"
    r = run("camera", "capture", SMALL, "--trigger", "pulse-width", "--gantry", "sim", "--exposure", "4000",
            "--frames", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    frames = json.loads((tmp_path / "pw.tif.json").read_text())["frames"]
    assert all(abs(f["exposure_us"] - 4000) < 50 and f["trigger_index"] is not None for f in frames)
    assert all(f["controller_us"] is not None for f in frames)


def test_capture_bad_input_writes_nothing(tmp_path: Path) -> None:
    cases = [
        (("v4l2:/dev/video99",), 4, "camera list"),
        ((SMALL, "--exposure", "1e12"), 2, "outside the camera's range"),
        ((SMALL, "--format", "Y16"), 2, "Y16 is not offered"),
        ((SMALL, "--trigger", "external"), 2, "needs --gantry"),
        ((SMALL, "--trigger", "pulse-width", "--gantry", "sim"), 2, "needs --exposure"),
        ((SMALL, "--size", "640x480"), 2, "640x480 is not offered"),
        (("sim:?bits=17",), 2, "adc_bits"),
    ]
    for args, code, needle in cases:
        out = tmp_path / "x.tif"
        r = run("camera", "capture", *args, "--out", str(out))
        assert r.returncode == code, (args, r.stderr)
        assert needle in r.stderr and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    r = run("camera", "capture", SMALL, "--out", str(tmp_path / "x.jpg"))
    assert r.returncode == 2 and ".png, .tif" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_capture_irradiance_as_openexr(tmp_path: Path) -> None:
    from filtercam import exr

    out = tmp_path / "e.exr"
    r = run("camera", "capture", SMALL + "&output=irradiance", "--frames", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    header = exr.header(out)
    assert list(header.channels) == ["E.0000", "E.0001"] and header.attr("filtercamUnits", "string") == "W/m^2"
    from filtercam.camera import Camera

    with Camera.open(SMALL) as cam:
        cam.configure()
        cam.start()
        assert cam.read() is not None
        truth = cam.sim_irradiance()
    assert truth is not None
    first, = exr.read(out, [("E.0000", "float")])
    assert np.array_equal(first, truth.astype(np.float32))
    r = run("camera", "capture", SMALL + "&output=irradiance", "--out", str(tmp_path / "e.png"))
    assert r.returncode == 2 and "use .exr" in r.stderr
    r = run("camera", "capture", SMALL, "--out", str(tmp_path / "r.exr"))
    assert r.returncode == 2 and "16-bit PNG" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.exr", "e.exr.json"]
