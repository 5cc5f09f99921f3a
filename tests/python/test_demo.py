# SPDX-License-Identifier: MIT
"""The README's main job: a simulated scan driven through the simulated gantry, reconstructed and checked."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from filtercam import exr
from filtercam.demo import DemoConfig, run_demo
from filtercam.errors import InputError
from filtercam.scan import dataset

SMALL = DemoConfig(grid=3, width=16, height=12, pitch=0.3)


def test_demo_reconstructs_exactly_and_pinholes_alias(tmp_path: Path) -> None:
    summary = run_demo(tmp_path, SMALL)
    assert summary.positions == 9
    assert summary.exact_error_noise_free < 1e-3          # Eq. 7 reproduces L̃ up to the forward model's accuracy
    assert summary.pinhole_error > 10 * summary.exact_error  # point sampling aliases the 1.9 mm stripes (h = 2 mm)
    assert summary.exact_error < 5 * summary.median_relative_sigma + 1e-3  # the noise is what the variance says
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["exact_error"] == summary.exact_error
    (data,) = tmp_path.glob("dataset-*")
    assert dataset.check(data).complete  # the demo went through a real data set
    h = exr.header(data / "lightfield_exact.exr")
    assert (h.width, h.height) == (3 * 16, 3 * 12) and h.attr("filtercam:mode", "string") == "exact"
    lf, var = exr.read(data / "lightfield_exact.exr", [("L", "float"), ("var", "float")])
    assert np.all(var[np.isfinite(lf)] > 0)
    assert not [p.name for p in tmp_path.rglob(".*")]  # no temporary file left behind
    again = run_demo(tmp_path, SMALL)  # a finished data set is reused, not scanned again
    assert again.exact_error == summary.exact_error


def test_demo_rejects_bad_input(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        run_demo(tmp_path / "missing", SMALL)
    with pytest.raises(InputError, match="at least 3"):
        run_demo(tmp_path, DemoConfig(grid=2))


def test_cli_demo_bad_grid_is_one_line_error(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("filtercam")
    run = subprocess.run([str(exe), "demo", "--out", str(tmp_path), "--grid", "1"], capture_output=True, text=True,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"}, timeout=120)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1].startswith("error: the grid needs at least 3")
    assert "Traceback" not in run.stderr
