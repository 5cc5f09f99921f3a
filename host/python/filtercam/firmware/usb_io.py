# SPDX-License-Identifier: MIT
"""pyusb access with meaningful errors: every USB call of the update tool goes through `call`, which turns
libusb's error codes into this package's exceptions (no device, permission denied, stall, timeout)."""
from __future__ import annotations

import errno
from typing import Any, Callable, TypeVar

import usb.core
import usb.util

from filtercam.firmware.errors import (
    UDEV_REMEDY,
    DfuDisconnectedError,
    DfuProtocolError,
    FirmwareDeviceError,
    UsbPermissionError,
)

T = TypeVar("T")


class StallError(DfuProtocolError):
    """The device answered a request with STALL (for DFU: it rejects the request in its current state)."""


def map_usb_error(e: usb.core.USBError, what: str) -> FirmwareDeviceError:
    """The exception for a failed USB call `what` (a verb phrase such as "DNLOAD block 7")."""
    code = e.errno
    if code == errno.EACCES or code == errno.EPERM:
        return UsbPermissionError(f"{what}: permission denied; {UDEV_REMEDY}")
    if code in (errno.ENODEV, errno.ENOENT, errno.ESHUTDOWN):
        return DfuDisconnectedError(f"{what}: the device disconnected")
    if code == errno.EPIPE:
        return StallError(f"{what}: the device stalled the request")
    if isinstance(e, usb.core.USBTimeoutError) or code == errno.ETIMEDOUT:
        return FirmwareDeviceError(f"{what}: the device did not answer (timeout)")
    if code == errno.EBUSY:
        return FirmwareDeviceError(f"{what}: another program holds the device (close it and retry)")
    return FirmwareDeviceError(f"{what}: USB error: {e.strerror or e}")


def call(what: str, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """fn(*args, **kwargs) with USB errors mapped by map_usb_error."""
    try:
        return fn(*args, **kwargs)
    except usb.core.USBError as e:
        raise map_usb_error(e, what) from e


def read_string(dev: usb.core.Device, index: int, what: str) -> str | None:
    """String descriptor `index` of `dev`; None if the index is 0 or the device has no such string (STALL).
    Any other failure (permission, gone, timeout) raises, so a device that does not answer is never mistaken
    for one without strings."""
    if not index:
        return None
    try:
        langids = usb.util.get_langids(dev)
        if not langids:
            return None
        return str(usb.util.get_string(dev, index, langids[0]))
    except usb.core.USBError as e:
        if e.errno == errno.EPIPE:
            return None
        raise map_usb_error(e, what) from e


def find(vid: int, pid: int) -> list[usb.core.Device]:
    """Every device with these ids now on the bus."""
    try:
        return list(usb.core.find(find_all=True, idVendor=vid, idProduct=pid))
    except usb.core.NoBackendError as e:
        raise FirmwareDeviceError("no libusb backend for pyusb: install libusb-1.0-0") from e


def bus_location(dev: usb.core.Device) -> str:
    """'bus 001 device 004' for messages."""
    return location(dev.bus, dev.address)


def location(bus: int, address: int) -> str:
    """'bus 001 device 004' for a libusb bus number and device address."""
    return f"bus {bus:03d} device {address:03d}"


def find_at(bus: int, address: int) -> usb.core.Device | None:
    """The device at this bus number and address, None if it is gone."""
    try:
        dev = usb.core.find(bus=bus, address=address)
    except usb.core.NoBackendError as e:
        raise FirmwareDeviceError("no libusb backend for pyusb: install libusb-1.0-0") from e
    return dev if isinstance(dev, usb.core.Device) else None


def release(dev: usb.core.Device) -> None:
    """Release the interfaces and libusb handle of `dev` (ignoring a device that is already gone)."""
    try:
        usb.util.dispose_resources(dev)
    except usb.core.USBError:
        pass
