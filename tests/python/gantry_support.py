# SPDX-License-Identifier: MIT
"""Helpers of the gantry tests: the installed simulator (daemon, ctypes client), a private daemon, axis setup."""
from __future__ import annotations

import contextlib
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator


def sim_dir() -> Path:
    """filtercam/_sim of the installed package: filtercam-sim, libfcsimclient.so, umockdev/."""
    import filtercam

    d = Path(filtercam.__file__).resolve().parent / "_sim"
    if not (d / "filtercam-sim").exists():
        import pytest  # here: the VM tier's scripts use configure() and must not pay pytest's start (11 s there)

        pytest.fail(f"{d}/filtercam-sim missing: the package was installed without the simulator")
    return d


def sim_client_module() -> ModuleType:
    """The simulator's ctypes client (fcsim_client.py, installed next to the umockdev harness)."""
    path = str(sim_dir() / "umockdev")
    if path not in sys.path:
        sys.path.insert(0, path)
    import fcsim_client

    return fcsim_client


@contextlib.contextmanager
def daemon(tmp_path: Path, *extra: str) -> Iterator[tuple[str, Any]]:
    """A private filtercam-sim (fast clock, flash in tmp_path); yields (socket path, observation client)."""
    sock = str(tmp_path / "sim.sock")
    d = sim_dir()
    proc = subprocess.Popen([str(d / "filtercam-sim"), "--socket", sock, "--flash", str(tmp_path / "flash.bin"),
                             *extra], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert "listening on" in proc.stdout.readline()
        fc = sim_client_module()
        with fc.Client(sock, near=[str(d)]) as client:
            yield sock, client
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def configure(g: Any, axes: int = 3) -> None:
    """The simulator's default mechanics: 80 steps/mm, switches at 0 and 300 mm."""
    for a in range(axes):
        g.configure_axis(a, steps_per_mm=80, travel_mm=(1, 299), max_velocity_mm_s=50, max_accel_mm_s2=500,
                         home_fast_mm_s=20, home_slow_mm_s=2, home_backoff_mm=2, settle_us=1000, flags=8)
