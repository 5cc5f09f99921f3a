# SPDX-License-Identifier: MIT
"""`filtercam camera calibrate`: a simulated camera with its switchable LED gives a calibration file pair that
loads back and matches the simulated sensor; bad input is a clear error with nothing written."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

_core = pytest.importorskip("filtercam._core")

# 96 x 64 pixels of the default LED scene: about 2.4e5 e-/s per pixel, full well 10000 e-.
SIM = "sim:?width=96&height=64&seed=5"


def run(args: list[str]) -> tuple[int, str]:
    """The CLI as a user runs it (its entry point turns user errors into one line and an exit code)."""
    res = subprocess.run([sys.executable, "-c", "from filtercam.cli import main; main()", *args],
                         capture_output=True, text=True, timeout=600)
    return res.returncode, res.stdout + res.stderr


def test_calibrate_sim_camera(tmp_path: Path) -> None:
    out = tmp_path / "cam.exr"
    code, text = run(["camera", "calibrate", SIM, "--out", str(out), "--light", "sim",
                      "--dark-exposures", "0.001,0.2,0.4", "--dark-frames", "8",
                      "--flat-exposures", "0.004,0.012,0.02,0.032", "--flat-frames", "4", "--json"])
    assert code == 0, text
    result = json.loads(text[: text.rindex("}") + 1])
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["id"] == result["id"] and side["camera"] == SIM
    cal = _core.Calibration.load(str(out))
    assert cal.id == result["id"] and (cal.width, cal.height) == (96, 64)
    assert abs(cal.gain - 0.4) < 0.05 * 0.4           # the sensor model's conversion gain
    assert abs(cal.read_noise - 0.926) < 0.05 * 0.926  # 0.4 DN/e- x 2.2 e- with 1/12 DN^2 of rounding
    assert side["linearity"]["max_rel_deviation"] < 0.01
    assert np.all(np.isfinite(cal.flat)) and abs(float(np.mean(cal.flat[cal.defect == 0])) - 1) < 1e-5


@pytest.mark.parametrize("args, message", [
    (["--light", "sim", "--flat-exposures", "0.01", "--out", "x.tif"], "use NAME.exr"),
    (["--light", "lamp", "--flat-exposures", "0.01"], "--light lamp"),
    (["--light", "sim", "--flat-exposures", "0.01", "--dark-exposures", "0.1,0.1"], "two different exposures"),
    (["--light", "sim", "--flat-exposures", "-1"], "positive"),
    (["--light", "gpio:gpiochip9:RELAY", "--flat-exposures", "0.01"], "relay"),
    (["--light", "aux:0x01", "--flat-exposures", "0.01"], "--gantry"),
])
def test_bad_input(tmp_path: Path, args: list[str], message: str) -> None:
    if "--out" not in args:
        args = args + ["--out", str(tmp_path / "cam.exr")]
    else:
        args = [str(tmp_path / a) if a == "x.tif" else a for a in args]
    code, text = run(["camera", "calibrate", SIM, *args])
    assert code != 0 and message in text and "Traceback" not in text
    assert not list(tmp_path.iterdir())
