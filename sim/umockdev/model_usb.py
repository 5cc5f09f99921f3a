# SPDX-License-Identifier: MIT
"""Base of the Python device models behind the umockdev bridge: the duck-typed "client" that
bridge.UsbHandler forwards usbdevfs traffic to (control, bulk_out, bulk_in, claim, release, failing with -errno
like fcsim_client.Client), plus the USB 2.0 chapter 9 standard requests every device answers from its
descriptor tables."""
from __future__ import annotations

import errno
import struct

GET_STATUS, CLEAR_FEATURE, SET_FEATURE, SET_ADDRESS, GET_DESCRIPTOR = 0, 1, 3, 5, 6
GET_CONFIGURATION, SET_CONFIGURATION, GET_INTERFACE, SET_INTERFACE = 8, 9, 10, 11
DT_DEVICE, DT_CONFIGURATION, DT_STRING = 1, 2, 3
TYPE_STANDARD, TYPE_CLASS = 0x00, 0x20


def string_descriptor(text: str) -> bytes:
    """A USB string descriptor (UTF-16LE)."""
    body = text.encode("utf-16-le")
    return bytes([2 + len(body), DT_STRING]) + body


class ModelDevice:
    """One emulated USB device. Subclasses give `device_desc`, `config_desc`, `strings` (index -> descriptor
    bytes, 0 = language ids) and override class_request / bulk_out / bulk_in as they need."""

    def __init__(self, device_desc: bytes, config_desc: bytes, strings: dict[int, bytes]) -> None:
        self.device_desc = device_desc
        self.config_desc = config_desc
        self.strings = strings
        self.configuration = 1
        self.alt: dict[int, int] = {}
        self.gone = False

    # ---- the bridge's client interface (idx is the bridge's controller index; one model = one device)
    def control(self, idx: int, rt: int, req: int, value: int, index: int,
                data_or_len: bytes | int) -> tuple[int, bytes]:
        if self.gone:
            return -errno.ENODEV, b""
        if rt & 0x60 == TYPE_STANDARD:
            return self.standard_request(rt, req, value, index, data_or_len)
        if rt & 0x60 == TYPE_CLASS:
            return self.class_request(rt, req, value, index, data_or_len)
        return -errno.EPIPE, b""

    def bulk_out(self, idx: int, data: bytes) -> int:
        return -errno.ENODEV if self.gone else -errno.EPIPE

    def bulk_in(self, idx: int, cap: int, run: bool = True) -> tuple[int, bytes]:
        return (-errno.ENODEV if self.gone else -errno.EPIPE), b""

    def claim(self, idx: int) -> int:
        return -errno.ENODEV if self.gone else 0

    def release(self, idx: int) -> int:
        return 0

    # ---- requests
    def class_request(self, rt: int, req: int, value: int, index: int, data_or_len: bytes | int) -> tuple[int, bytes]:
        """Class requests: STALL unless a subclass answers them."""
        return -errno.EPIPE, b""

    def descriptors(self) -> bytes:
        """Device + configuration descriptors, as Linux's sysfs `descriptors` file holds them."""
        return self.device_desc + self.config_desc

    def standard_request(self, rt: int, req: int, value: int, index: int,
                         data_or_len: bytes | int) -> tuple[int, bytes]:
        """GET_DESCRIPTOR, GET/SET_CONFIGURATION, GET/SET_INTERFACE, GET_STATUS, CLEAR/SET_FEATURE."""
        if rt & 0x80:
            length = int(data_or_len)
            if req == GET_DESCRIPTOR:
                kind, i = value >> 8, value & 0xFF
                table = {DT_DEVICE: self.device_desc if i == 0 else None,
                         DT_CONFIGURATION: self.config_desc if i == 0 else None,
                         DT_STRING: self.strings.get(i)}.get(kind)
                return (-errno.EPIPE, b"") if table is None else (min(length, len(table)), table[:length])
            if req == GET_CONFIGURATION:
                return 1, bytes([self.configuration])
            if req == GET_INTERFACE:
                return 1, bytes([self.alt.get(index, 0)])
            if req == GET_STATUS:
                return 2, struct.pack("<H", 0)
            return -errno.EPIPE, b""
        if req == SET_CONFIGURATION:
            self.configuration = value
            return 0, b""
        if req == SET_INTERFACE:
            if not self.set_interface(index, value):
                return -errno.EPIPE, b""
            self.alt[index] = value
            return 0, b""
        if req in (CLEAR_FEATURE, SET_FEATURE, SET_ADDRESS):
            return 0, b""
        return -errno.EPIPE, b""

    def set_interface(self, interface: int, alt: int) -> bool:
        """Whether interface `interface` has alternate setting `alt` (default: only alt 0)."""
        return alt == 0
