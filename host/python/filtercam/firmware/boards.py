# SPDX-License-Identifier: MIT
"""What the update tool knows about each board: its MCU's flash and how its ROM bootloader appears on USB."""
from __future__ import annotations

from dataclasses import dataclass

from fcfiles.image_header import board_name
from filtercam.protocol_table import BoardType

ST_VID, ST_DFU_PID = 0x0483, 0xDF11


@dataclass(frozen=True)
class Board:
    """A board the firmware can be built for.

    `flash_sectors` is the MCU's flash as (address, size) per sector (RM0383 §3.3 table 4 for the F411); the tool
    checks it against the layout string the ROM bootloader itself reports before erasing anything."""

    board_id: int
    mcu: str
    rom_vid: int
    rom_pid: int
    flash_sectors: tuple[tuple[int, int], ...]

    @property
    def name(self) -> str:
        """Human name (from the image header's table)."""
        return board_name(self.board_id)


def _sectors(base: int, spec: tuple[tuple[int, int], ...]) -> tuple[tuple[int, int], ...]:
    out, addr = [], base
    for count, size in spec:
        for _ in range(count):
            out.append((addr, size))
            addr += size
    return tuple(out)


KIB = 1024
_F411CE_FLASH = _sectors(0x08000000, ((4, 16 * KIB), (1, 64 * KIB), (3, 128 * KIB)))

BOARDS: dict[int, Board] = {
    int(BoardType.STM32F411_BLACKPILL): Board(int(BoardType.STM32F411_BLACKPILL), "STM32F411CE",
                                             ST_VID, ST_DFU_PID, _F411CE_FLASH),
    # The simulator has no ROM of its own: its tests pair it with the emulated STM32F411 ROM of
    # sim/umockdev/dfuse_rom.py, so a firmware update can be rehearsed end to end without hardware.
    int(BoardType.SIMULATOR): Board(int(BoardType.SIMULATOR), "simulated STM32F411CE", ST_VID, ST_DFU_PID,
                                    _F411CE_FLASH),
}


def board(board_id: int) -> Board | None:
    """The board with this id, or None if the tool does not know it."""
    return BOARDS.get(board_id)
