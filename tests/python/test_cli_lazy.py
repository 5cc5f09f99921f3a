# SPDX-License-Identifier: MIT
"""The command group imports a command's module only when it runs, and the gantry commands start without numpy
(a CLI start costs seconds on a slow machine and tens of seconds under the VM tier's emulation: docs/vm-tests.md)."""
from __future__ import annotations

import subprocess
import sys

import click

from filtercam.cli import cli


def test_every_lazy_command_resolves_to_itself() -> None:
    ctx = click.Context(cli)
    names = cli.list_commands(ctx)
    assert {"gantry", "camera", "scan", "demo", "devices", "firmware", "sim"} <= set(names)
    for name in names:
        cmd = cli.get_command(ctx, name)
        assert isinstance(cmd, click.Command) and cmd.name == name, name
    camera = cli.get_command(ctx, "camera")
    assert isinstance(camera, click.Group) and "calibrate" in camera.commands  # filtercam camera calibrate


START = """
import sys
import click
from filtercam.cli import cli
gantry = cli.get_command(click.Context(cli), "gantry")
import filtercam.gantry, filtercam.motion_guard, filtercam.transport_choice  # what a gantry command runs with
print(sorted(m for m in ("numpy", "tqdm", "filtercam.cli.camera", "filtercam.cli.demo", "filtercam.firmware")
             if m in sys.modules))
"""


def test_a_gantry_command_starts_without_numpy_or_the_other_commands() -> None:
    out = subprocess.run([sys.executable, "-c", START], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_status_positions_exact_and_as_an_array() -> None:
    from filtercam.gantry import Status

    d = {"state": 1, "fault": 0, "homed_mask": 1, "moving_mask": 0, "limit_mask": 0, "position_um": [12345, -7, 0, 0],
         "inputs": 0, "outputs": 0, "queue_depth": 0, "watchdog_ms": 0, "current_move_id": 0xFFFFFFFF, "time_us": 5}
    st = Status._from(d)
    assert st.position_um == (12345, -7, 0, 0)
    assert st.position_mm.tolist() == [12.345, -0.007, 0.0, 0.0]
