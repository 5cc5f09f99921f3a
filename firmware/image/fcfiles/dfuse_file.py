# SPDX-License-Identifier: MIT
"""The DfuSe file format (ST UM0391 "DfuSe File Format Specification"): the project's one reader and writer.

  prefix   11 B  "DfuSe", bVersion 1, DFUImageSize u32 (file size without the suffix), bTargets u8
  target  274 B  "Target", bAlternateSetting u8, bTargetNamed u32, szTargetName[255],
                 dwTargetSize u32 (bytes of its elements incl. their 8-byte headers), dwNbElements u32
  element  8 B + data   dwElementAddress u32, dwElementSize u32, then the bytes
  suffix   16 B  bcdDevice, idProduct, idVendor, bcdDFU = 0x011A (u16 each), "UFD", bLength 16,
                 dwCRC u32 = CRC-32 of all preceding bytes without the final inversion (DFU 1.1 §B.1)

Standard library only: the firmware build (firmware/tools/fcdfuse.py) and the host package (filtercam.firmware)
both import this module.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import List, Tuple

from fcfiles.errors import DfuseError

PREFIX = struct.Struct("<5sBIB")
TARGET = struct.Struct("<6sBI255sII")
ELEMENT = struct.Struct("<II")
SUFFIX = struct.Struct("<HHHH3sBI")
BCD_DFUSE = 0x011A
ST_VID, ST_DFU_PID = 0x0483, 0xDF11

Element = Tuple[int, bytes]  # (flash address, bytes)


@dataclass
class Target:
    """One target (an alternate setting of the DFU interface) and its image elements."""

    alt: int = 0
    name: str = "ST..."
    elements: List[Element] = field(default_factory=list)


@dataclass
class DfuseFile:
    """A whole DfuSe file: targets plus the suffix's device ids."""

    targets: List[Target]
    vid: int = ST_VID
    pid: int = ST_DFU_PID
    bcd_device: int = 0xFFFF


def dfu_crc(data: bytes) -> int:
    """The DFU suffix CRC: CRC-32 with initial value 0xFFFFFFFF and no final XOR."""
    return zlib.crc32(data) ^ 0xFFFFFFFF


def build(f: DfuseFile) -> bytes:
    """The bytes of a DfuSe file."""
    if not 1 <= len(f.targets) <= 255:
        raise DfuseError("a DfuSe file has 1..255 targets")
    body = b""
    for t in f.targets:
        elems = b"".join(ELEMENT.pack(a, len(d)) + d for a, d in t.elements)
        name = t.name.encode("ascii")
        if len(name) > 254:
            raise DfuseError("target name too long")
        body += TARGET.pack(b"Target", t.alt, 1, name, len(elems), len(t.elements)) + elems
    data = PREFIX.pack(b"DfuSe", 1, PREFIX.size + len(body), len(f.targets)) + body
    data += SUFFIX.pack(f.bcd_device, f.pid, f.vid, BCD_DFUSE, b"UFD", SUFFIX.size, 0)[:-4]
    return data + struct.pack("<I", dfu_crc(data))


def _parse_target(data: bytes, off: int, image_size: int) -> Tuple[Target, int]:
    if off + TARGET.size > image_size:
        raise DfuseError("truncated target prefix")
    tsig, alt, _named, name, tsize, nelem = TARGET.unpack_from(data, off)
    if tsig != b"Target":
        raise DfuseError("bad target signature")
    off += TARGET.size
    end = off + tsize
    if end > image_size:
        raise DfuseError("target extends beyond the image")
    t = Target(alt, name.split(b"\0", 1)[0].decode("ascii", "replace"))
    for _ in range(nelem):
        if off + ELEMENT.size > end:
            raise DfuseError("truncated element header")
        addr, size = ELEMENT.unpack_from(data, off)
        off += ELEMENT.size
        if off + size > end:
            raise DfuseError("element extends beyond its target")
        t.elements.append((addr, bytes(data[off:off + size])))
        off += size
    if off != end:
        raise DfuseError("dwTargetSize does not match its elements")
    return t, off


def parse(data: bytes) -> DfuseFile:
    """Parses and fully checks a DfuSe file (signatures, sizes, CRC); raises DfuseError."""
    if len(data) < PREFIX.size + SUFFIX.size:
        raise DfuseError(f"file too short ({len(data)} bytes) for a DfuSe file")
    dev, pid, vid, bcd, sig, blen, crc = SUFFIX.unpack_from(data, len(data) - SUFFIX.size)
    if sig != b"UFD" or blen != SUFFIX.size or bcd != BCD_DFUSE:
        raise DfuseError("no DfuSe suffix (not a .dfu file, or truncated)")
    if dfu_crc(data[:-4]) != crc:
        raise DfuseError(f"suffix CRC mismatch: file says 0x{crc:08x}, contents give 0x{dfu_crc(data[:-4]):08x}")
    psig, ver, image_size, ntargets = PREFIX.unpack_from(data, 0)
    if psig != b"DfuSe" or ver != 1:
        raise DfuseError("no DfuSe prefix")
    if image_size != len(data) - SUFFIX.size:
        raise DfuseError(f"DFUImageSize {image_size} != {len(data) - SUFFIX.size}")
    off, targets = PREFIX.size, []
    for _ in range(ntargets):
        t, off = _parse_target(data, off, image_size)
        targets.append(t)
    if off != image_size:
        raise DfuseError("trailing bytes after the last target")
    return DfuseFile(targets, vid, pid, dev)


def flat_image(f: DfuseFile) -> bytes:
    """The elements of target 0 laid out from the lowest address, gaps as 0xFF."""
    els = sorted(f.targets[0].elements)
    if not els:
        raise DfuseError("target 0 has no elements")
    base = els[0][0]
    end = max(a + len(d) for a, d in els)
    out = bytearray(b"\xff" * (end - base))
    for a, d in els:
        out[a - base:a - base + len(d)] = d
    return bytes(out)
