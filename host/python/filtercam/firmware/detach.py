# SPDX-License-Identifier: MIT
"""`filtercam firmware detach`: send a running controller to its ROM bootloader and wait until it is there."""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from filtercam.firmware import discovery
from filtercam.firmware.boards import board
from filtercam.firmware.errors import FirmwareDeviceError, NoDfuDeviceError
from filtercam.firmware.flasher import BOOTLOADER_TIMEOUT_S, detach_controller
from filtercam.firmware.identify import identify


@dataclass
class DetachReport:
    """Which controller went where."""

    serial: str
    board: str
    version: str
    method: str
    bootloader_serial: str | None
    bootloader_location: str
    matched_by_serial: bool

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return asdict(self)


def detach(serial: str | None = None, method: str = "dfu") -> DetachReport:
    """Detach the controller `serial` (or the only one) and return the bootloader it became."""
    apps, denied = discovery.list_controllers()
    app = discovery.pick_controller(apps, serial)
    if app is None or app.serial is None:
        if denied:
            raise discovery.denied_error(denied, "a filtercam controller")
        who = f"controller {serial}" if serial else "filtercam controller"
        raise NoDfuDeviceError(f"no {who} found on USB")
    ident = identify(app.serial)
    spec = board(ident.board_id)
    if spec is None:
        raise FirmwareDeviceError(f"controller {app.serial} is board id {ident.board_id}, which this tool does not "
                                  "know how to update")
    before = {f.location for f in discovery.list_bootloaders(spec)[0]}
    detach_controller(app, method)
    ctl = app.serial

    def probe() -> tuple[discovery.Found, bool] | None:
        rom, matched = discovery.pick_new_bootloader(discovery.list_bootloaders(spec)[0], before, ctl)
        return None if rom is None else (rom, matched)

    got = discovery.wait_for(probe, BOOTLOADER_TIMEOUT_S)
    if got is None:
        raise FirmwareDeviceError(f"controller {ctl} was detached, but no STM32 bootloader appeared within "
                                  f"{BOOTLOADER_TIMEOUT_S:.0f} s")
    rom, matched = got
    return DetachReport(ctl, ident.board, ident.fw_version, method, rom.serial, rom.location, matched)
