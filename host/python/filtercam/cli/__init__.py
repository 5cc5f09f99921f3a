# SPDX-License-Identifier: MIT
"""The `filtercam` command line: one click group; each area registers its commands from its own module."""
from __future__ import annotations

import sys

import click

from filtercam.cli.calibrate import calibrate
from filtercam.cli.camera import camera
from filtercam.cli.camera_calibrate import calibrate as camera_calibrate
from filtercam.cli.dataset import dataset
from filtercam.cli.demo import demo
from filtercam.cli.devices import devices
from filtercam.cli.export import export
from filtercam.cli.filters import filters
from filtercam.cli.firmware import firmware
from filtercam.cli.gantry import gantry
from filtercam.cli.plan import plan
from filtercam.cli.reconstruct import reconstruct
from filtercam.cli.scan import scan
from filtercam.cli.sim import sim
from filtercam.cli.theory import theory
from filtercam.errors import FiltercamError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="filtercam")
def cli() -> None:
    """Measure the light field of a real light source with correct filtering."""


cli.add_command(demo)  # filtercam demo (the main job)
cli.add_command(filters)  # filtercam filters design
cli.add_command(plan)  # filtercam plan
cli.add_command(theory)  # filtercam theory figure3
cli.add_command(devices)  # filtercam devices
cli.add_command(gantry)  # filtercam gantry info|status|home|...
cli.add_command(sim)  # filtercam sim (the simulator daemon)
cli.add_command(firmware)  # filtercam firmware info|flash|detach
cli.add_command(camera)  # filtercam camera list|info|capture
camera.add_command(camera_calibrate)  # filtercam camera calibrate
cli.add_command(export)  # filtercam export far-field|rayfile|...
cli.add_command(scan)  # filtercam scan PLAN | --resume DIR
cli.add_command(dataset)  # filtercam dataset info|check DIR
cli.add_command(reconstruct)  # filtercam reconstruct DIR
cli.add_command(calibrate)  # filtercam calibrate filter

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
