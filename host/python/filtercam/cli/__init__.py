# SPDX-License-Identifier: MIT
"""The `filtercam` command line: one click group; each area registers its commands from its own module."""
from __future__ import annotations

import importlib
import sys

import click

from filtercam.errors import FiltercamError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="filtercam")
def cli() -> None:
    """Measure the light field of a real light source with correct filtering."""


cli.add_command(importlib.import_module("filtercam.cli.demo").demo)  # filtercam demo (the main job)
cli.add_command(importlib.import_module("filtercam.cli.filters").filters)  # filtercam filters design
cli.add_command(importlib.import_module("filtercam.cli.plan").plan)  # filtercam plan
cli.add_command(importlib.import_module("filtercam.cli.theory").theory)  # filtercam theory figure3
cli.add_command(importlib.import_module("filtercam.cli.devices").devices)  # filtercam devices
cli.add_command(importlib.import_module("filtercam.cli.gantry").gantry)  # filtercam gantry info|status|home|...
cli.add_command(importlib.import_module("filtercam.cli.sim").sim)  # filtercam sim (the simulator daemon)
cli.add_command(importlib.import_module("filtercam.cli.firmware").firmware)  # filtercam firmware info|flash|detach
cli.add_command(importlib.import_module("filtercam.cli.camera").camera)  # filtercam camera list|info|capture
importlib.import_module("filtercam.cli.camera").camera.add_command(
    importlib.import_module("filtercam.cli.camera_calibrate").calibrate)  # filtercam camera calibrate


def main() -> None:
    """Entry point: user errors print one clear line and exit non-zero, never a traceback."""
    try:
        rc = cli(standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except FiltercamError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(e.exit_code)
    sys.exit(rc if isinstance(rc, int) else 0)
