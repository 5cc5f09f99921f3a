# SPDX-License-Identifier: MIT
"""The filtercam firmware image header: layout and CRC rule, as the host and the firmware tools read and write it.

The header (36 bytes, little-endian) sits at flash offset 0x200, right after the vector table; the firmware
defines it in firmware/ports/stm32f411/image_header.h and `firmware/tools/fcimage.py stamp` fills in
image_size and crc32 after linking:

  off size field        meaning
  0x00  4  magic        0x4D494346 ("FCIM" in memory order)
  0x04  2  hdr_version  1
  0x06  2  hdr_size     36 (readers skip fields they do not know)
  0x08  2  board_id     FCP_BOARD_* (protocol/include/fcproto/bits.def): 1 = WeAct Black Pill STM32F411CE
  0x0A  2  reserved     0
  0x0C  4  fw_version   major << 16 | minor << 8 | patch
  0x10  4  load_addr    0x08000000: flash address of image offset 0
  0x14  4  image_size   bytes from load_addr to the end of the image, the hole included
  0x18  4  hole_offset  image offset of the configuration sectors (not part of the image)
  0x1C  4  hole_size    their size (0 = no hole)
  0x20  4  crc32        CRC-32 (zlib/IEEE) of image bytes [0, image_size) in address order,
                        the hole skipped and these four CRC bytes taken as zero

Standard library only: the firmware build (firmware/tools/fcimage.py) and the host package (filtercam.firmware)
both import this module, the one Python definition of the header. The firmware itself links the C struct of
image_header.h; tests/firmware_port/test_fwtools.py links the real image_header.c, stamps the image with this
module and verifies it, so the two cannot drift apart unnoticed.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import asdict, dataclass

from fcfiles.errors import ImageError

MAGIC = 0x4D494346
HDR_VERSION = 1
HDR_FORMAT = "<IHHHHIIIIII"
HDR_SIZE = struct.calcsize(HDR_FORMAT)
HDR_OFFSET = 0x200
CRC_FIELD = HDR_SIZE - 4
# FCP_BOARD_* of protocol/include/fcproto/bits.def (tests/python/test_fwformat_layer.py compares them with the
# generated table, which this layer cannot import).
BOARD_NAMES = {1: "WeAct Black Pill STM32F411CE", 0xFFFE: "filtercam simulator"}
assert HDR_SIZE == 36


def board_name(board_id: int) -> str:
    """Human name of a board id (FCP_BOARD_*), "unknown board N" otherwise."""
    return BOARD_NAMES.get(board_id, f"unknown board {board_id}")


def version_str(fw_version: int) -> str:
    """major.minor.patch of a packed version (major << 16 | minor << 8 | patch)."""
    return f"{fw_version >> 16}.{(fw_version >> 8) & 0xFF}.{fw_version & 0xFF}"


@dataclass
class Header:
    """The decoded image header."""

    magic: int
    hdr_version: int
    hdr_size: int
    board_id: int
    reserved: int
    fw_version: int
    load_addr: int
    image_size: int
    hole_offset: int
    hole_size: int
    crc32: int

    def pack(self) -> bytes:
        """The header's 36 little-endian bytes."""
        return struct.pack(HDR_FORMAT, *asdict(self).values())

    @property
    def version_str(self) -> str:
        """The firmware version as major.minor.patch."""
        return version_str(self.fw_version)

    @property
    def hole(self) -> tuple[int, int]:
        """Flash address range [start, end) of the configuration sectors ((0, 0) without a hole)."""
        if not self.hole_size:
            return (0, 0)
        return (self.load_addr + self.hole_offset, self.load_addr + self.hole_offset + self.hole_size)


def parse_header(image: bytes) -> Header:
    """The header of a flash image (bytes from the load address); ImageError if absent or inconsistent."""
    if len(image) < HDR_OFFSET + HDR_SIZE:
        raise ImageError("image too short to hold the header")
    h = Header(*struct.unpack_from(HDR_FORMAT, image, HDR_OFFSET))
    if h.magic != MAGIC:
        raise ImageError(f"no image header (magic 0x{h.magic:08x}): not a flashable filtercam firmware image "
                         "(test images such as fc-qemu-smoke are built without one); flash filtercam-fw.dfu")
    if h.hdr_version < 1 or h.hdr_size < HDR_SIZE:
        raise ImageError(f"unsupported header version {h.hdr_version} / size {h.hdr_size}")
    if h.hole_size and (h.hole_offset < HDR_OFFSET + HDR_SIZE or
                        h.hole_offset + h.hole_size > h.image_size):
        raise ImageError("configuration hole outside the image")
    return h


def image_crc(image: bytes, h: Header) -> int:
    """CRC-32 of `image` by the header's rule (hole skipped, CRC field as zero)."""
    if len(image) < h.image_size:
        raise ImageError(f"image is {len(image)} bytes, header says {h.image_size}")
    body = bytearray(image[:h.image_size])
    body[HDR_OFFSET + CRC_FIELD:HDR_OFFSET + CRC_FIELD + 4] = b"\0\0\0\0"
    if h.hole_size:
        body[h.hole_offset:h.hole_offset + h.hole_size] = b""
    return zlib.crc32(bytes(body)) & 0xFFFFFFFF


def verify(image: bytes) -> Header:
    """Parses the header and checks size and CRC; returns the header or raises ImageError."""
    h = parse_header(image)
    crc = image_crc(image, h)
    if crc != h.crc32:
        raise ImageError(f"image CRC mismatch: header says 0x{h.crc32:08x}, image gives 0x{crc:08x}")
    return h
