# SPDX-License-Identifier: MIT
"""Helpers of the firmware-update tests: the firmware image (the real .dfu of `cmake --preset firmware`, or one
built here from the test's own fixture), flash images for the emulated board, and running commands in the
emulated world of sim/umockdev/dfuse_rom.py (a separate process: the umockdev handler runs on its GLib loop)."""
from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from fcfiles import dfuse_file

REPO = Path(__file__).resolve().parents[2]
HARNESS = REPO / "sim" / "umockdev" / "dfuse_rom.py"
ENTRY = Path(os.environ.get("FILTERCAM_ENTRY", Path(sys.executable).with_name("filtercam")))
FLASH_BASE, FLASH_SIZE = 0x08000000, 512 * 1024
HDR_OFF, HOLE_OFF, HOLE_SIZE = 0x200, 0x4000, 0x8000
SECTORS = [(FLASH_BASE + o, s) for o, s in ((0, 0x4000), (0x4000, 0x4000), (0x8000, 0x4000), (0xC000, 0x4000),
                                             (0x10000, 0x10000), (0x20000, 0x20000), (0x40000, 0x20000),
                                             (0x60000, 0x20000))]
CONFIG_PATTERN = bytes((i * 7 + 3) & 0xFF for i in range(HOLE_SIZE))  # "saved configuration" in sectors 1-2
BOARD_F411, BOARD_SIM = 1, 0xFFFE


def header_crc(flat: bytes) -> int:
    """The image CRC by the rule of docs/firmware.md, computed here independently of the code under test."""
    size = struct.unpack_from("<I", flat, HDR_OFF + 0x14)[0]
    hole_off, hole_size = struct.unpack_from("<II", flat, HDR_OFF + 0x18)
    body = bytearray(flat[:size])
    body[HDR_OFF + 0x20:HDR_OFF + 0x24] = bytes(4)
    del body[hole_off:hole_off + hole_size]
    return zlib.crc32(bytes(body))


def restamp(flat: bytes, *, version: int | None = None, board: int | None = None) -> bytes:
    """`flat` with another version / board id in its header and the CRC made valid again."""
    out = bytearray(flat)
    if version is not None:
        struct.pack_into("<I", out, HDR_OFF + 0x0C, version)
    if board is not None:
        struct.pack_into("<H", out, HDR_OFF + 0x08, board)
    struct.pack_into("<I", out, HDR_OFF + 0x20, header_crc(bytes(out)))
    return bytes(out)


def fixture_flat(version: int = 0x000200, board: int = BOARD_F411, size: int = 0xC000 + 20000) -> bytes:
    """A synthetic image laid out like the port's (vectors, header at 0x200, the hole, code after it)."""
    flat = bytearray((i * 131 + 17) & 0xFF for i in range(size))
    struct.pack_into("<II", flat, 0, 0x20001000, FLASH_BASE + 0x401)  # initial SP, reset vector
    flat[HOLE_OFF:HOLE_OFF + HOLE_SIZE] = b"\xff" * HOLE_SIZE
    struct.pack_into("<IHHHHIIIIII", flat, HDR_OFF, 0x4D494346, 1, 36, board, 0, version, FLASH_BASE, size,
                     HOLE_OFF, HOLE_SIZE, 0)
    return restamp(bytes(flat))


def dfu_of(flat: bytes) -> bytes:
    """The .dfu of a flat image: two elements around the configuration hole, as the build makes it."""
    els = [(FLASH_BASE, flat[:HOLE_OFF]), (FLASH_BASE + HOLE_OFF + HOLE_SIZE, flat[HOLE_OFF + HOLE_SIZE:])]
    return dfuse_file.build(dfuse_file.DfuseFile([dfuse_file.Target(0, "Internal Flash", els)]))


def real_dfu() -> Path | None:
    """The .dfu `cmake --preset firmware` built, or None (FILTERCAM_FW_DFU=PATH overrides, =fixture forces None)."""
    if os.environ.get("FILTERCAM_FW_DFU") == "fixture":
        return None
    if os.environ.get("FILTERCAM_FW_DFU"):
        return Path(os.environ["FILTERCAM_FW_DFU"])
    cands = [REPO / "build" / "firmware" / "firmware" / "ports" / "stm32f411" / "filtercam-fw.dfu"]
    cands += sorted(REPO.glob("build/*/firmware/ports/stm32f411/filtercam-fw.dfu"), key=lambda p: -p.stat().st_mtime)
    return next((p for p in cands if p.exists()), None)


def firmware_dfu(tmp_path: Path) -> tuple[Path, bytes]:
    """(path of a copy of the firmware .dfu, its flat image): the real build, else the fixture."""
    src = real_dfu()
    data = src.read_bytes() if src else dfu_of(fixture_flat())
    dst = tmp_path / "filtercam-fw.dfu"
    dst.write_bytes(data)
    return dst, dfuse_file.flat_image(dfuse_file.parse(data))


def board_flash(flat: bytes | None) -> bytes:
    """A 512 KiB flash holding `flat` (None: erased) and a saved configuration in sectors 1 and 2."""
    mem = bytearray(b"\xff" * FLASH_SIZE)
    if flat is not None:
        mem[:len(flat)] = flat
    mem[HOLE_OFF:HOLE_OFF + HOLE_SIZE] = CONFIG_PATTERN
    return bytes(mem)


def umockdev_missing() -> str:
    """Why the emulated board cannot run with this interpreter ('' when it can)."""
    probe = subprocess.run([sys.executable, "-c", "import gi; gi.require_version('UMockdev', '1.0'); "
                            "from gi.repository import UMockdev"], capture_output=True, text=True)
    return "" if probe.returncode == 0 else f"umockdev GI bindings missing: {probe.stderr.strip()[-200:]}"


needs_umockdev = pytest.mark.skipif(bool(umockdev_missing()), reason=umockdev_missing() or "ok")


def cli(*args: str) -> list[str]:
    """A `filtercam` command line (the installed entry point)."""
    return [str(ENTRY), *args]


@dataclass
class World:
    """What one harness run did."""

    rc: int
    statuses: list[int]
    out: str
    err: str
    log: list[dict[str, Any]]
    flash: bytes

    def ops(self, op: str) -> list[dict[str, Any]]:
        """The log entries of one kind."""
        return [e for e in self.log if e["op"] == op]


def run_world(tmp_path: Path, commands: list[list[str]], *, flash: bytes | None = None, app: str = "model",
              faults: tuple[str, ...] = (), extra: tuple[str, ...] = (), timeout: float = 180) -> World:
    """Run `commands` one after another against the emulated board; flash = its initial contents."""
    tag = f"w{len(list(tmp_path.glob('w*.log')))}"
    log, out_flash, status = tmp_path / f"{tag}.log", tmp_path / f"{tag}.out.bin", tmp_path / f"{tag}.status"
    argv = [sys.executable, str(HARNESS), "--app", app, "--log", str(log), "--flash-out", str(out_flash),
            "--status-out", str(status), *extra]
    if flash is not None:
        (tmp_path / f"{tag}.in.bin").write_bytes(flash)
        argv += ["--flash-in", str(tmp_path / f"{tag}.in.bin")]
    for f in faults:
        argv += ["--fault", f]
    argv.append("--")
    for i, c in enumerate(commands):
        argv += ([";;"] if i else []) + c
    p = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=dict(os.environ))
    entries = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
    statuses = json.loads(status.read_text()) if status.exists() else []
    return World(p.returncode, statuses, p.stdout, p.stderr, entries,
                 out_flash.read_bytes() if out_flash.exists() else b"")
