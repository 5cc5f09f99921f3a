# SPDX-License-Identifier: MIT
"""`filtercam devices`: list the gantry controllers on the USB bus (and why one cannot be opened), and boards
waiting in their STM32 ROM bootloader (an interrupted update, or BOOT0 held at reset)."""
from __future__ import annotations

import json
from typing import Any

import click

FLASH_HINT = ("flash it with `filtercam firmware flash build/firmware/firmware/ports/stm32f411/filtercam-fw.dfu`, "
              "or reset it with BOOT0 released to run the firmware it holds")


def rom_bootloaders() -> list[dict[str, Any]]:
    """STM32 ROM DFU bootloaders of the boards the update tool knows (one entry per USB device)."""
    from filtercam.firmware import discovery
    from filtercam.firmware.boards import BOARDS

    out: list[dict[str, Any]] = []
    seen: set[str] = set()
    for b in BOARDS.values():
        found, denied = discovery.list_bootloaders(b)
        for f in found:
            if f.location not in seen:
                seen.add(f.location)
                out.append({"location": f.location, "serial": f.serial, "mcu": b.mcu, "access": "ok"})
        for where in denied:
            if where not in seen:
                seen.add(where)
                out.append({"location": where, "serial": None, "mcu": b.mcu, "access": "permission denied"})
    return out


@click.command("devices")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def devices(as_json: bool) -> None:
    """List filtercam controllers connected over USB, and boards waiting in the ROM bootloader."""
    from filtercam import _core

    found = _core.device_list()
    for d in found:
        name, message, remedy = _core.result_info(int(d["access"]))
        d["access_error"] = None if d["access"] == 0 else name
        d["remedy"] = remedy if d["access"] else ""
    roms = rom_bootloaders()
    if as_json:
        click.echo(json.dumps({"controllers": found, "bootloaders": roms}, indent=2))
        return
    if not found and not roms:
        click.echo("no filtercam controller found on USB (for the simulator: `filtercam sim`, then "
                   "--transport socket:PATH)")
        return
    for d in found:
        where = f"bus {d['bus']:03d} device {d['address']:03d}"
        if d["access"] == 0:
            click.echo(f"{d['serial'] or '(no serial)'}  {where}  {d['product']}")
        else:
            click.echo(f"(unreadable)  {where}  {d['access_error']}: {d['remedy']}")
    for r in roms:
        serial = f"ROM serial {r['serial']}" if r["serial"] else "ROM serial unknown"
        state = "" if r["access"] == "ok" else f" ({r['access']}: install host/udev/71-stm32-dfu.rules)"
        click.echo(f"(bootloader)  {r['location']}  {r['mcu']} waiting in its ROM DFU bootloader, {serial}{state}: "
                   f"{FLASH_HINT}")
