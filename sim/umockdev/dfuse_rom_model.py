# SPDX-License-Identifier: MIT
"""An emulated STM32F4 ROM bootloader in DFU mode (DfuSe, ST AN3156) for the umockdev bridge.

Device 0483:DF11 (bcdDevice 0x2200), one DFU-mode interface (class 0xFE/1/2) with the F4 ROM's four alternate
settings, wTransferSize 2048. The DFU state machine of DFU 1.1 §6.1.2 with the DfuSe commands (block 0: 0x21
set address pointer, 0x41 erase sector / mass erase, 0x92 read unprotect; blocks >= 2: data at
pointer + (block - 2) * 2048), UPLOAD from dfuIDLE, "leave" by a zero-length DNLOAD and GETSTATUS.

Work starts at the GETSTATUS after a DNLOAD, which answers dfuDNBUSY with the bwPollTimeout the work takes
(F411 datasheet timings times --time-scale); a request before that time is a protocol violation: STALL, dfuERROR
with errSTALLEDPKT. Flash semantics are stm32_flash's: a write to unerased flash cannot set bits back to 1, the
ROM's read-after-write check then fails with errVERIFY. A zero-length DNLOAD (in dfuIDLE or dfuDNLOAD-IDLE)
followed by GETSTATUS (dfuMANIFEST) leaves: the board jumps to the address pointer.

Faults (one-shot, counted in data blocks from 1): verify, stall, corrupt (silently wrong flash), disconnect
(optionally back after a replug delay), interrupt (SIGINT to the command under test).
"""
from __future__ import annotations

import errno
import struct
import time
from dataclasses import dataclass
from typing import Callable

from model_usb import ModelDevice, string_descriptor
from stm32_flash import BASE, LAYOUT, SECTOR_SIZES, SIZE, Flash, sector_bases

VID, PID, BCD_DEVICE = 0x0483, 0xDF11, 0x2200
TRANSFER = 2048
ALT_NAMES = (LAYOUT, "@Option Bytes  /0x1FFFC000/01*016 e", "@OTP Memory /0x1FFF7800/01*512 e,01*016 e",
             "@Device Feature/0xFFFF0000/01*004 e")
# DFU 1.1 requests, states and status codes
DETACH, DNLOAD, UPLOAD, GETSTATUS, CLRSTATUS, GETSTATE, ABORT = range(7)
(APP_IDLE, APP_DETACH, IDLE, DNLOAD_SYNC, DNBUSY, DNLOAD_IDLE, MANIFEST_SYNC, MANIFEST, MANIFEST_WAIT_RESET,
 UPLOAD_IDLE, ERROR) = range(11)
OK, ERR_TARGET, ERR_ADDRESS, ERR_VERIFY, ERR_STALLEDPKT = 0x00, 0x01, 0x08, 0x07, 0x0F
# typical F411 timings (datasheet, x32 parallelism): sector erase by size, program time per byte
ERASE_S = {16 * 1024: 0.25, 64 * 1024: 0.55, 128 * 1024: 1.0}
PROGRAM_S_PER_BYTE = 16e-6 / 4
COMMAND_S = 0.001

Log = Callable[..., None]


@dataclass
class Fault:
    """A one-shot fault at the `block`-th data block (1-based, counted over the harness run)."""

    kind: str            # verify | stall | corrupt | disconnect | interrupt
    block: int
    replug_ms: int = -1  # disconnect: re-enumerate after this many ms (-1: stay away)

    @staticmethod
    def parse(spec: str) -> "Fault":
        """'KIND@N' or 'disconnect@N:replug=MS'."""
        kind, _, rest = spec.partition("@")
        block, _, opt = rest.partition(":")
        if kind not in ("verify", "stall", "corrupt", "disconnect", "interrupt") or not block.isdigit():
            raise ValueError(f"bad fault {spec!r}: KIND@BLOCK with KIND verify|stall|corrupt|disconnect|interrupt")
        replug = int(opt.split("=", 1)[1]) if opt.startswith("replug=") else -1
        return Fault(kind, int(block), replug)


def _descriptors(serial: bool) -> tuple[bytes, bytes]:
    dev = struct.pack("<BBHBBBBHHHBBBB", 18, 1, 0x0200, 0, 0, 0, 64, VID, PID, BCD_DEVICE, 1, 2, 3 if serial else 0, 1)
    intfs = b"".join(struct.pack("<BBBBBBBBB", 9, 4, 0, alt, 0, 0xFE, 0x01, 0x02, 4 + alt)
                     for alt in range(len(ALT_NAMES)))
    func = struct.pack("<BBBHHH", 9, 0x21, 0x0B, 255, TRANSFER, 0x011A)
    total = 9 + len(intfs) + len(func)
    cfg = struct.pack("<BBHBBBBB", 9, 2, total, 1, 1, 0, 0xC0, 50) + intfs + func
    return dev, cfg


def rom_serial(uid: tuple[int, int, int]) -> str:
    """The serial the ROM shows: hex of (uid0 + uid2) and the top half of uid1."""
    return f"{(uid[0] + uid[2]) & 0xFFFFFFFF:08X}{uid[1] >> 16:04X}"


class DfuseRom(ModelDevice):
    """The ROM bootloader of one board. `flash` is the board's; `log(op, **fields)` records what happens."""

    def __init__(self, flash: Flash, uid: tuple[int, int, int], log: Log, faults: list[Fault],
                 time_scale: float, serial: bool = True, on_interrupt: Callable[[], None] = lambda: None) -> None:
        dev, cfg = _descriptors(serial)
        strings = {0: bytes([4, 3, 0x09, 0x04]), 1: string_descriptor("STMicroelectronics"),
                   2: string_descriptor("STM32  BOOTLOADER"), 3: string_descriptor(rom_serial(uid))}
        strings.update({4 + i: string_descriptor(n) for i, n in enumerate(ALT_NAMES)})
        super().__init__(dev, cfg, strings)
        self.flash, self.log, self.faults, self.scale = flash, log, faults, time_scale
        self.on_interrupt = on_interrupt
        self.state, self.status = IDLE, OK
        self.pointer = BASE
        self.pending: tuple[str, int, bytes] | None = None
        self.result = (DNLOAD_IDLE, OK)
        self.busy_until = 0.0
        self.data_blocks = 0
        self.left: int | None = None       # jump address once the host made the device leave DFU mode
        self.replug_ms = -1

    # ---- helpers
    def _error(self, status: int, why: str) -> tuple[int, bytes]:
        self.state, self.status = ERROR, status
        self.log("rom_error", status=status, why=why)
        return -errno.EPIPE, b""

    def _fault(self, block_index: int) -> Fault | None:
        for f in self.faults:
            if f.block == block_index:
                self.faults.remove(f)
                self.log("fault", kind=f.kind, block=block_index)
                return f
        return None

    def set_interface(self, interface: int, alt: int) -> bool:
        return interface == 0 and 0 <= alt < len(ALT_NAMES)

    # ---- DFU class requests
    def class_request(self, rt: int, req: int, value: int, index: int, data_or_len: bytes | int) -> tuple[int, bytes]:
        now = time.monotonic()
        if self.state == DNBUSY:
            if now < self.busy_until:
                return self._error(ERR_STALLEDPKT, f"request {req} {1000 * (self.busy_until - now):.1f} ms before the "
                                                   "bwPollTimeout ran out")
            self.state, self.status = self.result
        if index != 0:
            return -errno.EPIPE, b""
        if rt & 0x80:
            length = int(data_or_len)
            if req == GETSTATUS:
                return self._getstatus(now)
            if req == GETSTATE:
                return 1, bytes([self.state])
            if req == UPLOAD:
                return self._upload(value, length)
            return self._error(ERR_STALLEDPKT, f"IN request {req}")
        data = bytes(data_or_len)
        if req == DNLOAD:
            return self._dnload(value, data)
        if req == CLRSTATUS and self.state == ERROR:
            self.state, self.status = IDLE, OK
            return 0, b""
        if req == ABORT and self.state in (IDLE, DNLOAD_SYNC, DNLOAD_IDLE, MANIFEST_SYNC, UPLOAD_IDLE):
            self.state, self.pending = IDLE, None
            return 0, b""
        return self._error(ERR_STALLEDPKT, f"request {req} in state {self.state}")

    def _dnload(self, block: int, data: bytes) -> tuple[int, bytes]:
        if self.state not in (IDLE, DNLOAD_IDLE):
            return self._error(ERR_STALLEDPKT, f"DNLOAD in state {self.state}")
        if not data:  # leave: dfu-util sends it from dfuIDLE (after an ABORT), which the ST ROM accepts
            self.state = MANIFEST_SYNC
            return 0, b""
        if block == 0:
            self.pending = ("command", 0, data)
        elif block >= 2 and len(data) <= TRANSFER:
            self.data_blocks += 1
            fault = self._fault(self.data_blocks)
            if fault and fault.kind == "stall":
                return self._error(ERR_STALLEDPKT, "injected stall")
            if fault and fault.kind == "disconnect":
                self.gone, self.replug_ms = True, fault.replug_ms
                return -errno.ENODEV, b""
            if fault and fault.kind == "interrupt":
                self.on_interrupt()
            kind = fault.kind if fault and fault.kind in ("verify", "corrupt") else "write"
            self.pending = (kind, self.pointer + (block - 2) * TRANSFER, data)
        else:
            return self._error(ERR_STALLEDPKT, f"DNLOAD block {block} of {len(data)} bytes")
        self.state = DNLOAD_SYNC
        return len(data), b""

    def _getstatus(self, now: float) -> tuple[int, bytes]:
        poll_s = 0.0
        state = self.state
        if self.state == DNLOAD_SYNC and self.pending is not None:
            poll_s, self.result = self._execute(*self.pending)
            self.pending = None
            self.state = state = DNBUSY
        elif self.state == MANIFEST_SYNC:
            state, poll_s = MANIFEST, COMMAND_S
            self.left = self.pointer
            self.log("leave", jump=self.pointer)
        poll_ms = max(1, round(1000 * poll_s * self.scale)) if poll_s else 0
        self.busy_until = now + poll_ms / 1000.0
        return 6, bytes([self.status, poll_ms & 0xFF, (poll_ms >> 8) & 0xFF, poll_ms >> 16, state, 0])

    def _execute(self, kind: str, addr: int, data: bytes) -> tuple[float, tuple[int, int]]:
        """Do the pending work; (how long it takes in seconds, (state, status) afterwards)."""
        if kind == "command":
            return self._command(data)
        if not self.flash.contains(addr, len(data)):
            self.log("rom_error", status=ERR_ADDRESS, why=f"write 0x{addr:08x}+{len(data)} outside the flash")
            return COMMAND_S, (ERROR, ERR_ADDRESS)
        payload = bytearray(data)
        if kind in ("verify", "corrupt"):
            payload[len(payload) // 2] ^= 0x10
        ok = self.flash.program(addr, bytes(payload)) and kind != "verify"
        self.log("write", addr=addr, len=len(data), ok=ok and kind != "corrupt")
        seconds = len(data) * PROGRAM_S_PER_BYTE
        if not ok:
            self.log("rom_error", status=ERR_VERIFY, why=f"read-after-write differs at 0x{addr:08x}+{len(data)}")
            return seconds, (ERROR, ERR_VERIFY)
        return seconds, (DNLOAD_IDLE, OK)

    def _command(self, data: bytes) -> tuple[float, tuple[int, int]]:
        cmd = data[0]
        if cmd in (0x21, 0x41) and len(data) == 5:
            addr = struct.unpack_from("<I", data, 1)[0]
            sector = self.flash.sector_of(addr)
            if sector is None:
                self.log("rom_error", status=ERR_TARGET, why=f"address 0x{addr:08x} outside the flash")
                return COMMAND_S, (ERROR, ERR_TARGET)
            if cmd == 0x21:
                self.pointer = addr
                self.log("set_address", addr=addr)
                return COMMAND_S, (DNLOAD_IDLE, OK)
            self.flash.erase(sector)
            self.log("erase", sector=sector, addr=sector_bases()[sector], size=SECTOR_SIZES[sector])
            return ERASE_S[SECTOR_SIZES[sector]], (DNLOAD_IDLE, OK)
        if cmd == 0x41 and len(data) == 1 or cmd == 0x92 and len(data) == 1:
            for s in range(len(SECTOR_SIZES)):
                self.flash.erase(s)
            self.log("mass_erase", command=cmd)
            return sum(ERASE_S[s] for s in SECTOR_SIZES), (DNLOAD_IDLE, OK)
        self.log("rom_error", status=ERR_STALLEDPKT, why=f"unknown DfuSe command 0x{cmd:02x}")
        return COMMAND_S, (ERROR, ERR_STALLEDPKT)

    def _upload(self, block: int, length: int) -> tuple[int, bytes]:
        if self.state not in (IDLE, UPLOAD_IDLE):
            return self._error(ERR_STALLEDPKT, f"UPLOAD in state {self.state}")
        if block == 0:
            out = bytes([0x00, 0x21, 0x41, 0x92])[:length]
        elif block >= 2 and length <= TRANSFER:
            addr = self.pointer + (block - 2) * TRANSFER
            n = max(0, min(length, BASE + SIZE - addr))
            if n == 0:
                return self._error(ERR_ADDRESS, f"UPLOAD at 0x{addr:08x} outside the flash")
            out = self.flash.read(addr, n)
            self.log("upload", addr=addr, len=n)
        else:
            return self._error(ERR_STALLEDPKT, f"UPLOAD block {block} of {length} bytes")
        self.state = UPLOAD_IDLE if len(out) == length else IDLE
        return len(out), out

    def replugged(self) -> None:
        """The cable came back: a USB reset puts the ROM back to dfuIDLE."""
        self.gone, self.state, self.status, self.pending, self.pointer = False, IDLE, OK, None, BASE
