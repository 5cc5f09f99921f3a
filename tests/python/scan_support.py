# SPDX-License-Identifier: MIT
"""Shared by the scan tests: a small scan plan and running the CLI in a child process."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

PLAN = """\
[sensor]
width_px = {width}
height_px = {height}
pitch_um = {pitch}

[filter]
basis = "hat"
dual = "compact"
dual_support = [-2, 2]
spacing_mm = 2
distance_mm = 20

[source]
width_mm = 10
height_mm = 6
distance_mm = 60

[gantry]
speed_mm_s = 40
accel_mm_s2 = 400
settle_ms = 20

[exposure]
times_us = [1000]
readout_us = 1000
passes = 2

[scan]
grid = [{grid}, {grid}]
seed = {seed}
{extra}
"""


def plan_text(width: int = 8, height: int = 6, pitch: float = 150, grid: int = 3, seed: int = 1,
              extra: str = "") -> str:
    return PLAN.format(width=width, height=height, pitch=pitch, grid=grid, seed=seed, extra=extra)


CLI = [sys.executable, "-c", "from filtercam.cli import main; main()"]


def cli(*args: str | Path, check: bool = False) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, check=check, timeout=600)


def dataset_bytes(folder: Path) -> dict[str, bytes]:
    """Every file of the data set a resume must reproduce bit for bit: manifest and position images."""
    files = {"manifest.json": (folder / "manifest.json").read_bytes()}
    for p in sorted((folder / "positions").rglob("*")):
        if p.is_file():
            files[str(p.relative_to(folder))] = p.read_bytes()
    return files
