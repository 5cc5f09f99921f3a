# SPDX-License-Identifier: MIT
"""A firmware update file (.dfu) read and checked completely before any device is touched."""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from fcfiles import dfuse_file, image_header
from filtercam.firmware.boards import Board, board
from filtercam.firmware.errors import FirmwareFileError

DFU_ALT_INTERNAL_FLASH = 0


@dataclass(frozen=True)
class FirmwareFile:
    """A checked .dfu: its DfuSe elements (what gets written), the flat image and its header."""

    path: str
    size: int
    dfu_crc: int
    elements: tuple[tuple[int, bytes], ...]
    header: image_header.Header
    board: Board

    @property
    def version(self) -> str:
        """Firmware version major.minor.patch."""
        return self.header.version_str

    @property
    def hole(self) -> tuple[int, int]:
        """Flash range [start, end) of the configuration sectors, which the update never touches."""
        return self.header.hole

    def info(self) -> dict[str, Any]:
        """Everything `filtercam firmware info` shows, JSON-ready."""
        h = self.header
        return {
            "file": self.path, "size": self.size, "dfu_crc32": f"0x{self.dfu_crc:08x}",
            "board_id": h.board_id, "board": self.board.name, "mcu": self.board.mcu,
            "version": self.version, "load_addr": f"0x{h.load_addr:08x}", "image_size": h.image_size,
            "image_crc32": f"0x{h.crc32:08x}",
            "config_sectors": [f"0x{self.hole[0]:08x}", f"0x{self.hole[1]:08x}"] if h.hole_size else None,
            "elements": [{"address": f"0x{a:08x}", "size": len(d)} for a, d in self.elements],
        }


def _check_elements(elements: list[tuple[int, bytes]], h: image_header.Header, b: Board) -> None:
    flash_lo = b.flash_sectors[0][0]
    flash_hi = b.flash_sectors[-1][0] + b.flash_sectors[-1][1]
    hole_lo, hole_hi = h.hole
    prev_end = 0
    for addr, data in elements:
        end = addr + len(data)
        if not data:
            raise FirmwareFileError(f"empty element at 0x{addr:08x}")
        if addr < prev_end:
            raise FirmwareFileError(f"elements overlap at 0x{addr:08x}")
        if addr < flash_lo or end > flash_hi:
            raise FirmwareFileError(f"element 0x{addr:08x}+{len(data)} lies outside the {b.mcu}'s flash")
        if h.hole_size and addr < hole_hi and end > hole_lo:
            raise FirmwareFileError(f"element 0x{addr:08x}+{len(data)} overlaps the configuration sectors "
                                    f"0x{hole_lo:08x}..0x{hole_hi:08x}")
        prev_end = end
    if elements[0][0] != h.load_addr:
        raise FirmwareFileError(f"the image starts at 0x{elements[0][0]:08x}, its header says 0x{h.load_addr:08x}")
    if prev_end - h.load_addr != h.image_size:
        raise FirmwareFileError(f"the elements end at 0x{prev_end:08x}, the header's image ends at "
                                f"0x{h.load_addr + h.image_size:08x}")


def parse_firmware(data: bytes, path: str = "<bytes>") -> FirmwareFile:
    """Checks a .dfu completely: DfuSe structure and suffix CRC, one internal-flash target, the image header,
    its CRC, a known board, and elements inside that board's flash but outside its configuration sectors."""
    f = dfuse_file.parse(data)
    if len(f.targets) != 1 or f.targets[0].alt != DFU_ALT_INTERNAL_FLASH:
        raise FirmwareFileError("a filtercam .dfu has exactly one target, the internal flash (alt 0)")
    elements = sorted(f.targets[0].elements)
    if not elements:
        raise FirmwareFileError("the .dfu holds no image")
    h = image_header.verify(dfuse_file.flat_image(f))
    b = board(h.board_id)
    if b is None:
        raise FirmwareFileError(f"the image is for board id {h.board_id}, which this tool does not know")
    _check_elements(elements, h, b)
    return FirmwareFile(path, len(data), int.from_bytes(data[-4:], "little"), tuple(elements), h, b)


BUILD_HINT = ("Build the firmware with `cmake --preset firmware && cmake --build --preset firmware` "
              "(needs gcc-arm-none-eabi, installed by scripts/install-deps.sh); the image is "
              "build/firmware/firmware/ports/stm32f411/filtercam-fw.dfu")


def load_firmware(path: str) -> FirmwareFile:
    """Reads and checks a .dfu file; FirmwareFileError (an InputError) for anything wrong with it."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError as e:
        raise FirmwareFileError(f"{path} does not exist. {BUILD_HINT}") from e
    except OSError as e:
        raise FirmwareFileError(f"cannot read {path}: {e.strerror}") from e
    if data[:4] == b"\x7fELF" or path.endswith(".bin") or path.endswith(".hex"):
        raise FirmwareFileError(f"{os.path.basename(path)} is not a DfuSe file: flash the .dfu (it skips the "
                                "configuration sectors, a .bin would erase them)")
    try:
        return parse_firmware(data, path)
    except FirmwareFileError as e:
        raise type(e)(f"{os.path.basename(path)}: {e}") from e
