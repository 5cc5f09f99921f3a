# SPDX-License-Identifier: MIT
"""Shared by the scan tests: a small scan plan and running the CLI in a child process."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from filtercam.demo import DemoConfig


def plan_text(width: int = 8, height: int = 6, pitch: float = 150, grid: int = 3, seed: int = 1,
              extra: str = "") -> str:
    """The demo's plan (filtercam.demo.DemoConfig.plan_text) on a small sensor; `extra`: [scan] lines
    "key = value" that set or replace keys."""
    scan = dict(line.split(" = ", 1) for line in extra.splitlines() if line.strip())
    return DemoConfig(grid=grid, width=width, height=height, pitch=pitch * 1e-3, seed=seed).plan_text(scan)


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
