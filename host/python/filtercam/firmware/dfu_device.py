# SPDX-License-Identifier: MIT
"""The DFU 1.1 class requests on one interface of a pyusb device (run-time or DFU mode), nothing more:
each method is one control transfer, with errors mapped to this package's exceptions."""
from __future__ import annotations

import usb.core
import usb.util

from filtercam.firmware import usb_io
from filtercam.firmware.dfu_defs import (
    RT_IN,
    RT_OUT,
    DfuStatus,
    FunctionalDescriptor,
    Request,
    find_functional_descriptor,
)
from filtercam.firmware.errors import DfuProtocolError

CONTROL_TIMEOUT_MS = 5000


class DfuInterface:
    """DFU requests to interface `number` of `dev`; `functional` is its DFU functional descriptor."""

    def __init__(self, dev: usb.core.Device, number: int, functional: FunctionalDescriptor) -> None:
        self.dev = dev
        self.number = number
        self.functional = functional

    @staticmethod
    def find(dev: usb.core.Device, protocol: int) -> tuple[usb.core.Interface, "DfuInterface"]:
        """The first DFU interface (class 0xFE, subclass 1) with bInterfaceProtocol `protocol` (1 run-time,
        2 DFU mode) of the active configuration."""
        try:
            cfg = dev.get_active_configuration()
        except usb.core.USBError:
            usb_io.call("set configuration", dev.set_configuration)
            cfg = dev.get_active_configuration()
        for intf in cfg:
            if (intf.bInterfaceClass, intf.bInterfaceSubClass, intf.bInterfaceProtocol) == (0xFE, 0x01, protocol):
                # The functional descriptor follows the interface's last alternate setting (the STM32 ROM puts
                # it after alt 3), so search them all, then the configuration's own extra bytes.
                extra = b"".join(bytes(i.extra_descriptors) for i in cfg
                                 if i.bInterfaceNumber == intf.bInterfaceNumber)
                func = find_functional_descriptor(extra + bytes(cfg.extra_descriptors))
                return intf, DfuInterface(dev, intf.bInterfaceNumber, func)
        kind = "run-time" if protocol == 1 else "DFU-mode"
        raise DfuProtocolError(f"the device at {usb_io.bus_location(dev)} has no DFU {kind} interface")

    def _out(self, req: Request, value: int, data: bytes, what: str) -> None:
        sent = usb_io.call(what, self.dev.ctrl_transfer, RT_OUT, int(req), value, self.number, data,
                           CONTROL_TIMEOUT_MS)
        if sent != len(data):
            raise DfuProtocolError(f"{what}: the device took {sent} of {len(data)} bytes")

    def _in(self, req: Request, value: int, length: int, what: str) -> bytes:
        return bytes(usb_io.call(what, self.dev.ctrl_transfer, RT_IN, int(req), value, self.number, length,
                                 CONTROL_TIMEOUT_MS))

    def claim(self) -> None:
        """Claim the interface (Linux usbfs wants it claimed for class requests)."""
        usb_io.call("claim the DFU interface", usb.util.claim_interface, self.dev, self.number)

    def detach(self, timeout_ms: int) -> None:
        """DFU_DETACH (wValue = how long the device waits for a USB reset)."""
        self._out(Request.DETACH, timeout_ms, b"", "DFU_DETACH")

    def dnload(self, block: int, data: bytes, what: str) -> None:
        """DFU_DNLOAD of `data` as block `block`."""
        self._out(Request.DNLOAD, block, data, what)

    def upload(self, block: int, length: int, what: str) -> bytes:
        """DFU_UPLOAD of up to `length` bytes of block `block`."""
        return self._in(Request.UPLOAD, block, length, what)

    def get_status(self, what: str = "DFU_GETSTATUS") -> DfuStatus:
        """DFU_GETSTATUS."""
        return DfuStatus.decode(self._in(Request.GETSTATUS, 0, 6, what))

    def clr_status(self) -> None:
        """DFU_CLRSTATUS: dfuERROR -> dfuIDLE."""
        self._out(Request.CLRSTATUS, 0, b"", "DFU_CLRSTATUS")

    def get_state(self) -> int:
        """DFU_GETSTATE."""
        data = self._in(Request.GETSTATE, 0, 1, "DFU_GETSTATE")
        if len(data) != 1:
            raise DfuProtocolError(f"DFU_GETSTATE returned {len(data)} bytes")
        return data[0]

    def abort(self) -> None:
        """DFU_ABORT: back to dfuIDLE from the idle states of a download or upload."""
        self._out(Request.ABORT, 0, b"", "DFU_ABORT")
