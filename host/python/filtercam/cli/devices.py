# SPDX-License-Identifier: MIT
"""`filtercam devices`: list the gantry controllers on the USB bus (and why one cannot be opened)."""
from __future__ import annotations

import json

import click


@click.command("devices")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def devices(as_json: bool) -> None:
    """List filtercam controllers connected over USB."""
    from filtercam import _core

    found = _core.device_list()
    for d in found:
        name, message, remedy = _core.result_info(int(d["access"]))
        d["access_error"] = None if d["access"] == 0 else name
        d["remedy"] = remedy if d["access"] else ""
    if as_json:
        click.echo(json.dumps(found, indent=2))
        return
    if not found:
        click.echo("no filtercam controller found on USB (for the simulator: `filtercam sim`, then "
                   "--transport socket:PATH)")
        return
    for d in found:
        where = f"bus {d['bus']:03d} device {d['address']:03d}"
        if d["access"] == 0:
            click.echo(f"{d['serial'] or '(no serial)'}  {where}  {d['product']}")
        else:
            click.echo(f"(unreadable)  {where}  {d['access_error']}: {d['remedy']}")
