# SPDX-License-Identifier: MIT
"""A DfuSe session with an STM32 ROM bootloader (ST AN3156): state recovery, address pointer, sector erase,
block-wise download and upload, and leave. Every request that starts work is followed by GETSTATUS polls that
wait the bwPollTimeout the device asks for; every error status is raised with its meaning."""
from __future__ import annotations

import struct
import time
from typing import Callable

import usb.core
import usb.util

from filtercam.firmware import usb_io
from filtercam.firmware.dfu_defs import (
    DFUSE_ERASE,
    DFUSE_FIRST_DATA_BLOCK,
    DFUSE_SET_ADDRESS,
    IF_PROTOCOL_DFU_MODE,
    DfuStatus,
    MemoryLayout,
    State,
    Status,
    parse_layout,
    state_name,
)
from filtercam.firmware.dfu_device import DfuInterface
from filtercam.firmware.errors import DfuDisconnectedError, DfuProtocolError, DfuStatusError, FirmwareDeviceError

Advance = Callable[[int], None]
MAX_BLOCK = 0xFFFF
ALT_INTERNAL_FLASH = 0
LEAVE_BLOCK = 2  # the zero-length DNLOAD that leaves DFU mode (what dfu-util sends as well)


def _noop(_: int) -> None:
    pass


class DfuseSession:
    """An open DfuSe interface (alt 0, internal flash) of a ROM bootloader; use as a context manager."""

    def __init__(self, dev: usb.core.Device) -> None:
        self.dev = dev
        intf, self.dfu = DfuInterface.find(dev, IF_PROTOCOL_DFU_MODE)
        self.transfer_size = self.dfu.functional.transfer_size
        self.dfu.claim()
        usb_io.call("select the internal-flash alternate setting", dev.set_interface_altsetting,
                    self.dfu.number, ALT_INTERNAL_FLASH)
        name = usb_io.read_string(dev, intf.iInterface, "read the memory layout")
        if name is None:
            raise DfuProtocolError("the bootloader's alternate setting 0 has no name (no DfuSe memory layout)")
        self.layout: MemoryLayout = parse_layout(name)
        self.requests = 0

    def close(self) -> None:
        """Release the interface and the device handle."""
        usb_io.release(self.dev)

    def __enter__(self) -> "DfuseSession":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ status
    def _raise_status(self, what: str, st: DfuStatus) -> None:
        raise DfuStatusError(f"{what}: the bootloader reports {st.describe()}", st.status, st.state)

    def wait(self, what: str) -> DfuStatus:
        """GETSTATUS until the device is no longer busy, sleeping bwPollTimeout between polls; raises
        DfuStatusError if it ends in dfuERROR or with a bStatus other than OK."""
        st = self.dfu.get_status(f"{what}: GETSTATUS")
        while st.state in (State.DFU_DNBUSY, State.DFU_MANIFEST):
            time.sleep(st.poll_timeout_ms / 1000.0)
            st = self.dfu.get_status(f"{what}: GETSTATUS")
        if st.status != Status.OK or st.state == State.DFU_ERROR:
            self._raise_status(what, st)
        return st

    def ensure_idle(self) -> None:
        """Bring the device to dfuIDLE from wherever an earlier, interrupted session left it."""
        st = self.dfu.get_status("GETSTATUS")
        if st.state == State.DFU_ERROR:
            self.dfu.clr_status()
        elif st.state in (State.DFU_DNLOAD_IDLE, State.DFU_UPLOAD_IDLE, State.DFU_DNLOAD_SYNC,
                          State.DFU_MANIFEST_SYNC):
            self.dfu.abort()
        elif st.state == State.DFU_DNBUSY:
            time.sleep(st.poll_timeout_ms / 1000.0)
            return self.ensure_idle()
        st = self.dfu.get_status("GETSTATUS")
        if st.state != State.DFU_IDLE:
            raise DfuProtocolError(f"the bootloader stays in {state_name(st.state)} and does not return to dfuIDLE "
                                   f"({st.describe()}); reset the board and retry")

    def _dnload(self, block: int, data: bytes, what: str) -> DfuStatus:
        try:
            self.dfu.dnload(block, data, what)
        except usb_io.StallError:
            # A stalled request puts the device in dfuERROR; its status says why.
            self._raise_status(what, self.dfu.get_status(f"{what}: GETSTATUS after the stall"))
        self.requests += 1
        return self.wait(what)

    # ------------------------------------------------------------------ DfuSe commands
    def set_address(self, address: int) -> None:
        """DfuSe "Set Address Pointer" (0x21)."""
        self._dnload(0, struct.pack("<BI", DFUSE_SET_ADDRESS, address), f"set address 0x{address:08x}")

    def erase_sector(self, address: int) -> None:
        """DfuSe "Erase" (0x41) of the sector holding `address` (never a mass erase)."""
        self._dnload(0, struct.pack("<BI", DFUSE_ERASE, address), f"erase the sector at 0x{address:08x}")

    def write(self, address: int, data: bytes, advance: Advance = _noop) -> None:
        """Download `data` to `address`: blocks of wTransferSize numbered from 2 after each Set Address Pointer
        (re-set before the 16-bit block number would overflow)."""
        size = self.transfer_size
        base = 0
        for i in range(0, (len(data) + size - 1) // size):
            block = DFUSE_FIRST_DATA_BLOCK + i - base
            if i == 0 or block > MAX_BLOCK:
                self.set_address(address + i * size)
                base = i
                block = DFUSE_FIRST_DATA_BLOCK
            chunk = data[i * size:(i + 1) * size]
            self._dnload(block, chunk, f"write 0x{address + i * size:08x} (block {block})")
            advance(len(chunk))

    def read(self, address: int, length: int, advance: Advance = _noop) -> bytes:
        """Upload `length` bytes from `address` (from dfuIDLE, as DfuSe requires)."""
        size = self.transfer_size
        out = bytearray()
        base = 0
        for i in range(0, (length + size - 1) // size):
            block = DFUSE_FIRST_DATA_BLOCK + i - base
            if i == 0 or block > MAX_BLOCK:
                self.set_address(address + i * size)
                self.dfu.abort()  # dfuDNLOAD-IDLE -> dfuIDLE: an upload must start there
                base = i
                block = DFUSE_FIRST_DATA_BLOCK
            want = min(size, length - i * size)
            what = f"read 0x{address + i * size:08x} (block {block})"
            try:
                got = self.dfu.upload(block, want, what)
            except usb_io.StallError:
                self._raise_status(what, self.dfu.get_status(f"{what}: GETSTATUS after the stall"))
            if len(got) != want:
                raise DfuProtocolError(f"{what}: the bootloader returned {len(got)} of {want} bytes")
            out += got
            advance(want)
        self.dfu.abort()
        return bytes(out)

    def leave(self, address: int) -> None:
        """Leave DFU mode and start the application whose vector table is at `address`: Set Address Pointer,
        a zero-length DNLOAD, then GETSTATUS, during or after which the device leaves the bus."""
        self.set_address(address)
        self.dfu.dnload(LEAVE_BLOCK, b"", "leave DFU mode")
        try:
            st = self.dfu.get_status("leave DFU mode: GETSTATUS")
        except (DfuDisconnectedError, usb_io.StallError, FirmwareDeviceError):
            return  # the device may reset before or while answering: that is the expected outcome
        if st.status != Status.OK:
            self._raise_status("leave DFU mode", st)
        if st.state not in (State.DFU_MANIFEST, State.DFU_MANIFEST_SYNC, State.DFU_MANIFEST_WAIT_RESET):
            raise DfuProtocolError(f"leave DFU mode: the bootloader went to {state_name(st.state)} instead of "
                                   "dfuMANIFEST")
