# SPDX-License-Identifier: MIT
"""The umockdev bridge: presents each controller of a filtercam-sim daemon as a USB device node and answers the
usbdevfs ioctls libusb (and so pyusb) issues by forwarding them to the daemon through the C socket client.

Runs under Debian's /usr/bin/python3 (gi.repository.UMockdev exists only there); the ioctl handler is called on
the GLib main loop, so the program under test must be another process (run.py starts it).
"""
from __future__ import annotations

import errno
import struct
import sys
from dataclasses import dataclass, field
from typing import Optional

import gi

gi.require_version("UMockdev", "1.0")
import fcsim_client as fc  # noqa: E402
from gi.repository import UMockdev  # noqa: E402

# usbdevfs ioctl numbers (linux/usbdevice_fs.h, x86_64 and every other 64-bit Linux ABI).
USBDEVFS_CONTROL = 0xC0185500
USBDEVFS_BULK = 0xC0185502
USBDEVFS_RESETEP = 0x80045503
USBDEVFS_SETINTERFACE = 0x80085504
USBDEVFS_SETCONFIGURATION = 0x80045505
USBDEVFS_GETDRIVER = 0x41045508
USBDEVFS_SUBMITURB = 0x8038550A
USBDEVFS_DISCARDURB = 0x0000550B
USBDEVFS_REAPURB = 0x4008550C
USBDEVFS_REAPURBNDELAY = 0x4008550D
USBDEVFS_CLAIMINTERFACE = 0x8004550F
USBDEVFS_RELEASEINTERFACE = 0x80045510
USBDEVFS_CONNECTINFO = 0x40085511
USBDEVFS_IOCTL = 0xC0105512
USBDEVFS_RESET = 0x00005514
USBDEVFS_CLEAR_HALT = 0x80045515
USBDEVFS_GET_CAPABILITIES = 0x8004551A
USBDEVFS_DISCONNECT_CLAIM = 0x8108551B
USBDEVFS_GET_SPEED = 0x0000551F

CAP_ZERO_PACKET, CAP_BULK_CONTINUATION, CAP_NO_PACKET_SIZE_LIM, CAP_REAP_AFTER_DISCONNECT = 0x01, 0x02, 0x04, 0x10
URB_TYPE_CONTROL, URB_TYPE_BULK = 2, 3
URB_SIZE = 56          # struct usbdevfs_urb: type@0 endpoint@1 status@4 flags@8 buffer@16 buffer_length@24 actual@28
USB_SPEED_FULL = 2
NUM_INTERFACES = 2     # vendor protocol interface 0, DFU run-time interface 1


@dataclass
class Urb:
    """A submitted URB: the client's struct and buffer (umockdev IoctlData) and what it carries."""

    data: object
    buf: Optional[object]
    kind: int
    endpoint: int
    length: int
    addr: int
    payload: bytes = b""


@dataclass
class DeviceState:
    """One emulated device node (one enumeration of a controller)."""

    idx: int
    generation: int
    busnum: int
    devnum: int
    serial: str
    syspath: str = ""
    devnode: str = ""
    gone: bool = False
    claimed: set[int] = field(default_factory=set)


def device_record(st: DeviceState, descriptors: bytes) -> str:
    """The umockdev record (umockdev-record format) of the controller: sysfs attributes libusb and pyusb read,
    the `descriptors` file (device + configuration descriptors, as Linux's sysfs has it) and the device node."""
    vid, pid, bcd = struct.unpack_from("<HHH", descriptors, 8)
    port = st.idx + 1
    node = f"bus/usb/{st.busnum:03d}/{st.devnum:03d}"
    return "\n".join([
        f"P: /devices/pci0000:00/0000:00:14.0/usb{st.busnum}/{st.busnum}-{port}",
        f"N: {node}",
        f"E: DEVNAME=/dev/{node}",
        "E: DEVTYPE=usb_device",
        "E: DRIVER=usb",
        "E: SUBSYSTEM=usb",
        f"E: BUSNUM={st.busnum:03d}",
        f"E: DEVNUM={st.devnum:03d}",
        f"E: PRODUCT={vid:x}/{pid:x}/{bcd:x}",
        f"E: ID_SERIAL_SHORT={st.serial}",
        f"A: busnum={st.busnum}",
        f"A: devnum={st.devnum}",
        f"A: devpath={port}",
        "A: speed=12",
        f"A: idVendor={vid:04x}",
        f"A: idProduct={pid:04x}",
        f"A: bcdDevice={bcd:04x}",
        "A: bConfigurationValue=1",
        "A: bNumConfigurations=1",
        f"A: bNumInterfaces= {NUM_INTERFACES}",
        "A: bMaxPacketSize0=64",
        f"A: serial={st.serial}",
        f"H: descriptors={descriptors.hex().upper()}",
        "",
    ])


class UsbHandler(UMockdev.IoctlBase):
    """usbdevfs for one device node, forwarding to controller `st.idx` of the daemon."""

    def __init__(self, client: fc.Client, st: DeviceState, log: bool = False) -> None:
        super().__init__()
        self.client = client
        self.st = st
        self.log = log
        self.pending_in: list[Urb] = []
        self.pending_out: list[Urb] = []
        self.done: list[Urb] = []

    # ---- helpers
    def _u32(self, arg: object) -> int:
        return int.from_bytes(bytes(arg.resolve(0, 4).retrieve()), "little")  # type: ignore[attr-defined]

    def _finish(self, urb: Urb, status: int, data: bytes = b"", offset: int = 0) -> None:
        if data and urb.buf is not None:
            urb.buf.update(offset, data)  # type: ignore[attr-defined]
        urb.data.update(4, struct.pack("<i", status))  # type: ignore[attr-defined]
        urb.data.update(28, struct.pack("<i", len(data)))  # type: ignore[attr-defined]
        self.done.append(urb)

    def fail_all(self) -> None:
        """The device went away: every URB in flight completes with -ENODEV (reaped after disconnect)."""
        self.st.gone = True
        for urb in self.pending_in + self.pending_out:
            self._finish(urb, -errno.ENODEV)
        self.pending_in.clear()
        self.pending_out.clear()

    def _control(self, setup: bytes, out_data: bytes) -> tuple[int, bytes]:
        rt, req, value, index, length = struct.unpack("<BBHHH", setup)
        rc, data = self.client.control(self.st.idx, rt, req, value, index, length if rt & 0x80 else out_data)
        return rc, data

    def _progress(self) -> None:
        """Move data: retry OUT transfers the device NAKed, then fill the oldest IN transfer if data is there."""
        while self.pending_out:
            urb = self.pending_out[0]
            rc = self.client.bulk_out(self.st.idx, urb.payload)
            if rc == -errno.EAGAIN:
                break
            if not self.pending_out or self.pending_out[0] is not urb:
                break  # the device went away during the call and its queues were flushed (URBs finished there)
            self.pending_out.pop(0)
            if rc < 0:
                self._finish(urb, rc)
            else:
                urb.data.update(4, struct.pack("<i", 0))  # type: ignore[attr-defined]
                urb.data.update(28, struct.pack("<i", urb.length))  # type: ignore[attr-defined]
                self.done.append(urb)
        while self.pending_in:
            urb = self.pending_in[0]
            rc, data = self.client.bulk_in(self.st.idx, urb.length, True)
            if rc == -errno.EAGAIN:
                break
            if not self.pending_in or self.pending_in[0] is not urb:
                break  # flushed by a removal during the call, as above
            self.pending_in.pop(0)
            self._finish(urb, 0 if rc >= 0 else rc, data)
            if rc < 0:
                break

    # ---- ioctls
    def _submit(self, arg: object) -> tuple[int, int]:
        udata = arg.resolve(0, URB_SIZE)  # type: ignore[attr-defined]
        raw = bytes(udata.retrieve())
        kind, ep = raw[0], raw[1]
        length = struct.unpack_from("<i", raw, 24)[0]
        buf = udata.resolve(16, length) if length > 0 else None
        urb = Urb(udata, buf, kind, ep, length, udata.client_addr)
        if kind == URB_TYPE_CONTROL:
            if length < 8:
                return -1, errno.EINVAL
            content = bytes(buf.retrieve())  # type: ignore[union-attr]
            rc, data = self._control(content[:8], content[8:])
            if rc < 0:
                self._finish(urb, rc)
            else:
                self._finish(urb, 0, data, 8)
                if not content[0] & 0x80:
                    urb.data.update(28, struct.pack("<i", rc))  # type: ignore[attr-defined]
            return 0, 0
        if kind != URB_TYPE_BULK or (ep & 0x7F) != 1:
            return -1, errno.EINVAL
        if 0 not in self.st.claimed:
            return -1, errno.EINVAL  # the kernel refuses I/O on an unclaimed interface's endpoints
        if ep & 0x80:
            self.pending_in.append(urb)
        else:
            urb.payload = bytes(buf.retrieve()) if buf is not None else b""  # type: ignore[union-attr]
            self.pending_out.append(urb)
        self._progress()
        return 0, 0

    def _reap(self, arg: object) -> tuple[int, int]:
        if not self.st.gone:
            self._progress()
        if not self.done:
            return -1, errno.ENODEV if self.st.gone else errno.EAGAIN
        urb = self.done.pop(0)
        arg.resolve(0, 8).set_ptr(0, urb.data)  # type: ignore[attr-defined]
        return 0, 0

    def _discard(self, arg: object) -> tuple[int, int]:
        addr = int.from_bytes(bytes(arg.retrieve()), "little")  # type: ignore[attr-defined]
        for queue in (self.pending_in, self.pending_out):
            for urb in queue:
                if urb.addr == addr:
                    queue.remove(urb)
                    self._finish(urb, -errno.ENOENT)
                    return 0, 0
        return -1, errno.EINVAL

    def _claim(self, iface: int) -> tuple[int, int]:
        if iface >= NUM_INTERFACES:
            return -1, errno.ENOENT
        if iface == 0 and 0 not in self.st.claimed:
            rc = self.client.claim(self.st.idx)
            if rc < 0:
                return -1, -rc
        self.st.claimed.add(iface)
        return 0, 0

    def _release(self, iface: int) -> tuple[int, int]:
        if iface not in self.st.claimed:
            return -1, errno.EINVAL
        self.st.claimed.discard(iface)
        if iface == 0:
            self.client.release(self.st.idx)
        return 0, 0

    def _simple_control(self, rt: int, req: int, value: int, index: int) -> tuple[int, int]:
        rc, _ = self.client.control(self.st.idx, rt, req, value, index, b"")
        return (0, 0) if rc >= 0 else (-1, -rc)

    def _sync_control(self, arg: object) -> tuple[int, int]:
        ct = arg.resolve(0, 24)  # type: ignore[attr-defined]
        raw = bytes(ct.retrieve())
        rt, req, value, index, length = struct.unpack_from("<BBHHH", raw)
        data = ct.resolve(16, length) if length else None
        out = b"" if rt & 0x80 or data is None else bytes(data.retrieve())
        rc, got = self.client.control(self.st.idx, rt, req, value, index, length if rt & 0x80 else out)
        if rc < 0:
            return -1, -rc
        if got and data is not None:
            data.update(0, got)
        return rc, 0

    def dispatch(self, req: int, arg: object) -> tuple[int, int]:
        """The ioctl `req` with argument `arg`: (return value, errno)."""
        if self.st.gone and req not in (USBDEVFS_REAPURB, USBDEVFS_REAPURBNDELAY, USBDEVFS_DISCARDURB):
            return -1, errno.ENODEV
        if req == USBDEVFS_GET_CAPABILITIES:
            caps = CAP_ZERO_PACKET | CAP_BULK_CONTINUATION | CAP_NO_PACKET_SIZE_LIM | CAP_REAP_AFTER_DISCONNECT
            arg.resolve(0, 4).update(0, struct.pack("<I", caps))  # type: ignore[attr-defined]
            return 0, 0
        if req == USBDEVFS_SUBMITURB:
            return self._submit(arg)
        if req in (USBDEVFS_REAPURBNDELAY, USBDEVFS_REAPURB):
            return self._reap(arg)
        if req == USBDEVFS_DISCARDURB:
            return self._discard(arg)
        if req in (USBDEVFS_CLAIMINTERFACE, USBDEVFS_DISCONNECT_CLAIM):
            return self._claim(self._u32(arg))
        if req == USBDEVFS_RELEASEINTERFACE:
            return self._release(self._u32(arg))
        if req == USBDEVFS_SETCONFIGURATION:
            return self._simple_control(0x00, 9, self._u32(arg), 0)
        if req == USBDEVFS_SETINTERFACE:
            iface, alt = struct.unpack("<II", bytes(arg.resolve(0, 8).retrieve()))  # type: ignore[attr-defined]
            return self._simple_control(0x01, 11, alt, iface)
        if req == USBDEVFS_CLEAR_HALT:
            return self._simple_control(0x02, 1, 0, self._u32(arg))
        if req == USBDEVFS_CONTROL:
            return self._sync_control(arg)
        if req == USBDEVFS_CONNECTINFO:
            arg.resolve(0, 8).update(0, struct.pack("<IB3x", self.st.devnum, 0))  # type: ignore[attr-defined]
            return 0, 0
        if req == USBDEVFS_GET_SPEED:
            return USB_SPEED_FULL, 0
        if req in (USBDEVFS_GETDRIVER, USBDEVFS_IOCTL):
            return -1, errno.ENODATA  # no kernel driver is bound to any interface
        if req in (USBDEVFS_RESET, USBDEVFS_RESETEP):
            return 0, 0
        return -1, errno.ENOTTY

    def do_handle_ioctl(self, client: object) -> bool:
        req = client.get_request()  # type: ignore[attr-defined]
        try:
            res, err = self.dispatch(req, client.get_arg())  # type: ignore[attr-defined]
        except fc.SimError as e:  # the daemon went away or broke the protocol: the device is gone
            print(f"umockdev bridge: {e}", file=sys.stderr)
            self.fail_all()
            res, err = -1, errno.ENODEV
        if self.log:
            print(f"umockdev bridge: dev {self.st.idx} ioctl {req:08x} -> {res} errno {err}", file=sys.stderr)
        client.complete(res, err)  # type: ignore[attr-defined]
        return True
