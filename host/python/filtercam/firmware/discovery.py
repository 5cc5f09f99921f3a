# SPDX-License-Identifier: MIT
"""Finding the controller and its ROM bootloader on USB, and matching one to the other by serial number.

Controllers are listed by the one C client (fc_device_list through filtercam._core); the ROM bootloaders, which
speak DFU only, with pyusb.

The controller's serial is its MCU's 96-bit unique id as 24 hex digits (fcproto/usb.h). The STM32 ROM
bootloader derives a shorter serial from the same id: 8 hex digits of (uid0 + uid2) and the top 4 hex digits of
uid1 (the rule ST's USB device library and ROM share), so the bootloader a controller detached into can be told
apart from any other STM32 in DFU mode.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, TypeVar

import usb.core

from filtercam.firmware import usb_io
from filtercam.firmware.boards import Board
from filtercam.firmware.errors import UDEV_REMEDY, FirmwareDeviceError, NoDfuDeviceError, UsbPermissionError

# fcproto/usb.h: FCP_USB_STR_PRODUCT (tests compare it with the C tables); fc_device_list matches VID and PID,
# which the controller shares with other pid.codes test devices, so the product string is checked too.
APP_PRODUCT = "filtercam gantry controller"
POLL_S = 0.05
T = TypeVar("T")


@dataclass
class Found:
    """A USB device of interest: pyusb handle (None for a controller, which the C client opens by serial),
    serial (None if it has none), where it is, and its libusb bus number and address."""

    dev: usb.core.Device | None
    serial: str | None
    location: str
    bus: int = 0
    address: int = 0


def uid_from_serial(serial: str) -> tuple[int, int, int]:
    """The 96-bit unique id (uid0, uid1, uid2) of a controller serial (24 hex digits); ValueError otherwise."""
    s = serial.strip()
    if len(s) != 24:
        raise ValueError(f"controller serial {serial!r} is not 24 hex digits")
    return int(s[0:8], 16), int(s[8:16], 16), int(s[16:24], 16)


def rom_serial_value(serial: str) -> int:
    """The number the STM32 ROM bootloader shows as its serial for the controller with this serial."""
    u0, u1, u2 = uid_from_serial(serial)
    return (((u0 + u2) & 0xFFFFFFFF) << 16) | (u1 >> 16)


def rom_matches(rom_serial: str | None, controller_serial: str) -> bool:
    """Whether a bootloader serial (hex, any case or zero padding) belongs to the controller."""
    if not rom_serial:
        return False
    try:
        return int(rom_serial, 16) == rom_serial_value(controller_serial)
    except ValueError:
        return False


def list_controllers() -> tuple[list[Found], list[str]]:
    """Controllers running the application, and the locations of those that may not be opened."""
    from filtercam import _core
    from filtercam.errors import result_code

    denied_code = result_code("FC_ERR_ACCESS")
    found, denied = [], []
    for d in _core.device_list():
        where = usb_io.location(int(d["bus"]), int(d["address"]))
        if d["access"] == denied_code:
            denied.append(where)
        elif d["access"] == 0 and d["product"] == APP_PRODUCT:
            found.append(Found(None, str(d["serial"]) or None, where, int(d["bus"]), int(d["address"])))
        # anything else is gone, or not answering yet: the next scan sees it again
    return found, denied


def list_bootloaders(board: Board) -> tuple[list[Found], list[str]]:
    """ROM bootloaders of `board`'s MCU, and the locations of those that may not be opened."""
    found, denied = [], []
    for dev in usb_io.find(board.rom_vid, board.rom_pid):
        where = usb_io.bus_location(dev)
        try:
            serial = usb_io.read_string(dev, dev.iSerialNumber, "read serial number")
        except UsbPermissionError:
            denied.append(where)
            continue
        except FirmwareDeviceError:
            continue  # gone, or not answering yet: the next scan sees it again
        finally:
            usb_io.release(dev)
        found.append(Found(dev, serial, where, dev.bus, dev.address))
    return found, denied


def pick_controller(found: list[Found], serial: str | None) -> Found | None:
    """The controller with `serial`, or the only one; None if none; NoDfuDeviceError if the choice is a guess."""
    if serial:
        hits = [f for f in found if f.serial and f.serial.upper() == serial.upper()]
        return hits[0] if hits else None
    if len(found) > 1:
        names = ", ".join(f.serial or f.location for f in found)
        raise NoDfuDeviceError(f"{len(found)} controllers connected ({names}): choose one with --device SERIAL")
    return found[0] if found else None


def pick_bootloader(found: list[Found], serial: str | None) -> Found | None:
    """The bootloader of the controller `serial` (by its derived ROM serial), else the only bootloader present.

    None if there is none; NoDfuDeviceError if several are present and none can be matched to `serial`."""
    if serial:
        hits = [f for f in found if rom_matches(f.serial, serial)]
        if hits:
            return hits[0]
    if len(found) > 1:
        names = ", ".join(f"{f.location} (serial {f.serial})" for f in found)
        raise NoDfuDeviceError(f"{len(found)} STM32 bootloaders present ({names}) and none matches "
                               f"{serial or 'a known controller'}: unplug the others and retry")
    if found and serial and found[0].serial:
        # The only bootloader present, but its serial says it belongs to another board.
        raise NoDfuDeviceError(f"the STM32 bootloader at {found[0].location} (serial {found[0].serial}) does not "
                               f"belong to controller {serial} (run without --device to flash it anyway)")
    return found[0] if found else None


def pick_new_bootloader(found: list[Found], before: set[str], serial: str) -> tuple[Found | None, bool]:
    """After a detach: the bootloader matching `serial`, else the only one that appeared since (locations in
    `before` were there already). Returns (bootloader or None, whether it was matched by serial)."""
    hits = [f for f in found if rom_matches(f.serial, serial)]
    if hits:
        return hits[0], True
    new = [f for f in found if f.location not in before]
    if len(new) > 1:
        raise NoDfuDeviceError(f"{len(new)} STM32 bootloaders appeared after the detach and none matches "
                               f"controller {serial}: unplug the others and retry")
    return (new[0], False) if new else (None, False)


def wait_for(probe: Callable[[], T | None], timeout_s: float) -> T | None:
    """probe() every POLL_S seconds until it returns something other than None, or None after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        got = probe()
        if got is not None or time.monotonic() >= deadline:
            return got
        time.sleep(POLL_S)


def denied_error(denied: list[str], what: str) -> UsbPermissionError:
    """The error for devices that exist but may not be opened."""
    return UsbPermissionError(f"{what} at {', '.join(denied)} may not be opened (permission denied); "
                              f"{UDEV_REMEDY}")
