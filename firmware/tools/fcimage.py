#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Stamp the filtercam image header into a linked .elf (image_size and crc32) and read it back from a
.bin, .elf or .dfu. The header's layout and CRC rule live in fcfiles.image_header, the project's one Python
implementation (documented there and in docs/firmware.md); this file adds only what needs the ELF.
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import sys
from dataclasses import asdict
from typing import Optional

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, _HERE)
sys.path.insert(0, os.path.join(_HERE, "..", "image"))  # fcfiles, the file formats (standard library only)
import fcelf  # noqa: E402

from fcfiles.atomic import atomic_write_bytes  # noqa: E402
from fcfiles.dfuse_file import DfuseFile, Target, flat_image, parse  # noqa: E402
from fcfiles.errors import FiltercamError, ImageError  # noqa: E402,F401
from fcfiles.image_header import (  # noqa: E402,F401
    CRC_FIELD,
    HDR_FORMAT,
    HDR_OFFSET,
    HDR_SIZE,
    HDR_VERSION,
    MAGIC,
    Header,
    board_name,
    image_crc,
    parse_header,
    verify,
)


def elf_flat_image(elf: fcelf.Elf32, load_addr: int) -> bytes:
    """The flash contents from load_addr to the end of the last loadable section, gaps as 0xFF."""
    chunks = elf.flash_chunks()
    if not chunks or chunks[0][0] != load_addr:
        raise ImageError(f"the image does not start at 0x{load_addr:08x}")
    return flat_image(DfuseFile([Target(0, "", chunks)]))


def stamp_elf(elf: fcelf.Elf32, load_addr: int) -> Header:
    """Fills image_size and crc32 of the header inside `elf` (in memory) and returns the header.

    Also checks that the hole the header declares is the linker script's configuration region and that no
    loadable byte lies inside it."""
    raw = elf.read_lma(load_addr + HDR_OFFSET, HDR_SIZE)
    h = Header(*struct.unpack(HDR_FORMAT, raw))
    if h.magic != MAGIC or h.load_addr != load_addr:
        raise ImageError("no filtercam image header at load offset 0x200")
    syms = elf.symbols()
    if (syms.get("__fc_cfg_start"), syms.get("__fc_cfg_end")) != (load_addr + h.hole_offset,
                                                                  load_addr + h.hole_offset + h.hole_size):
        raise ImageError("the linker script's configuration region (__fc_cfg_start/__fc_cfg_end) differs "
                         "from the hole in the header (memory_map.h)")
    flat = elf_flat_image(elf, load_addr)
    h.image_size = len(flat)
    for addr, data in elf.flash_chunks():
        lo, hi = addr - load_addr, addr - load_addr + len(data)
        if h.hole_size and lo < h.hole_offset + h.hole_size and hi > h.hole_offset:
            raise ImageError(f"loadable bytes at 0x{addr:08x} overlap the configuration hole")
    h.crc32 = 0
    body = bytearray(flat)
    body[HDR_OFFSET:HDR_OFFSET + HDR_SIZE] = h.pack()
    h.crc32 = image_crc(bytes(body), h)
    elf.patch_lma(load_addr + HDR_OFFSET, h.pack())
    return h


def write_atomic(path: str, data: bytes) -> None:
    """Writes `data` to `path` via a temporary file, fsync and rename."""
    atomic_write_bytes(path, data)


def load_image(path: str) -> bytes:
    """The flat flash image held by a .bin, .elf or DfuSe .dfu file (for `info`)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] == b"\x7fELF":
        elf = fcelf.Elf32(data)
        first = min(s.lma for s in elf.loadable())
        return elf_flat_image(elf, first)
    if data[:5] == b"DfuSe":
        return flat_image(parse(data))
    return data


def main(argv: Optional[list] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    st = sub.add_parser("stamp", help="fill image_size and crc32 into the header of a linked .elf")
    st.add_argument("elf")
    st.add_argument("--load-addr", type=lambda s: int(s, 0), default=0x08000000)
    inf = sub.add_parser("info", help="print and verify the header of a .bin, .elf or .dfu")
    inf.add_argument("file")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "stamp":
            with open(args.elf, "rb") as f:
                elf = fcelf.Elf32(f.read())
            h = stamp_elf(elf, args.load_addr)
            write_atomic(args.elf, bytes(elf.data))
            print(f"fcimage: stamped {os.path.basename(args.elf)}: v{h.version_str}, "
                  f"{h.image_size} bytes, crc32 0x{h.crc32:08x}")
        else:
            h = verify(load_image(args.file))
            out = asdict(h)
            out["board"] = board_name(h.board_id)
            out["version"] = h.version_str
            print(json.dumps(out, indent=2))
    except (OSError, FiltercamError, fcelf.ElfError, ValueError) as e:
        print(f"fcimage: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
