# SPDX-License-Identifier: MIT
"""The `filtercam` command line: one click group; each area registers its commands from its own module."""
from __future__ import annotations

import importlib
import sys
from typing import Any

import click

from filtercam.errors import FiltercamError


class LazyGroup(click.Group):
    """A group whose commands are imported when they are used: `filtercam gantry stop` loads the gantry commands,
    not numpy, the camera stack and the demo (seconds per start on a slow machine, a minute under emulation)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lazy: dict[str, str] = {}  # command name -> "module:attribute"

    def add_lazy(self, name: str, where: str) -> None:
        self.lazy[name] = where

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*self.commands, *self.lazy})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.commands and cmd_name in self.lazy:
            module, attribute = self.lazy[cmd_name].split(":")
            self.add_command(getattr(importlib.import_module(module), attribute), cmd_name)
        return super().get_command(ctx, cmd_name)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="filtercam")
def cli() -> None:
    """Measure the light field of a real light source with correct filtering."""


cli.add_lazy("demo", "filtercam.cli.demo:demo")  # filtercam demo (the main job)
cli.add_lazy("filters", "filtercam.cli.filters:filters")  # filtercam filters design
cli.add_lazy("plan", "filtercam.cli.plan:plan")  # filtercam plan
cli.add_lazy("theory", "filtercam.cli.theory:theory")  # filtercam theory figure3
cli.add_lazy("devices", "filtercam.cli.devices:devices")  # filtercam devices
cli.add_lazy("gantry", "filtercam.cli.gantry:gantry")  # filtercam gantry info|status|home|...
cli.add_lazy("sim", "filtercam.cli.sim:sim")  # filtercam sim (the simulator daemon)
cli.add_lazy("firmware", "filtercam.cli.firmware:firmware")  # filtercam firmware info|flash|detach
cli.add_lazy("camera", "filtercam.cli.camera:camera")  # filtercam camera list|info|capture|calibrate
cli.add_lazy("export", "filtercam.cli.export:export")  # filtercam export far-field|rayfile|...
cli.add_lazy("scan", "filtercam.cli.scan:scan")  # filtercam scan PLAN | --resume DIR
cli.add_lazy("dataset", "filtercam.cli.dataset:dataset")  # filtercam dataset info|check DIR
cli.add_lazy("reconstruct", "filtercam.cli.reconstruct:reconstruct")  # filtercam reconstruct DIR
cli.add_lazy("calibrate", "filtercam.cli.calibrate:calibrate")  # filtercam calibrate filter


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
