# SPDX-License-Identifier: MIT
"""The STM32F411CE main flash as a byte array with its sector map (RM0383 §3.3 table 4): sector erase sets
0xFF, programming can only clear bits (a 0 never becomes a 1 again without an erase), reads see the array.
Used by the emulated ROM bootloader (dfuse_rom_model.py) and the application model (fw_app_model.py)."""
from __future__ import annotations

from fcfiles.atomic import atomic_write_bytes

BASE = 0x08000000
KIB = 1024
# (size) of sectors 0..7
SECTOR_SIZES = (16 * KIB,) * 4 + (64 * KIB,) + (128 * KIB,) * 3
SIZE = sum(SECTOR_SIZES)
LAYOUT = "@Internal Flash  /0x08000000/04*016Kg,01*064Kg,03*128Kg"  # how the F4 ROM describes it (UM0290)


def sector_bases() -> list[int]:
    """Start address of each sector."""
    out, a = [], BASE
    for s in SECTOR_SIZES:
        out.append(a)
        a += s
    return out


class Flash:
    """512 KiB of flash, optionally loaded from and saved to a file (the board's flash across harness runs)."""

    def __init__(self, path_in: str | None = None) -> None:
        self.mem = bytearray(b"\xff" * SIZE)
        if path_in:
            with open(path_in, "rb") as f:
                data = f.read()
            if len(data) != SIZE:
                raise ValueError(f"{path_in}: a flash image is {SIZE} bytes, not {len(data)}")
            self.mem[:] = data

    def contains(self, addr: int, length: int = 1) -> bool:
        """Whether [addr, addr + length) lies in the flash."""
        return BASE <= addr and addr + length <= BASE + SIZE

    def sector_of(self, addr: int) -> int | None:
        """Index of the sector holding addr, or None."""
        for i, base in enumerate(sector_bases()):
            if base <= addr < base + SECTOR_SIZES[i]:
                return i
        return None

    def erase(self, sector: int) -> None:
        """Sector erase."""
        base = sector_bases()[sector] - BASE
        self.mem[base:base + SECTOR_SIZES[sector]] = b"\xff" * SECTOR_SIZES[sector]

    def program(self, addr: int, data: bytes) -> bool:
        """Program bytes (bits can only go from 1 to 0); True if the cells now hold `data`."""
        off = addr - BASE
        for i, b in enumerate(data):
            self.mem[off + i] &= b
        return bytes(self.mem[off:off + len(data)]) == data

    def read(self, addr: int, length: int) -> bytes:
        """The bytes at addr."""
        off = addr - BASE
        return bytes(self.mem[off:off + length])

    def save(self, path: str) -> None:
        """Write the whole flash to `path` (temporary file, fsync, rename)."""
        atomic_write_bytes(path, bytes(self.mem))
