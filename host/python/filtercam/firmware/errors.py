# SPDX-License-Identifier: MIT
"""Exceptions of the firmware-update tool: one class per failure the user can act on.

The device failures are filtercam.errors classes as well (a caller catching DeviceError, NoDeviceError
or DevicePermissionError catches these too), so the exit codes are the device layer's: 2 bad input, 3 device
failure, 4 no device, 5 permission denied; an interrupted update exits 130 like any Ctrl-C.
"""
from __future__ import annotations

# The file-format errors are defined in fcfiles, which the firmware build's tools share.
from fcfiles.errors import DfuseError as DfuseError
from fcfiles.errors import FirmwareFileError as FirmwareFileError
from fcfiles.errors import ImageError as ImageError
from filtercam.errors import DeviceError, DevicePermissionError, DisconnectedError, NoDeviceError

UDEV_REMEDY = ("install the udev rules: sudo cp host/udev/70-filtercam.rules host/udev/71-stm32-dfu.rules "
               "/etc/udev/rules.d/ && sudo udevadm control --reload && sudo udevadm trigger, "
               "then add yourself to plugdev and replug the board")
RERUN = "the board stays in its DFU bootloader: run `filtercam firmware flash FILE` again to finish"


class BoardMismatchError(FirmwareFileError):
    """The file is built for another board than the one connected; nothing was touched."""


class FirmwareDeviceError(DeviceError):
    """A failure talking to the controller or its bootloader (exit code 3)."""


class NoDfuDeviceError(FirmwareDeviceError, NoDeviceError):
    """No controller or bootloader found, or more than one and the choice would be a guess (exit code 4)."""


class UsbPermissionError(FirmwareDeviceError, DevicePermissionError):
    """The USB device exists but may not be opened: no udev rule (exit code 5)."""


class DfuProtocolError(FirmwareDeviceError):
    """The device broke the DFU protocol (unexpected state, stalled request, short reply)."""


class DfuStatusError(FirmwareDeviceError):
    """The bootloader reported an error in GETSTATUS (bStatus != OK); carries `status` and `state`."""

    def __init__(self, message: str, status: int, state: int) -> None:
        super().__init__(message)
        self.status = status
        self.state = state


class DfuDisconnectedError(FirmwareDeviceError, DisconnectedError):
    """The device vanished in the middle of an operation."""


class VerifyError(FirmwareDeviceError):
    """What the flash holds after writing differs from the file."""


class FlashInterrupted(FirmwareDeviceError):
    """The user interrupted the update (Ctrl-C); the board waits in its bootloader."""

    exit_code = 130
