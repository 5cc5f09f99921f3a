#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Make or check DfuSe (.dfu) files: a thin command line over fcfiles.dfuse_file, the project's one
reader and writer of the format (ST UM0391; layout documented there).

One element per contiguous flash region, so the ROM bootloader erases only the sectors the image
occupies and leaves the configuration sectors alone.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Optional

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, _HERE)
sys.path.insert(0, os.path.join(_HERE, "..", "image"))  # fcfiles, the file formats (standard library only)
import fcelf  # noqa: E402

from fcfiles.dfuse_file import (  # noqa: E402,F401
    BCD_DFUSE,
    ELEMENT,
    PREFIX,
    ST_DFU_PID,
    ST_VID,
    SUFFIX,
    TARGET,
    DfuseFile,
    Target,
    build,
    dfu_crc,
    flat_image,
    parse,
)
from fcfiles.errors import DfuseError, FiltercamError  # noqa: E402,F401


def from_elf(path: str, max_gap: int) -> DfuseFile:
    """A one-target DfuSe file (alt 0, internal flash) with one element per flash region of the .elf."""
    with open(path, "rb") as fh:
        elf = fcelf.Elf32(fh.read())
    return DfuseFile([Target(0, "Internal Flash", elf.flash_chunks(max_gap))])


def main(argv: Optional[list] = None) -> int:
    ap = argparse.ArgumentParser(description="write or check DfuSe .dfu files")
    sub = ap.add_subparsers(dest="cmd", required=True)
    mk = sub.add_parser("make", help="make a .dfu from a linked .elf")
    mk.add_argument("elf")
    mk.add_argument("out")
    mk.add_argument("--max-gap", type=int, default=1024,
                    help="merge sections closer than this many bytes into one element")
    ck = sub.add_parser("check", help="parse a .dfu and list its elements")
    ck.add_argument("file")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "make":
            import fcimage
            data = build(from_elf(args.elf, args.max_gap))
            parse(data)
            fcimage.write_atomic(args.out, data)
            print(f"fcdfuse: wrote {os.path.basename(args.out)} ({len(data)} bytes)")
        else:
            with open(args.file, "rb") as fh:
                f = parse(fh.read())
            print(f"vid 0x{f.vid:04x} pid 0x{f.pid:04x} device 0x{f.bcd_device:04x}")
            for t in f.targets:
                print(f"target alt {t.alt} '{t.name}'")
                for a, d in t.elements:
                    print(f"  element 0x{a:08x} {len(d)} bytes")
    except (OSError, DfuseError, FiltercamError, fcelf.ElfError) as e:
        print(f"fcdfuse: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
