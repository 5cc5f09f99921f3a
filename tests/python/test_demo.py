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

pytestmark = pytest.mark.integration  # a simulated session or device: the integration tier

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
    for cfg, message in ((DemoConfig(grid=2), "--grid must be 3 … 25"), (DemoConfig(grid=1000), "--grid must be 3"),
                         (DemoConfig(seed=-1), "--seed must be 0"), (DemoConfig(width=1), "--sensor must be 2 …"),
                         (DemoConfig(truth_heads=0), "--truth-heads must be 1 … 25")):
        with pytest.raises(InputError, match=message):
            run_demo(tmp_path / "new", cfg)
    assert not list(tmp_path.iterdir())  # refused before anything was written
    (tmp_path / "mine.txt").write_text("not the demo's")
    with pytest.raises(InputError, match="holds files this command did not write"):
        run_demo(tmp_path, SMALL)
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]


def test_cli_demo_bad_grid_is_one_line_error(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("filtercam")
    run = subprocess.run([str(exe), "demo", "--out", str(tmp_path), "--grid", "1"], capture_output=True, text=True,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"}, timeout=120)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1].startswith("error: --grid must be 3 … 25 positions per axis, got 1")
    assert "Traceback" not in run.stderr


def test_ctrl_c_in_the_ground_truth_phase_stops_within_a_second(tmp_path: Path) -> None:
    from interrupt_support import interrupt_at

    exe = Path(sys.executable).with_name("filtercam")
    out = tmp_path / "out"
    proc = subprocess.Popen([str(exe), "demo", "--out", str(out), "--grid", "3", "--sensor", "64x48"],
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            env={**os.environ, "PYTHONWARNINGS": "ignore"})
    rc, stopped_s, err = interrupt_at(proc, b"ground truth")  # the progress bar names the phase
    assert rc == 130 and stopped_s < 1.0, (rc, stopped_s)
    assert "Traceback" not in err
    # what is left is the demo's own resumable state: the plan and the data set (docs/scans.md), nothing else
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert all(p.name == "plan.toml" or p.name.startswith("dataset-") for p in out.iterdir())


def test_ctrl_c_in_the_scan_phase_aborts_cleanly_and_resumes(tmp_path: Path) -> None:
    """SIGINT while the C core scans: the core stops after the position under way and the command exits 130; the
    gantry and the camera are closed only after the core has returned (closing them under it crashed the process)."""
    from interrupt_support import interrupt_at

    exe = Path(sys.executable).with_name("filtercam")
    out = tmp_path / "out"
    args = [str(exe), "demo", "--out", str(out), "--truth-heads", "3"]  # the default 640 × 480: writes take time
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env)
    rc, stopped_s, err = interrupt_at(proc, b" 20/162 [")  # mid-scan, the writer busy behind the core
    assert rc == 130 and stopped_s < 1.0, (rc, stopped_s, err[-2000:])
    assert "Traceback" not in err
    done = subprocess.run(args, capture_output=True, text=True, env=env, timeout=300)  # resumes the data set
    assert done.returncode == 0, done.stderr[-2000:]
