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

from filtercam.demo import DemoConfig, run_demo, snake
from filtercam.errors import InputError

pytestmark = pytest.mark.integration  # a simulated session or device: the integration tier

SMALL = DemoConfig(grid=3, width=16, height=12, pitch=0.3)


def test_snake_visits_every_position_once_with_unit_steps() -> None:
    order = list(snake(4))
    assert sorted(order) == [(m, n) for m in range(4) for n in range(4)]
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(order, order[1:]))


def test_demo_reconstructs_exactly_and_pinholes_alias(tmp_path: Path) -> None:
    summary = run_demo(tmp_path, SMALL)
    assert summary.positions == 9
    assert summary.exact_error_noise_free < 1e-3          # Eq. 7 reproduces L̃ up to the forward model's accuracy
    assert summary.pinhole_error > 10 * summary.exact_error  # point sampling aliases the 1.9 mm stripes (h = 2 mm)
    assert summary.exact_error < 5 * summary.median_relative_sigma + 1e-3  # the noise is what the variance says
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["exact_error"] == summary.exact_error
    with np.load(tmp_path / "lightfield_exact.npz") as lf:
        assert lf["values"].shape == (3, 3, 12, 16)
        assert lf["variance"].shape == lf["values"].shape
        assert np.all(lf["variance"][np.isfinite(lf["values"])] > 0)
        assert json.loads(str(lf["meta"]))["mode"] == "exact"
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary file left behind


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
